"""Work-precision on a small scene: the finest run has no error, the error falls as dt falls."""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.studies.convergence import reference_spec, run_convergence
from pipeline.studies.runup_scene import build_runup_scene


@pytest.fixture(scope="module")
def table():
    """Fr = 3, B = 0.2 at grain scale 1.5 (~740 spheres), until 0.1 s after the front reaches
    the dam, at three time steps."""
    reference = reference_spec(3.0, 0.2)
    geometry = build_runup_scene(reference.with_(duration_s=1e-3))
    short = reference.with_(duration_s=geometry.stations.x_dam / geometry.u_in + 0.1)
    return run_convergence(short, dt_fractions=(0.1, 0.05, 0.025), grain_scales=(1.5,))


def test_the_finest_run_is_the_reference_with_zero_error(table):
    finest = table[table["reference"]]
    assert len(finest) == 1 and finest["dt_fraction"].iloc[0] == 0.025
    assert finest[["error_f_peak", "error_runup", "error_front_velocity"]].to_numpy().tolist() == [[0, 0, 0]]
    assert (table["dt_over_limit"] < 1).all()  # every step below the stability limit
    np.testing.assert_allclose(table["dt_over_contact_time"], table["dt_fraction"], rtol=0.05)


def test_error_falls_as_the_time_step_falls(table):
    by_dt = table.sort_values("dt_fraction")
    # F'_peak is the first impact's, deterministic: its error falls strictly with dt
    assert np.all(np.diff(by_dt["error_f_peak"].to_numpy()) > 0)
    assert by_dt["error_f_peak"].iloc[-1] < 0.05
    # the face runup comes later, after the grains' motion has become chaotic: noise of a
    # few per cent, not a trend
    assert (by_dt["error_runup"] < 0.1).all()
    # the front of the plug flow moves at the conveyor's speed whatever the step
    assert (by_dt["error_front_velocity"] < 1e-9).all()
    # a finer step costs more wall time
    assert by_dt["run_time_s"].iloc[0] > by_dt["run_time_s"].iloc[-1]
