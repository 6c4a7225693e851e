"""The fit of alpha_u on a sweep and the within-15.6 % verdicts, on tables of known answer."""
from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from studies.support import synthetic_table

from pipeline.analytical import momentum_runup_froude_limit, solve_momentum
from pipeline.studies.sweep import (
    NO_DEM_H1,
    NO_MODEL_SHOCK,
    OUTSIDE,
    WITHIN,
    fit_sweep,
    summary_text,
    within_map,
)


def test_fit_recovers_a_known_alpha_u_exactly():
    table, fit = fit_sweep(synthetic_table(alpha_u=0.6, ratio=1.2))
    assert fit.fit.alpha_u == pytest.approx(0.6, abs=1e-9)
    assert np.all(table["alpha_u"] == fit.fit.alpha_u)
    np.testing.assert_allclose(table["deviation"], 0.0, atol=1e-9)
    assert set(table["within_15_6"]) == {WITHIN}
    assert fit.counts[WITHIN] == len(table)


def test_a_given_density_ratio_is_used_instead_of_the_measured_one():
    table, fit = fit_sweep(synthetic_table(alpha_u=0.6, ratio=1.2), density_ratio=1.0)
    np.testing.assert_array_equal(table["model_density_ratio"], 1.0)
    assert fit.fit.alpha_u != pytest.approx(0.6, abs=1e-3)  # the wrong closure: another alpha_u


def test_verdicts_say_outside_no_model_shock_and_no_dem_h1():
    table = synthetic_table(alpha_u=0.6, ratio=1.0)
    table.loc[0, "shock_depth_ratio"] *= 1.5  # a DEM point far from eq. 5 (B = 0: no pull on alpha_u)
    table.loc[1, "shock_depth_ratio"] = np.nan  # a case whose h1 was not measured
    limit = float(momentum_runup_froude_limit(0.4, 0.6))
    extra = table.iloc[[-1]].copy()
    # past the Froude limit, with the depth of eq. 5's root continued there (no pull on the fit)
    root = float(solve_momentum(limit + 1.0, 0.4, 0.6).H_root)
    extra["froude_set"], extra["froude"], extra["shock_depth_ratio"] = 10.0, limit + 1.0, root
    table = pd.concat([table, extra], ignore_index=True)
    marked, fit = fit_sweep(table)
    assert fit.fit.alpha_u == pytest.approx(0.6, abs=1e-6)
    assert marked.loc[1, "within_15_6"] == NO_DEM_H1
    assert marked.loc[len(marked) - 1, "within_15_6"] == NO_MODEL_SHOCK
    assert np.isnan(marked.loc[len(marked) - 1, "H_model"])  # inadmissible: no number
    assert marked.loc[0, "within_15_6"] == OUTSIDE
    assert fit.counts == {WITHIN: len(marked) - 3, OUTSIDE: 1, NO_MODEL_SHOCK: 1, NO_DEM_H1: 1}
    grid = within_map(marked)
    assert grid.loc[10.0, 0.4] == NO_MODEL_SHOCK
    assert grid.loc[2.0, 0.0] == NO_DEM_H1
    assert grid.loc[1.0, 0.0].endswith("(out)")
    text = summary_text(marked, fit)
    assert "no model shock" in text and "(Fr 10, B 0.4)" in text


def test_no_measured_case_gives_no_fit_and_says_so():
    table = synthetic_table()
    table["shock_depth_ratio"] = np.nan
    marked, fit = fit_sweep(table)
    assert fit.fit is None and "nothing to fit" in fit.message
    assert set(marked["within_15_6"]) == {NO_DEM_H1}


def test_check_dams_alone_leave_alpha_u_unfitted_but_compare_eq5():
    """At B = 0 eq. 5 does not contain alpha_u: a sweep of check dams only gives no alpha_u (not
    a meaningless number from a flat objective) and still compares eq. 5 with every case."""
    table = synthetic_table(alpha_u=0.6, ratio=1.1)
    table = table[table["B"] == 0].reset_index(drop=True)
    assert len(table) >= 2
    marked, fit = fit_sweep(table)
    assert fit.fit is None and "does not depend on alpha_u" in fit.message
    assert np.isnan(marked["alpha_u"]).all()
    np.testing.assert_allclose(marked["deviation"], 0.0, atol=1e-9)
    assert set(marked["within_15_6"]) == {WITHIN}
    assert "no fit: every case" in summary_text(marked, fit)
