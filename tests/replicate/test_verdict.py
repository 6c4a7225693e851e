"""Replica statistics, the approach match and the verdicts, on constructed numbers."""
import math

import numpy as np
import pandas as pd
import pytest

from pipeline.analytical import verdict
from pipeline.analytical.tables import comparison_table


def test_the_spread_is_the_sample_standard_deviation_of_the_replicas():
    rows = [{"p_peak_pa": 10.0, "alpha1": 1.0}, {"p_peak_pa": 12.0, "alpha1": 1.2}, {"p_peak_pa": 14.0, "alpha1": math.nan}]
    stats = verdict.summarise(rows)
    assert stats["p_peak_pa"] == pytest.approx((12.0, 2.0))
    assert stats["alpha1"][0] == pytest.approx(1.1) and stats["alpha1"][1] == pytest.approx(np.std([1.0, 1.2], ddof=1))
    assert math.isnan(verdict.summarise(rows[:1])["p_peak_pa"][1])  # one replica: no spread


@pytest.mark.parametrize(("dv", "dh", "ok"), [(0.049, 0.099, True), (0.051, 0.0, False), (0.0, -0.101, False),
                                              (-0.049, -0.099, True)])
def test_the_approach_matches_within_5_percent_in_v_and_10_percent_in_h(dv, dh, ok):
    target = {"velocity_m_s": 2.0, "depth_m": 0.04, "bulk_density_kg_m3": 1600.0}
    dem = {"velocity_m_s": 2.0 * (1 + dv), "depth_m": 0.04 * (1 + dh), "density_kg_m3": 1500.0}
    match = verdict.approach_match(target, dem)
    assert match["ok"] is ok
    assert match["velocity_rel_dev"] == pytest.approx(dv) and match["density_rel_dev"] == pytest.approx(-1 / 16)
    assert verdict.approach_match(target, {"velocity_m_s": math.nan, "depth_m": 0.04})["ok"] is False


def test_a_verdict_combines_the_experiments_uncertainty_with_the_dem_spread():
    # u_c = hypot(3, 4) = 5: agreement up to 2 u_c = 10
    assert verdict.verdict(100.0, 3.0, 109.9, 4.0) == (verdict.AGREES, pytest.approx(5.0))
    assert verdict.verdict(100.0, 3.0, 110.1, 4.0)[0] == verdict.DIFFERS
    assert verdict.verdict(100.0, 3.0, 90.1, 4.0)[0] == verdict.AGREES
    assert verdict.verdict(100.0, math.nan, 101.0, math.nan)[0] == verdict.DIFFERS  # no u at all: exact only
    assert verdict.verdict(100.0, 3.0, 100.0, 4.0, comparable=False)[0] == verdict.NOT_COMPARED
    assert verdict.verdict(math.nan, 3.0, 100.0, 4.0)[0] == verdict.NOT_COMPARED


def _tables():
    results = pd.DataFrame({
        "run_id": ["A", "B", "C"], "barrier_type": ["check"] * 3, "froude": [3.0] * 3, "B": [0.0] * 3,
        "velocity_m_s": [2.0] * 3, "depth_m": [0.04] * 3, "p_peak_pa": [10000.0] * 3, "p_peak_pa_u": [500.0] * 3,
        "f_peak_n_per_m": [800.0] * 3, "f_peak_n_per_m_u": [40.0] * 3, "alpha1": [1.5] * 3, "alpha1_u": [0.1] * 3,
        "alpha2": [3.0] * 3, "alpha2_u": [0.2] * 3, "runup_m": [0.2] * 3, "runup_m_u": [0.005] * 3,
        "static_f_n_per_m": [100.0] * 3, "static_f_n_per_m_u": [10.0] * 3, "shock_depth_ratio": [2.0] * 3,
        "runup_ratio": [5.0] * 3,
    })
    dem = results.drop(columns=[c for c in results if c.endswith("_u")]).copy()
    dem["p_peak_pa"] = [10900.0, 12500.0, 10000.0]  # A within 2 u_c, B outside, C would agree...
    dem["dem_p_peak_pa_spread"] = [300.0, 300.0, 300.0]
    dem["dem_n_particles"] = [1000, 1000, 1000]
    dem["dem_replicas"] = [3, 3, 3]
    dem["dem_velocity_match_rel_dev"] = [0.01, -0.02, 0.08]  # ... but C missed its approach flow
    dem["dem_depth_match_rel_dev"] = [0.02, 0.05, 0.01]
    dem["dem_approach_ok"] = [True, True, False]
    dem["flags"] = ["", "", "dem_approach_mismatch"]
    return results, dem


def test_comparison_csv_gives_a_verdict_only_where_the_approach_matched():
    results, dem = _tables()
    table = comparison_table(results, alpha_u=0.6, dem_results=dem).set_index("run_id")
    assert list(table["dem_p_peak_pa_verdict"]) == ["agrees", "differs", "not compared"]
    assert table.loc["A", "dem_p_peak_pa_u_c"] == pytest.approx(math.hypot(500.0, 300.0))
    assert list(table["dem_comparable"]) == [True, True, False]
    assert table.loc["C", "dem_agreements"] == "" or table.loc["C", "dem_agreements"].endswith("/0")
    # no spread for alpha1 in the DEM table: judged on the experiment's u alone
    assert table.loc["A", "dem_alpha1_verdict"] == "agrees" and table.loc["A", "exp_alpha1_u"] == 0.1


def test_a_too_shallow_replicate_is_not_compared():
    results, dem = _tables()
    dem.loc[0, "flags"] = "dem_too_shallow"
    table = comparison_table(results, alpha_u=0.6, dem_results=dem).set_index("run_id")
    assert table.loc["A", "dem_p_peak_pa_verdict"] == "not compared" and not table.loc["A", "dem_comparable"]
