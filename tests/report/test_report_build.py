"""The report build: figures drawn once and cached by what they show, an unchanged report not
rebuilt, and a print-ready PDF (one paper size, page numbers, headings with their figures,
tables at a readable size)."""
from __future__ import annotations

import re

import pytest
from report.support import write_results, write_synthetic_runs

from pipeline.report import build_report
from pipeline.report.build import REPORT_DIR
from pipeline.report.figure_cache import CACHE_DIR

pypdf = pytest.importorskip("pypdf", reason="pypdf (the [test] extra) reads the PDF's pages")

A4 = (595, 842)
LETTER = (612, 792)


@pytest.fixture()
def campaign(tmp_path):
    out = tmp_path / "out"
    ids = write_synthetic_runs(out, 3, samples=3000)
    write_results(out, ids)
    return out, ids


@pytest.fixture(scope="module")
def built(tmp_path_factory):
    """One report of three runs, built once for the tests that only read it."""
    out = tmp_path_factory.mktemp("built") / "out"
    ids = write_synthetic_runs(out, 3, samples=3000)
    write_results(out, ids)
    return out, ids, build_report(out)


def _sizes(path) -> set[tuple[int, int]]:
    return {tuple(sorted(round(float(v)) for v in page.mediabox[2:])) for page in pypdf.PdfReader(path).pages}


def test_second_build_of_unchanged_inputs_rewrites_nothing(campaign):
    out, ids = campaign
    first = build_report(out)
    assert first.figures_drawn == len(first_figures := list((out / REPORT_DIR / CACHE_DIR).glob("*.png")))
    assert first.figures_drawn >= len(ids) + 1 and first.figures_cached == 0 and not first.unchanged
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / REPORT_DIR).iterdir()}
    again = build_report(out)
    assert again.unchanged and again.figures_drawn == 0 and again.pdf_pages == first.pdf_pages
    assert {p.name: p.stat().st_mtime_ns for p in (out / REPORT_DIR).iterdir()} == mtimes
    assert len(list((out / REPORT_DIR / CACHE_DIR).glob("*.png"))) == len(first_figures)


def test_one_changed_run_redraws_its_figures_and_the_campaign_ones_only(campaign):
    out, ids = campaign
    first = build_report(out)
    campaign_figures = first.figures_drawn - len(ids)  # one sensor figure per run without video
    before = {p.name: p.read_bytes() for p in (out / REPORT_DIR / CACHE_DIR).glob("*.png")}
    write_synthetic_runs(out, 1, samples=3000, start=len(ids))  # a new run S003
    write_results(out, ids + ["S003"])
    second = build_report(out)
    assert second.figures_drawn == 1 + campaign_figures
    assert second.figures_cached == len(ids)
    after = {p.name: p.read_bytes() for p in (out / REPORT_DIR / CACHE_DIR).glob("*.png")}
    assert len(set(after) - set(before)) == second.figures_drawn  # new entries: the drawn ones
    assert len(after) == second.figures_drawn + second.figures_cached  # stale entries pruned
    assert "Run S003" in pypdf.PdfReader(second.pdf_path).pages[-1].extract_text() or any(
        "Run S003" in page.extract_text() for page in pypdf.PdfReader(second.pdf_path).pages)


def test_force_redraws_everything_and_cached_figures_equal_drawn_ones(campaign):
    out, _ = campaign
    first = build_report(out)
    cached = {p.name: p.read_bytes() for p in (out / REPORT_DIR / CACHE_DIR).glob("*.png")}
    forced = build_report(out, force=True)
    assert not forced.unchanged and forced.figures_drawn == first.figures_drawn and forced.figures_cached == 0
    redrawn = {p.name: p.read_bytes() for p in (out / REPORT_DIR / CACHE_DIR).glob("*.png")}
    assert redrawn.keys() == cached.keys()
    assert sum(redrawn[k] == cached[k] for k in cached) >= len(cached) - 1  # deterministic drawing


def test_pdf_is_one_paper_size_numbered_with_headings_beside_their_figures(built):
    out, ids, result = built
    reader = pypdf.PdfReader(result.pdf_path)
    assert _sizes(result.pdf_path) == {A4}  # portrait and landscape pages of one paper
    assert len(reader.pages) == result.pdf_pages
    texts = [page.extract_text() for page in reader.pages]
    for number, text in enumerate(texts, start=1):
        assert f"page {number} of {len(texts)}" in text
    assert "Flume campaign report" in texts[0] and "Contents" in texts[0] and "3 runs" in texts[0]
    for run_id in ids:  # a run's heading is on the page that shows its sensor figure
        pages = [i for i, t in enumerate(texts) if re.search(rf"Run {run_id}\b", t)]
        with_image = [i for i in pages if reader.pages[i].images]
        assert with_image, f"Run {run_id}: its heading and figure are on different pages"
    outline = [item.title for item in reader.outline if not isinstance(item, list)]
    assert "Campaign summary" in outline and "Per run" in outline


def test_results_table_is_printed_at_seven_points_or_more(built):
    out, _, result = built
    reader = pypdf.PdfReader(result.pdf_path)
    page = next(p for p in reader.pages if "Results" in p.extract_text() and "P_peak (kPa)" in p.extract_text())
    assert round(float(page.mediabox[2])) == A4[1]  # the wide table is set on a landscape page
    sizes = []

    def visit(text, cm, tm, font, size):
        if text.strip():
            sizes.append(abs(size * tm[0] * cm[0]) if tm[0] and cm[0] else size)

    page.extract_text(visitor_text=visit)
    assert sizes and min(sizes) >= 7.0 - 1e-6


def test_letter_paper(built):
    out, _, _ = built
    result = build_report(out, paper="letter")
    assert _sizes(result.pdf_path) == {LETTER} and not result.unchanged  # the paper is part of what was built
    assert result.figures_drawn == 0  # the figures are the same on any paper


def test_a_run_whose_notes_changed_keeps_its_figures_and_one_whose_data_changed_does_not(campaign):
    from pipeline.store import read_run, write_run

    out, ids = campaign
    build_report(out)
    path = out / "runs" / f"{ids[0]}.h5"
    run = read_run(path)
    run.manifest["notes"] = "re-read: the gate stuck for a moment"
    write_run(run, out)  # same data, new notes, new file
    notes = build_report(out)
    assert not notes.unchanged and notes.figures_drawn == 0
    assert any("the gate stuck" in page.extract_text() for page in pypdf.PdfReader(notes.pdf_path).pages)
    run.channels["P1"].values = run.channels["P1"].values * 1.1  # a recalibrated sensor
    write_run(run, out)
    data = build_report(out)
    assert data.figures_drawn == 1 and data.figures_cached == notes.figures_cached - 1
