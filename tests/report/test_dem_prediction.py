"""The DEM section's approach match and impact prediction against the experiment, from a
comparison.csv and results.csv made by hand (and one written by the comparison's own writer)."""
from __future__ import annotations

import numpy as np
import pandas as pd
from report.support import DEM_EXPERIMENT, DEM_MATCHED, DEM_MISSED, DEM_NONE, write_dem_comparison

from pipeline.report.dem_replicates import PREDICTED, replicate_section
from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.inputs import load_inputs


def _sub(section: Section, anchor: str) -> Section:
    return next(b for b in section.blocks if isinstance(b, Section) and b.anchor == anchor)


def _blocks(section: Section, kind) -> list:
    return [b for b in section.blocks if isinstance(b, kind)]


def _section(out) -> Section:
    return replicate_section(load_inputs(out))


def test_approach_row_per_replicated_run(tmp_path):
    write_dem_comparison(tmp_path)
    table = _blocks(_sub(_section(tmp_path), "dem-approach"), Table)[0]
    rows = {row[0]: row for row in table.rows}
    assert set(rows) == {DEM_MATCHED, DEM_MISSED}  # the run without a replicate is skipped
    assert rows[DEM_MATCHED][1:] == ["2", "approach matched: v +2.1 %, h +1.6 %, ρ -14 %", "5/6"]
    assert rows[DEM_MISSED][2] == "approach MISSED: v +8.0 %, h +2.0 %, ρ -12 %: not compared"
    assert table.row_kinds == ["", "warning"]


def test_prediction_table_shows_each_quantity_and_verdict(tmp_path):
    write_dem_comparison(tmp_path)
    section = _sub(_section(tmp_path), "dem-prediction")
    table = _blocks(section, Table)[0]
    assert table.columns == ["run", "quantity", "experiment ± u", "DEM mean ± spread", "(DEM − exp.) / u_c",
                             "verdict"]
    assert len(table.rows) == 2 * len(DEM_EXPERIMENT)
    by_key = {(row[0], row[1]): row for row in table.rows}
    assert by_key[(DEM_MATCHED, "α2 (–)")][2:] == ["3.00 ± 0.15", "4.500 ± 0.060", "+9.3", "differs"]
    assert by_key[(DEM_MATCHED, "P_peak (kPa)")][2:] == ["20.0 ± 1.0", "20.40 ± 0.40", "+0.4", "agrees"]
    assert by_key[(DEM_MATCHED, "runup (mm)")][2] == "150.0 ± 7.5"
    assert {row[5] for row in table.rows if row[0] == DEM_MISSED} == {"not compared"}
    assert not any(row[0] == DEM_NONE for row in table.rows)
    width = max(sum(len(c) for c in row) for row in [table.columns] + table.rows)
    assert width < 100  # fits the page at a readable size
    text = _blocks(section, Paragraph)[0].text
    assert "agrees 5, differs 1, not compared 6" in text


def test_one_to_one_figure_has_a_panel_per_quantity(tmp_path):
    write_dem_comparison(tmp_path)
    figure = _blocks(_sub(_section(tmp_path), "dem-prediction"), Figure)[0]
    fig = figure.draw()
    axes = [ax for ax in fig.axes if ax.axison]
    assert len(axes) == len(PREDICTED)
    assert [ax.get_xlabel() for ax in axes][:2] == ["experiment P_peak (kPa)", "experiment F'_peak (N/m)"]
    assert all(ax.get_ylabel().startswith("DEM ") for ax in axes)
    for ax in axes:
        assert len(ax.containers) == 2  # agrees or differs for R-OK, not compared for R-MISS
        assert any(line.get_linestyle() == "--" for line in ax.lines)  # 1:1


def test_older_comparison_gives_notes(tmp_path):
    write_dem_comparison(tmp_path, predicted=(), approach=False)
    section = _section(tmp_path)
    for anchor in ("dem-approach", "dem-prediction"):
        sub = _sub(section, anchor)
        assert not _blocks(sub, Table) and not _blocks(sub, Figure)
        assert "older “pipeline dem”" in _blocks(sub, Paragraph)[0].text
    assert _blocks(section, Table)  # the replicate table above is still shown


def test_missing_quantity_is_named_and_left_out(tmp_path):
    write_dem_comparison(tmp_path, predicted=("alpha1", "alpha2"))
    section = _sub(_section(tmp_path), "dem-prediction")
    assert "lacks the DEM value or verdict of p_peak_pa, f_peak_n_per_m, runup_m, static_f_n_per_m" in \
        " ".join(p.text for p in _blocks(section, Paragraph))
    assert {row[1] for row in _blocks(section, Table)[0].rows} == {"α1 (–)", "α2 (–)"}
    fig = _blocks(section, Figure)[0].draw()
    assert len([ax for ax in fig.axes if ax.axison]) == 2


def test_reads_the_comparison_as_pipeline_dem_writes_it(tmp_path):
    """The section's columns are the writer's: comparison_table with DEM results, written and read back."""
    from pipeline.analytical.tables import DEM_PREDICTED, comparison_table, write_comparison_csv

    assert tuple(q for q, *_ in PREDICTED) == DEM_PREDICTED
    results = pd.DataFrame({"run_id": ["X1", "X2"], "barrier_type": "check", "B": 0.0,
                            "velocity_m_s": [2.0, 2.0], "depth_m": [0.03, 0.03], "froude": [3.7, 3.7],
                            "shock_depth_ratio": [2.0, 2.0]})
    dem = results[["run_id", "velocity_m_s", "depth_m", "froude", "barrier_type", "B"]].copy()
    dem.loc[1, "velocity_m_s"] = 2.4  # X2's approach misses by 20 %
    for q, value in DEM_EXPERIMENT.items():
        results[q], results[f"{q}_u"] = value, 0.05 * value
        dem[q], dem[f"dem_{q}_spread"] = (2.0 if q == "alpha2" else 1.0) * value, 0.01 * value
    dem = dem.assign(dem_n_particles=1000, dem_wall_s=10.0, dem_replicas=2, flags="",
                     dem_velocity_match_rel_dev=[0.0, 0.2], dem_depth_match_rel_dev=0.0,
                     dem_density_match_rel_dev=-0.1)
    write_comparison_csv(comparison_table(results, alpha_u=0.5, dem_results=dem), tmp_path / "comparison.csv")
    results.to_csv(tmp_path / "results.csv", index=False)
    section = _section(tmp_path)
    approach = {row[0]: row[2] for row in _blocks(_sub(section, "dem-approach"), Table)[0].rows}
    assert approach["X1"].startswith("approach matched: v +0.0 %")
    assert approach["X2"].startswith("approach MISSED: v +20 %")
    verdicts = {(row[0], row[1]): row[5] for row in _blocks(_sub(section, "dem-prediction"), Table)[0].rows}
    assert verdicts[("X1", "α2 (–)")] == "differs" and verdicts[("X1", "α1 (–)")] == "agrees"
    assert verdicts[("X2", "α1 (–)")] == "not compared"
    assert np.isfinite(pd.read_csv(tmp_path / "comparison.csv")["dem_alpha2_u_c"]).all()
