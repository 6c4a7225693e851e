"""``pipeline report``: the HTML page and the PDF of a small campaign, failed runs included."""
from __future__ import annotations

import os
import shutil
import subprocess

import pytest
from report.support import BROKEN_RUN, EXAMPLE_RUNS, SCRIPT_NOTE, pdf_page_count, pdf_text, probe

from pipeline.report.document import anchor_for

#: Sections every report has (HTML ids; the PDF shows their titles).
SECTIONS = {
    "campaign-summary": "Campaign summary", "failed-runs": "Failed runs", "results": "Results",
    "fig3": "α1 and α2 against b/Dmax", "runup-froude": "Runup against Froude number",
    "predicted-measured": "Predicted against measured runup", "flags": "Flags and warnings per run",
    "per-run": "Per run", "numerics": "Numerics", "solver-residuals": "Analytical solver",
    "dem-work-precision": "DEM work-precision", "provenance": "Provenance",
}


def test_html_has_every_section_and_each_run(example_report):
    _, _, result = example_report
    page = probe(result.html_path.read_text("utf-8"))
    assert set(SECTIONS) <= page.ids
    for run_id in EXAMPLE_RUNS + [BROKEN_RUN]:
        assert anchor_for("run", run_id) in page.ids
    assert page.tags.count("img") >= 3 + 3 * len(EXAMPLE_RUNS)  # campaign figures + 3 per run


def test_html_is_self_contained(example_report):
    _, _, result = example_report
    text = result.html_path.read_text("utf-8")
    page = probe(text)
    assert page.targets, "the page has images and links"
    for target in page.targets:
        assert target.startswith(("data:image/png;base64,", "#")), target[:80]
    for tag in ("<link", "<iframe", "@import"):
        assert tag not in text


def test_user_text_is_escaped(example_report):
    _, _, result = example_report
    text = result.html_path.read_text("utf-8")
    page = probe(text)
    # the page's own script and one data element per zoomable view, none from user text
    assert text.lower().count("<script") == 1 + text.count('<script type="application/json"')
    assert "b" not in page.tags
    assert SCRIPT_NOTE in "".join(page.text)


def test_failed_run_is_shown(example_report):
    _, _, result = example_report
    assert BROKEN_RUN in result.failed_runs
    page = "".join(probe(result.html_path.read_text("utf-8")).text)
    assert f"{BROKEN_RUN}: not ingested" in page
    assert "FAILED" in page


def test_key_frames_and_model_parameters(example_report):
    _, _, result = example_report
    page = "".join(probe(result.html_path.read_text("utf-8")).text)
    assert "key frames skipped" not in page
    assert "alpha_u = 0.6" in page and "comparison.csv" in page
    assert "no DEM replicate" in page
    assert "Absent: no DEM work-precision study" in page


def test_pdf_pages_and_text_of_each_section(example_report):
    _, _, result = example_report
    assert result.pdf_path.read_bytes()[:5] == b"%PDF-"
    pages = pdf_page_count(result.pdf_path)
    assert pages == result.pdf_pages >= 10
    text = pdf_text(result.pdf_path)
    if text is None:
        pytest.skip("neither pdftotext (poppler-utils) nor pypdf is installed: PDF text not checked")
    flat = " ".join(text.split())
    for title in SECTIONS.values():
        assert title in flat, title
    for run_id in EXAMPLE_RUNS + [BROKEN_RUN]:
        assert f"Run {run_id}" in flat
    assert "<script>alert" in flat  # the note as text in the PDF too


@pytest.mark.skipif(not shutil.which("pdftoppm"), reason="pdftoppm (poppler-utils) not installed")
def test_pdf_pages_render(example_report, tmp_path):
    _, _, result = example_report
    subprocess.run(["pdftoppm", "-r", "30", "-png", "-f", "1", "-l", "4", str(result.pdf_path),
                    str(tmp_path / "page")], check=True, capture_output=True, timeout=60)
    pngs = sorted(tmp_path.glob("page*.png"))
    assert len(pngs) == 4 and all(p.stat().st_size > 1000 for p in pngs)


CHROMIUM = "/usr/bin/chromium"


@pytest.mark.skipif(not os.path.exists(CHROMIUM), reason=f"{CHROMIUM} not installed (Debian package chromium)")
def test_html_renders_in_headless_chromium(example_report, tmp_path):
    _, _, result = example_report
    shot = tmp_path / "shot.png"
    cmd = [CHROMIUM, "--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
           "--disable-component-update", "--no-first-run", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
           "--enable-logging=stderr", "--v=0", "--window-size=1280,2400", f"--screenshot={shot}",
           result.html_path.resolve().as_uri()]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    assert shot.is_file() and shot.stat().st_size > 10_000
    console = [line for line in done.stderr.splitlines() if "CONSOLE" in line or "Uncaught" in line]
    assert not console, console
    assert "net::ERR" not in done.stderr


def test_report_writes_only_the_report_folder(example_report):
    campaign, out, result = example_report
    # the two outputs, what they were built from, and the figure cache (nothing else, no temporaries)
    assert sorted(p.name for p in (out / "report").iterdir()) == [".built-from.json", "figures", "index.html",
                                                                  "report.pdf"]
    cached = {p.suffix for p in (out / "report" / "figures").iterdir()}
    assert cached <= {".png", ".json", ".err"} and ".png" in cached
    assert not list(campaign.rglob("report*"))


def test_raw_only_report_shows_missing_inputs_and_failures(raw_only_report):
    out, result = raw_only_report
    page = "".join(probe(result.html_path.read_text("utf-8")).text)
    assert "fig3_alpha_vs_b_dmax.csv is absent" in page
    assert "comparison.csv is absent" in page
    assert "stated default 0.5" in page
    assert "Not reduced: raw records only" in page
    assert "key frames" not in page.lower() or "no video tracks" in page.lower()
    assert set(result.failed_runs) == {"S001", "GONE-RUN"}
    assert "GONE-RUN: listed in results.csv but has no run file" in page
    assert pdf_page_count(result.pdf_path) == result.pdf_pages


def test_cli_report(raw_only_report, capsys):
    import argparse

    from pipeline.cli.report import cmd_report, register

    parser = argparse.ArgumentParser(prog="pipeline")
    register(parser.add_subparsers(dest="command"))
    out, _ = raw_only_report
    args = parser.parse_args(["report", str(out), "--alpha-u", "0.7"])
    assert cmd_report(args) == 1  # a failed run is shown: exit 1
    assert "wrote" in capsys.readouterr().out
    assert "alpha_u = 0.7" in (out / "report" / "index.html").read_text("utf-8")
    with pytest.raises(SystemExit) as exc:
        parser.parse_args(["report", str(out / "nowhere")])
    assert exc.value.code == 2


def test_cli_nothing_to_report(tmp_path, capsys):
    import argparse

    from pipeline.cli.report import cmd_report

    assert cmd_report(argparse.Namespace(out=tmp_path, campaign=None, alpha_u=None)) == 1
    assert "nothing to report" in capsys.readouterr().err
    assert not (tmp_path / "report").exists()
