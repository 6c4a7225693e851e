"""The report's text reads as plain prose: no markup characters, no Python reprs, no references
to documents that are not in the repository, balanced parentheses; and the Fig. 3 legend covers
no label of the band lines."""
from __future__ import annotations

import re
from pathlib import Path

import pandas as pd
import pytest
from report.support import (
    make_example,
    write_dem_comparison,
    write_dem_slits,
    write_results,
    write_synthetic_runs,
)
from studies.support import synthetic_table

from pipeline.report.build import build_document
from pipeline.report.document import BulletList, Document, Figure, Paragraph, Section, Table
from pipeline.report.inputs import load_inputs

#: What report text must not hold: markup, reprs, references to documents not in the repository.
FORBIDDEN = {
    "backtick": re.compile("`"),
    "None": re.compile(r"\bNone\b"),
    "nan": re.compile(r"\bnan\b", re.I),
    "dict or set repr": re.compile(r"[{}]"),
    "list repr": re.compile(r"\['|'\]"),
    "DESIGN": re.compile(r"DESIGN"),
    "issue": re.compile(r"\bissues?\b", re.I),
    "double parenthesis": re.compile(r"\)\)|\(\("),
}


def texts(document: Document) -> list[tuple[str, str]]:
    """(where, text) of every string the report shows, verbatim blocks (manifests) aside."""
    found = [("title", document.title), ("subtitle", document.subtitle), ("footer", document.footer)]

    def walk(blocks, where: str) -> None:
        for block in blocks:
            if isinstance(block, Section):
                found.append((f"{where}/{block.anchor} title", block.title))
                walk(block.blocks, f"{where}/{block.anchor}")
            elif isinstance(block, Paragraph):
                found.append((f"{where} paragraph", block.text))
            elif isinstance(block, BulletList):
                found.extend((f"{where} list item", item) for item in block.items)
            elif isinstance(block, Table):
                found.extend((f"{where} table header", c) for c in block.columns)
                found.extend((f"{where} table cell", cell) for row in block.rows for cell in row)
                found.append((f"{where} table caption", block.caption))
            elif isinstance(block, Figure):
                found.extend([(f"{where} figure caption", block.caption), (f"{where} figure alt", block.alt)])

    walk(document.sections, "")
    return found


def balanced(text: str) -> bool:
    depth = 0
    for char in text:
        depth += {"(": 1, ")": -1}.get(char, 0)
        if depth < 0:
            return False
    return depth == 0


def problems(found: list[tuple[str, str]]) -> list[str]:
    bad = []
    for where, text in found:
        assert isinstance(text, str), f"{where}: {text!r} is no text"
        bad += [f"{where}: {name}: {text!r}" for name, pattern in FORBIDDEN.items() if pattern.search(text)]
        if not balanced(text):
            bad.append(f"{where}: unbalanced parentheses: {text!r}")
    return bad


def drawn(fig):
    """``fig`` drawn on an Agg canvas (the report's figures have none of their own)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


def figure_texts(figure: Figure) -> list[tuple[str, str]]:
    """Every visible text a drawn figure shows (titles, labels, ticks, legend, notes)."""
    from matplotlib.text import Text

    from pipeline.report.style import plot_style

    with plot_style():
        fig = drawn(figure.draw())
        return [(f"figure {figure.alt!r}", t.get_text()) for t in fig.findobj(Text)
                if t.get_visible() and t.get_text()]


@pytest.fixture(scope="module")
def documents(tmp_path_factory) -> dict[str, Document]:
    """Documents (not drawn) of: the example campaign with every DEM study, a hand-made DEM
    comparison with a work-precision table, and raw run files without a reduction."""
    from pipeline.studies.convergence import work_precision_table, write_work_precision
    from pipeline.studies.sweep import fit_sweep, write_sweep

    tmp = tmp_path_factory.mktemp("report_text")
    campaign, out = make_example(tmp / "example")
    write_dem_slits(out)
    write_sweep(out, *fit_sweep(synthetic_table(alpha_u=0.5)), options={"k": 1.0, "density_ratio": None})
    dem = tmp / "dem"
    write_dem_comparison(dem)
    levels = [{"grain_scale": s, "dt_fraction": f, "run_time_s": t, "f_peak_n_per_m": p, "runup_m": r,
               "front_velocity_m_s": 1.0, "n_spheres": 100, "flags": ""}
              for s, f, t, p, r in ((1.5, 0.1, 1.0, 110.0, 0.09), (0.75, 0.01, 40.0, 100.0, 0.1))]
    write_work_precision(dem, work_precision_table(levels))
    raw = tmp / "raw" / "out"
    ids = write_synthetic_runs(raw, 2, samples=4000)
    write_results(raw, ids + ["GONE-RUN"], failed=(ids[1],))
    return {"example": build_document(load_inputs(out, campaign)),
            "dem": build_document(load_inputs(dem)),
            "raw": build_document(load_inputs(raw)),
            "alpha_u given": build_document(load_inputs(raw), alpha_u=0.45)}


@pytest.mark.parametrize("name", ["example", "dem", "raw", "alpha_u given"])
def test_report_text_is_plain_prose(documents, name):
    found = texts(documents[name])
    assert len(found) > 50
    bad = problems(found)
    assert not bad, "\n".join(bad)


def test_the_documents_cover_the_sections(documents):
    anchors = {a for d in documents.values() for a, _ in texts(d)}
    for anchor in ("fig3", "dem-slits", "dem-sweep", "dem-replicates", "dem-work-precision", "provenance"):
        assert any(f"/{anchor} " in a or f"/{anchor}/" in a for a in anchors), anchor


def test_provenance_shows_options_as_rows_not_a_dict(documents):
    cells = [t for w, t in texts(documents["example"]) if "/provenance/" in w and "table cell" in w]
    assert "reduce option frontal_window_s" in cells
    assert "—" in cells  # options left unset


def test_model_parameters_never_nest_parentheses(documents):
    from pipeline.report.figures import model_parameters

    for params in (model_parameters(None), model_parameters(None, 0.4),
                   model_parameters(pd.DataFrame({"alpha_u": [0.6], "k": [1.0], "density_ratio": [1.0]}))):
        text = f"({params.text()})"
        assert balanced(text) and "((" not in text and "))" not in text, text


@pytest.mark.parametrize("anchor", ["fig3", "runup-froude", "predicted-measured", "dem-slits", "dem-sweep",
                                    "dem-work-precision", "dem-prediction", "dem-replicates"])
def test_figure_text_is_plain(documents, anchor):
    figures = []

    def walk(blocks, inside: bool) -> None:
        for block in blocks:
            if isinstance(block, Section):
                walk(block.blocks, inside or block.anchor == anchor)
            elif isinstance(block, Figure) and inside:
                figures.append(block)

    for document in documents.values():
        walk(document.sections, False)
    assert figures
    found = [text for figure in figures for text in figure_texts(figure)]
    bad = problems(found)
    assert not bad, "\n".join(bad)


def _overlaps(fig, starts: str) -> tuple[list, list]:
    """Legends of ``fig`` and its visible texts starting with ``starts``, as window boxes."""
    from matplotlib.text import Text

    renderer = drawn(fig).canvas.get_renderer()
    legends = [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None] + list(fig.legends)
    labels = [t for t in fig.findobj(Text) if t.get_visible() and t.get_text().startswith(starts)]
    return ([legend.get_window_extent(renderer) for legend in legends],
            [label.get_window_extent(renderer) for label in labels])


@pytest.mark.parametrize("spacings", [(0.0, 1.2, 2.0, 3.0, 3.6, 5.0), (0.0, 3.6), (0.0, 1.2, 3.6, 8.0)])
def test_fig3_legend_leaves_the_band_labels_free(tmp_path, spacings):
    import numpy as np

    from pipeline.report import figures
    from pipeline.report.style import GroupStyles, plot_style

    write_results(tmp_path, [f"R{i:02d}" for i in range(24)], seed=3)
    table = pd.read_csv(tmp_path / "results.csv")
    table["b_over_dmax"] = np.resize(spacings, len(table))
    styles = GroupStyles.from_pairs(zip(table["inclination_deg"], table["solid_fraction"], strict=True))
    with plot_style():
        legends, labels = _overlaps(figures.fig3_figure(table, styles), "3.6")
    assert legends and len(labels) == 2  # one label per panel
    for legend in legends:
        for label in labels:
            assert not legend.overlaps(label), (legend, label)


def test_slits_legend_leaves_the_critical_label_free(tmp_path):
    from pipeline.report.dem_slits import slits_figure
    from pipeline.report.style import plot_style

    write_dem_slits(tmp_path)
    with plot_style():
        legends, labels = _overlaps(slits_figure(pd.read_csv(Path(tmp_path) / "dem_slits_summary.csv")), "3.6")
    assert legends and len(labels) == 4
    assert not any(legend.overlaps(label) for legend in legends for label in labels)
