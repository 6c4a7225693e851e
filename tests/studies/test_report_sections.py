"""The report's sweep section and work-precision figure, from files as the studies write them."""
from __future__ import annotations

import numpy as np
from studies.support import synthetic_table

from pipeline.report.dem_studies import sweep_section
from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.inputs import load_inputs
from pipeline.report.numerics import _work_precision
from pipeline.report.style import plot_style
from pipeline.studies.convergence import work_precision_table, write_work_precision
from pipeline.studies.sweep import fit_sweep, write_sweep


def _draw(figure: Figure):
    with plot_style():
        fig = figure.draw()
    return fig


def test_no_sweep_csv_no_section(tmp_path):
    assert sweep_section(tmp_path) is None


def test_sweep_section_has_the_map_the_table_and_the_figure(tmp_path):
    table = synthetic_table(alpha_u=0.5)
    table.loc[0, "shock_depth_ratio"] = np.nan
    table, fit = fit_sweep(table)
    table["face_runup_ratio"] = table["shock_depth_ratio"] * 1.1
    write_sweep(tmp_path, table, fit)
    section = sweep_section(tmp_path)
    assert isinstance(section, Section) and section.anchor == "dem-sweep"
    text = " ".join(b.text for b in section.blocks if isinstance(b, Paragraph))
    assert "alpha_u = 0.5" in text and "No DEM h1" in text and "Fr 1, B 0" in text
    tables = [b for b in section.blocks if isinstance(b, Table)]
    assert tables[0].columns == ["Fr set (–)", "B = 0", "B = 0.2", "B = 0.4"]
    assert tables[0].rows[0][1] == "no DEM h1" and tables[0].rows[1][1] == "+0.0 %"
    assert len(tables[1].rows) == len(table)
    (figure,) = [b for b in section.blocks if isinstance(b, Figure)]
    fig = _draw(figure)
    ax = fig.axes[0]
    assert len(ax.lines) == 3  # eq. 5 for each B
    assert len(ax.collections) == 3 * 3  # band, h1 and face points per B


def test_work_precision_figure_has_one_series_per_scale_and_panel_per_error(tmp_path):
    rows = []
    for scale, base in ((0.75, 8.0), (1.5, 1.0)):
        for fraction in (0.1, 0.05, 0.01):
            rows.append({"grain_scale": scale, "dt_fraction": fraction, "dt_s": fraction * 1e-3,
                         "run_time_s": base / fraction, "f_peak_n_per_m": 100 * (1 + fraction * scale),
                         "runup_m": 0.1 * (1 + fraction), "front_velocity_m_s": 1.0 + 0.01 * scale,
                         "n_spheres": 100, "flags": ""})
    write_work_precision(tmp_path, work_precision_table(rows))
    inputs = load_inputs(tmp_path)
    section = Section("DEM work-precision", "dem-work-precision")
    _work_precision(inputs, section)
    (figure,) = [b for b in section.blocks if isinstance(b, Figure)]
    assert "grains × 0.75" in figure.caption
    fig = _draw(figure)
    assert [a.get_title() for a in fig.axes] == ["F'_peak", "face runup", "front velocity"]
    assert fig.axes[0].get_xscale() == "log" and fig.axes[0].get_yscale() == "log"
    assert [len(a.lines) for a in fig.axes] == [2, 2, 1]  # front velocity exact at scale 0.75


def test_work_precision_absent_keeps_its_paragraph(tmp_path):
    section = Section("DEM work-precision", "dem-work-precision")
    _work_precision(load_inputs(tmp_path), section)
    (paragraph,) = section.blocks
    assert paragraph.text.startswith("Absent: no DEM work-precision study") and paragraph.kind == "missing"
