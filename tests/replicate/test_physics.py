"""Replicates of small scenes (a few hundred grains, seconds each) against what physics requires.

Each scene is a periodic slice four to six grains wide; ``time_step_fraction = 0.04`` (25 steps
per contact) is accurate enough for loads and deposits and halves the cost.
"""
import math

import numpy as np
import pytest
from replicate.support import FRICTIONLESS, manifest

from pipeline.physics import G_M_S2
from pipeline.reduce.signal import default_cutoff_hz, lowpass
from pipeline.replicate.config import dem_config
from pipeline.replicate.replica import reduce_replicate, replicate

FAST = {"time_step_fraction": 0.04}


def run(m, ratio=None):
    """(result, reduced values) of the replicate of manifest ``m``."""
    result = replicate({"run_id": "T1", "manifest": m, "config": dem_config(m).to_dict(),
                        "pore_pressure_ratio": ratio})
    _, reduced = reduce_replicate(m, result)
    return result, reduced.values


def at_rest_means(result, seconds=0.1):
    """Mean over the last ``seconds`` of every wall's force, N (the deposit at rest)."""
    forces = result["arrays"]["wall_forces_n"]
    n = max(1, int(round(seconds / result["record_dt_s"])))
    return {name: forces[-n:, i].mean(axis=0) for i, name in enumerate(result["wall_names"])}


def deposit_density(result, x_barrier, height, inclination_deg):
    """Bulk density of the deposit, kg/m^3: the grains' solid volume in a box in front of the
    face (its lower half, over half its length), over the box volume."""
    x, r = result["arrays"]["final_x_m"], result["arrays"]["radius_m"]
    length = 0.5 * height / math.tan(math.radians(inclination_deg))
    box = (x[:, 0] > x_barrier - length) & (x[:, 0] < x_barrier) & (x[:, 2] < 0.5 * height)
    solid = 4.0 / 3.0 * math.pi * np.sum(r[box] ** 3)
    return 2650.0 * solid / (length * result["geometry"]["width_m"] * 0.5 * height)


def weight_along_slope(result, inclination_deg):
    return result["mass_kg"] * G_M_S2 * math.sin(math.radians(inclination_deg))


@pytest.fixture(scope="module")
def frictionless_check():
    # frictionless grains come to rest as a fluid would: a pool with a level surface, K = 1;
    # the pool (about 0.21 m long) stops short of the back wall (0.42 m from the face)
    m = manifest(inclination_deg=20.0, width_m=0.2, barrier_x_m=0.3,
                 dem={**FRICTIONLESS, **FAST, "restitution": 0.2, "width_m": 0.04,
                      "release_length_m": 0.12, "release_height_m": 0.07})
    return m, *run(m)


@pytest.fixture(scope="module")
def frictional_check():
    m = manifest(inclination_deg=30.0, width_m=0.2, barrier_x_m=0.3,
                 dem={**FAST, "width_m": 0.04, "release_length_m": 0.12, "release_height_m": 0.07})
    return m, *run(m)


def test_a_frictionless_deposit_loads_the_check_dam_hydrostatically(frictionless_check):
    m, result, values = frictionless_check
    assert result["stop_reason"] == "static_barrier_load"
    walls = at_rest_means(result)
    width = result["geometry"]["width_m"]
    # nothing but the plate can hold the pool: its load is the pool's weight along the slope
    assert walls["back"][0] == 0.0
    assert walls["plate"][0] == pytest.approx(weight_along_slope(result, 20.0), rel=0.02)
    # hydrostatic: F' = 1/2 rho_b g cos(theta) H^2, H the deposit's height at the face; the face
    # track gives the top of the highest grains, the continuum surface of a random packing lies
    # about half a grain lower (the centres of the top layer)
    top = result["arrays"]["face_height_m"][-1]
    height = top - 0.5 * result["geometry"]["d_max_m"]
    rho_b = deposit_density(result, 0.3, height, 20.0)
    assert 0.55 * 2650 < rho_b < 0.66 * 2650  # a random packing of spheres
    hydrostatic = 0.5 * rho_b * G_M_S2 * math.cos(math.radians(20.0)) * height**2
    static = walls["plate"][0] / width
    assert static == pytest.approx(hydrostatic, rel=0.20)
    # the reduction's static load (pressure profile of the four virtual sensors) agrees with the
    # plate's total force, and the runup at impact exceeds both the approach depth and the deposit
    assert values["static_f_n_per_m"] == pytest.approx(static, rel=0.10)
    assert values["runup_ratio"] > 1.0 and values["runup_m"] > top


def test_a_frictional_deposit_is_held_by_plate_and_bed_within_coulomb_bounds(frictional_check):
    m, result, values = frictional_check
    assert result["stop_reason"] in ("static_barrier_load", "grains_at_rest")
    walls = at_rest_means(result)
    weight = result["mass_kg"] * G_M_S2
    theta = math.radians(30.0)
    plate, bed, back = walls["plate"], walls["bed"], walls["back"]
    # at rest the walls hold the whole weight: along the slope and normal to the bed (the force
    # on a wall is the grains' push: minus their weight's components)
    total = sum(walls.values())
    assert total[0] == pytest.approx(weight * math.sin(theta), rel=0.02)
    assert total[2] == pytest.approx(-weight * math.cos(theta), rel=0.02)
    # the bed's share is Coulomb-limited, so the plate carries at least M g (sin - mu cos) theta,
    # at most M g (sin + mu cos) theta (a pile locked in by the impact can push back up the slope)
    mu = 0.4
    assert abs(bed[0]) <= mu * abs(bed[2]) * 1.01
    assert back[0] == 0.0
    assert weight * (math.sin(theta) - mu * math.cos(theta)) <= plate[0] <= weight * (math.sin(theta) + mu * math.cos(theta))
    assert values["static_f_n_per_m"] == pytest.approx(plate[0] / result["geometry"]["width_m"], rel=0.10)
    assert values["runup_ratio"] > 1.0


@pytest.mark.parametrize(("b_over_dmax", "retained"), [(0.8, True), (5.0, False)])
def test_a_narrow_slit_jams_and_a_wide_one_lets_most_material_pass(b_over_dmax, retained):
    d = 0.01 if retained else 0.02
    b = b_over_dmax * d
    post = 0.032 if retained else 0.01  # one period of the slice: a post and a slit
    m = manifest(inclination_deg=30.0, width_m=2 * post + b, barrier="slit", slit_width_m=b, n_slits=1,
                 barrier_x_m=0.3, d_max_m=d,
                 dem={**FAST, "d_min_ratio": 1.0 if retained else 0.6, "duration_s": 1.5,
                      "release_length_m": 0.12 if retained else 0.15, "release_height_m": 0.06})
    result, values = run(m)
    passed = result["arrays"]["passed_fraction"][-1]
    x = result["arrays"]["final_x_m"]
    assert passed == pytest.approx(np.mean(x[:, 0] > 0.3 + 0.02))
    if retained:  # monodisperse grains wider than the slit: nothing gets through
        assert result["geometry"]["b_over_dmax"] == pytest.approx(0.8) and passed < 0.02
    else:
        assert result["geometry"]["b_over_dmax"] == pytest.approx(5.0) and passed > 0.5


def test_the_peak_load_rises_with_the_froude_number():
    # the same release at 30 deg on beds made slippery by a rising pore-pressure ratio (a wet
    # run's lambda): faster, thinner flows, higher Fr, higher peak load
    froude, peak = [], []
    for ratio in (0.0, 0.4, 0.8):
        m = manifest(inclination_deg=30.0, width_m=0.2, barrier_x_m=0.8, d_max_m=0.02, fluid_density_kg_m3=1000.0,
                     dem={**FAST, "bed_friction": 0.5, "pore_pressure_ratio": ratio, "width_m": 0.08,
                          "release_length_m": 0.2, "release_height_m": 0.08, "duration_s": 1.5})
        result, values = run(m)
        assert result["geometry"]["bed_friction"] == pytest.approx(0.5 * (1 - ratio))
        # F'(t) as the barrier's total x-force per unit width, low-passed as the reduction filters
        # its sensors (the virtual sensors' profile integrates to it exactly)
        rate = 1.0 / result["record_dt_s"]
        force = result["arrays"]["barrier_force_x_n"] / result["geometry"]["barrier_solid_width_m"]
        froude.append(values["froude"])
        peak.append(float(lowpass(force, rate, default_cutoff_hz(rate)).max()))
    # the check is F' against Fr (how lambda orders the speeds on these small, noisy scenes is
    # not the question): over a real spread of Fr, the fastest flow's peak is the higher one
    # (the middle one is left free: one grain-scale surge more or less moves a peak ~20 %)
    order = np.argsort(froude)
    assert max(froude) > 1.3 * min(froude), froude
    assert peak[order[-1]] > 1.1 * peak[order[0]], (froude, peak)
