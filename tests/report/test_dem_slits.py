"""The report's DEM slit-size study section from hand-made dem_slits_*.csv tables: absent without
the study, figure and tables with it, a warning for a bad file; and its place beside Fig. 3."""
from __future__ import annotations

from pathlib import Path

import pytest
from report.support import SLIT_GROUPS, SLIT_SPACINGS, probe, write_dem_comparison, write_dem_slits

from pipeline.report import build_report
from pipeline.report.build import build_document
from pipeline.report.dem_slits import SLITS_CLAIMS_CSV, SLITS_CSV, SLITS_SUMMARY_CSV, slits_section
from pipeline.report.document import Figure, Paragraph, Table
from pipeline.report.inputs import CampaignInputs


def _blocks(section, kind) -> list:
    return [b for b in section.blocks if isinstance(b, kind)]


def test_reads_the_tables_as_pipeline_dem_slits_writes_them(tmp_path):
    """Cases by hand through the study's own writer (summary, claims), then the section."""
    import numpy as np
    import pandas as pd

    from pipeline.studies import slits

    rng = np.random.default_rng(0)
    rows = []
    for group, incl, cs in SLIT_GROUPS:
        for b in SLIT_SPACINGS:
            for replica in range(2):
                row = dict.fromkeys(slits.CASE_COLUMNS, 1.0)
                row.update(group=group, inclination_deg=incl, solid_fraction=cs, b_over_dmax=b, replica=replica,
                           barrier_type="check" if b == 0 else "slit", B=b / 10, approach_ok=True, flags="",
                           alpha1=1.6 + 0.05 * rng.standard_normal(), alpha2=(3.0 if b <= 1.8 else 2.2) + 0.1 * replica,
                           runup_m=0.1, runup_ratio=3.0, passed_fraction=b / 6)
                rows.append(row)
    slits.write_study(tmp_path, pd.DataFrame(rows, columns=list(slits.CASE_COLUMNS)))
    assert (tmp_path / SLITS_CSV).is_file()
    section = slits_section(tmp_path)
    assert not [p for p in _blocks(section, Paragraph) if p.kind == "warning"]
    claims, summary = _blocks(section, Table)
    assert {row[0] for row in claims.rows} == {g for g, *_ in SLIT_GROUPS}
    assert all(row[-1] in ("yes", "no", "n/a") for row in claims.rows)
    assert {row[summary.columns.index("replicas")] for row in summary.rows} == {"2"}
    assert len(_blocks(section, Figure)[0].draw().axes) == 4


def test_no_study_no_section(tmp_path):
    assert slits_section(tmp_path) is None


def test_section_has_figure_claims_and_summary(tmp_path):
    write_dem_slits(tmp_path)
    section = slits_section(tmp_path)
    assert (section.title, section.anchor) == ("Slit-size study by DEM", "dem-slits")
    assert "20-0.4, 25-0.6" in _blocks(section, Paragraph)[0].text
    figure = _blocks(section, Figure)[0]
    assert "shown as it is, not tuned to the paper" in figure.caption
    fig = figure.draw()
    assert [ax.get_ylabel()[:2] for ax in fig.axes] == ["α1", "α2", "pa", "ru"]
    for ax in fig.axes:
        assert len(ax.containers) == len(SLIT_GROUPS)  # one error-bar line per group
        assert min(ax.containers[0].lines[0].get_xdata()) == 0.0  # the check dam at b/Dmax = 0
        assert any(list(line.get_xdata()) == [3.6, 3.6] and line.get_linestyle() == "--" for line in ax.lines)
    claims, summary = _blocks(section, Table)
    assert claims.rows[1] == ["20-0.4", "alpha2 drops 23 % from 1.8 to 3.6", "-23 %", "-27 %", "no"]
    assert claims.rows[0][-1] == "n/a" and claims.row_kinds == ["", "warning"]
    assert len(summary.rows) == len(SLIT_GROUPS) * len(SLIT_SPACINGS)
    row = dict(zip(summary.columns, summary.rows[-1], strict=True))
    assert (row["group (θ-Cs)"], row["b/Dmax (–)"], row["α2 ± spread (–)"], row["approach ok"]) == \
        ("25-0.6", "5", "2.20 ± 0.20", "yes")


@pytest.mark.parametrize("content", ["", "group,b_over_dmax\n20-0.4,1.2\n", "\x00\xff\xfe garbage \"\n\x00"])
def test_malformed_summary_gives_a_warning(tmp_path, content):
    (tmp_path / SLITS_SUMMARY_CSV).write_bytes(content.encode("latin-1"))
    section = slits_section(tmp_path)
    [paragraph] = section.blocks
    assert paragraph.kind == "warning" and SLITS_SUMMARY_CSV in paragraph.text


def test_missing_claims_gives_a_warning_beside_the_figure(tmp_path):
    write_dem_slits(tmp_path, claims=False)
    section = slits_section(tmp_path)
    assert _blocks(section, Figure)
    assert any(p.kind == "warning" and SLITS_CLAIMS_CSV in p.text for p in _blocks(section, Paragraph))


def test_placed_after_the_fig3_section(tmp_path):
    write_dem_slits(tmp_path)
    summary = build_document(CampaignInputs(out_dir=Path(tmp_path))).sections[0]
    anchors = [getattr(b, "anchor", None) for b in summary.blocks]
    assert anchors.index("dem-slits") == anchors.index("fig3") + 1


def test_report_shows_both_dem_sections(tmp_path):
    write_dem_comparison(tmp_path)
    write_dem_slits(tmp_path)
    result = build_report(tmp_path)
    page = probe(result.html_path.read_text("utf-8"))
    assert {"dem-slits", "dem-approach", "dem-prediction"} <= page.ids
    text = "".join(page.text)
    assert "Figure not shown" not in text
    assert "approach MISSED" in text and "differs" in text and "alpha2 drops 23 %" in text
