"""Shocks of small check-dam and slit-dam cases (fixtures in conftest.py): they travel upstream,
mass is conserved by the station rules, and h1/h0 follows eq. 5's trends."""
from __future__ import annotations

import math

import pytest

from pipeline.analytical import solve_momentum

#: At B = 0 eq. 5 has no fitted parameter (k = 1, the measured rho1/rho0): the DEM's h1/h0
#: must be within the reference paper's bound of it (trials: eq. 5 5-8 % above the DEM).
CHECK_DAM_TOLERANCE = 0.156


def test_check_dam_shock_travels_upstream_and_conserves_mass(check_dam_fr2):
    m = check_dam_fr2.measurement
    assert not {"no_shock_at_shock_station", "shock_not_through", "no_approach_window"} & set(m.flags)
    t_approach, t_shock_station = m.t_shock_s
    assert t_shock_station < t_approach  # reached the station nearer the dam first
    assert m.shock_speed_m_s > 0 and m.shock_speed_mass_m_s > 0
    assert check_dam_fr2.series.stopped_by_guard
    # exact: the solid volume downstream of the approach station grows by its measured flux
    assert m.mass_balance_error < 0.02
    # the jump condition m0 (u0 + s) = m1 (u1 + s) with the plateau's m1, u1 holds only
    # roughly: the DEM bore is ~10 Dmax wide and keeps compacting behind its midpoint, so the
    # midpoint runs faster than a steady jump would (+15 % here, x2 at Fr = 1; docs/dem_studies.md)
    assert 1.0 <= m.shock_speed_m_s / m.shock_speed_mass_m_s < 1.5


@pytest.mark.parametrize("case", ["check_dam_fr1", "check_dam_fr2"])
def test_check_dam_h1_is_eq5_without_a_fitted_parameter(case, request):
    m = request.getfixturevalue(case).measurement
    model = float(solve_momentum(m.froude, 0.0, 0.0, 1.0, m.density_ratio).H)
    assert m.shock_depth_ratio == pytest.approx(model, rel=CHECK_DAM_TOLERANCE)
    assert 1.0 < m.density_ratio < 1.4  # the deposit is denser than the column inflow


def test_h1_rises_with_froude_number(check_dam_fr1, check_dam_fr2):
    low, high = check_dam_fr1.measurement, check_dam_fr2.measurement
    assert high.froude > 1.8 * low.froude
    assert high.shock_depth_ratio > 1.3 * low.shock_depth_ratio
    assert high.face_runup_ratio > low.face_runup_ratio


def test_open_slits_lower_h1_at_the_same_froude_number(check_dam_fr2, slit_fr2):
    closed, open_ = check_dam_fr2.measurement, slit_fr2.measurement
    assert open_.froude == pytest.approx(closed.froude, rel=0.02)
    assert open_.shock_depth_ratio < 0.8 * closed.shock_depth_ratio
    assert open_.shock_depth_ratio > 1.1  # still a shock
    # grains leave through the slit: the mean velocity behind the shock is B alpha_u u0 > 0
    alpha_u_mass = open_.u1_m_s / (0.5 * open_.u0_m_s)
    assert 0.05 < alpha_u_mass < 1.5
    assert math.isfinite(open_.f_peak_n_per_m) and open_.f_peak_n_per_m > 0
