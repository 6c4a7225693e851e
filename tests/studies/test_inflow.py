"""The conveyor delivers the set depth and velocity at the approach station."""
from __future__ import annotations

import math

import pytest

from pipeline.physics import G_M_S2
from pipeline.studies import RunupSpec, build_runup_scene
from pipeline.studies.sweep import run_runup


def test_inflow_delivers_the_set_h0_and_u0_at_the_approach_station():
    """Before the front reaches the dam nothing disturbs the flow: the measured h0, u0 and
    solid fraction are the conveyor's within 2 %, and the solid volume downstream of the
    approach station grows by the integral of the measured flux m u (rule 7)."""
    spec = RunupSpec(froude=2.0, B=0.0, h0_over_dmax=3.0, stop_on_guard=False)
    geometry = build_runup_scene(spec.with_(duration_s=1e-3))
    result = run_runup(spec.with_(duration_s=0.95 * geometry.stations.x_dam / geometry.u_in))
    m, scene = result.measurement, result.runup
    assert "no_impact" in m.flags  # the front has not reached the dam
    assert m.h0_m == pytest.approx(scene.h_in, rel=0.02)
    assert m.u0_m_s == pytest.approx(scene.u_in, rel=0.01)
    assert m.phi0 == pytest.approx(scene.phi_in, rel=0.02)
    assert m.froude == pytest.approx(2.0, rel=0.02)
    assert m.froude == pytest.approx(m.u0_m_s / math.sqrt(G_M_S2 * m.h0_m))
    assert m.front_velocity_m_s == pytest.approx(scene.u_in, rel=1e-6)  # a rigid plug
    assert m.mass_balance_error < 0.01
