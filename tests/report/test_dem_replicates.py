"""The report's DEM replicates section: absent without replicates, one row per replicated run
with the experiment's and the DEM's values side by side."""
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.report.dem_replicates import replicate_figure, replicate_section
from pipeline.report.inputs import CampaignInputs


def _inputs(with_dem: bool) -> CampaignInputs:
    results = pd.DataFrame({"run_id": ["A", "B", "C"], "velocity_m_s": [2.0, 2.5, 3.0],
                            "depth_m": [0.03, 0.04, 0.05], "froude": [3.7, 4.0, 4.3],
                            "f_peak_n_per_m": [900.0, 1200.0, 1500.0], "runup_m": [0.15, 0.2, 0.25]})
    comparison = pd.DataFrame({"run_id": ["A", "B", "C"], "alpha_u": [0.3] * 3})
    if with_dem:  # C has no replicate
        comparison = comparison.assign(
            dem_froude=[5.0, 6.0, np.nan], dem_velocity_m_s=[3.0, 3.5, np.nan], dem_depth_m=[0.02, 0.03, np.nan],
            dem_f_peak_n_per_m=[1000.0, 1100.0, np.nan], dem_runup_m=[0.3, 0.31, np.nan],
            dem_H_momentum_rel_dev=[0.1, -0.05, np.nan], dem_max_abs_momentum_rel_dev=[0.1, 0.1, 0.1],
            dem_n_particles=[1500, 1600, np.nan], dem_wall_s=[40.0, 50.0, np.nan])
    return CampaignInputs(out_dir=Path("."), results=results, comparison=comparison)


def test_no_replicates_no_section():
    assert replicate_section(_inputs(False)) is None
    assert replicate_section(CampaignInputs(out_dir=Path("."))) is None


def test_the_section_pairs_experiment_and_dem_per_replicated_run():
    section = replicate_section(_inputs(True))
    table = next(block for block in section.blocks if hasattr(block, "rows"))
    assert [row[0] for row in table.rows] == ["A", "B"]  # C was not replicated
    header = table.columns
    a = dict(zip(header, table.rows[0], strict=True))
    assert (a["v (m/s) exp."], a["v (m/s) DEM"]) == ("2", "3")
    assert (a["F'_peak (N/m) exp."], a["F'_peak (N/m) DEM"]) == ("900", "1000")
    text = " ".join(block.text for block in section.blocks if hasattr(block, "text"))
    assert "2 runs replicated" in text and "10 %" in text and "90 s of wall time" in text
    fig = replicate_figure(pd.DataFrame(_inputs(True).comparison.iloc[:2]), _inputs(True))
    assert len(fig.axes) == 4
