"""The imposed approach flow: the hydrograph read from a depth record, the approach taken from a
run's reduction, the conveyor cut so that the camera rule reads h, and a small steady replicate
that reproduces an imposed v and h."""
import math

import numpy as np
import pytest
from replicate.support import manifest

import dem
from pipeline.analytical import verdict
from pipeline.replicate import inflow
from pipeline.replicate.config import dem_config
from pipeline.replicate.replica import reduce_replicate, replicate
from pipeline.replicate.sensors import surface_height


def station_record(t):
    """Depth at a station: the front at 0.5 s (a 10 ms rise), the body thinning from 30 to 20 mm
    until the reflected shock at 0.7 s raises it to 60 mm."""
    depth = np.where(t < 0.5, 0.0, np.minimum(1.0, (t - 0.5) / 0.01) * (0.03 - 0.05 * (t - 0.5)))
    return np.where(t >= 0.7, 0.06, depth)


def test_the_hydrograph_runs_from_the_fronts_arrival_to_the_shock_relative_to_h():
    t = np.arange(0.0, 1.0, 0.005)
    times, rel = inflow.hydrograph(t, station_record(t), 0.03, shock_arrival_s=0.7)
    assert times[0] == 0.0 and times[-1] == pytest.approx(0.195, abs=0.006)
    assert max(rel) == pytest.approx(0.0295 / 0.03, abs=0.02) and rel[-1] == pytest.approx(0.0205 / 0.03, abs=0.02)
    assert all(r <= 1.0 for r in rel)
    # no depth before the shock: no hydrograph (a constant h is fed)
    assert inflow.hydrograph(t, np.zeros_like(t), 0.03, 0.7) == ((), ())


def test_the_approach_is_the_reductions_v_h_rho_and_the_record_only_when_h_came_from_it():
    t = np.arange(0.0, 1.0, 0.005)
    tracks, video = {"t_s": t, "depth_station_m": station_record(t)}, {"shock_arrival_s": 0.7}
    reduced = {"velocity_m_s": 2.0, "depth_m": 0.03, "density_kg_m3": 1700.0, "depth_source": "video"}
    fed = inflow.measured_approach(reduced, tracks, video)
    assert (fed.velocity_m_s, fed.depth_m, fed.bulk_density_kg_m3, fed.source) == (2.0, 0.03, 1700.0, "video")
    assert fed.relative_depth(np.array([0.1]))[0] == pytest.approx(1 - 0.05 * 0.1 / 0.03, abs=0.02)
    given = inflow.measured_approach({**reduced, "depth_source": "override"}, tracks, video)
    assert given.source == "values" and given.relative_depth(np.array([0.15]))[0] == 1.0
    assert inflow.measured_approach({**reduced, "velocity_m_s": float("nan")}, tracks, video) is None
    assert inflow.ApproachFlow.from_dict(fed.to_dict()) == fed


@pytest.fixture(scope="module")
def tile():
    material = dem.Material(density=2650.0, youngs_modulus=5e7, restitution=0.5, friction=0.5,
                            contact="hertz", rolling_friction=0.3)
    return inflow.settle_tile(material, 0.01, 0.6, 0.05, True, 0.035, seed=4)


def test_the_conveyor_is_cut_so_that_the_camera_rule_reads_the_measured_depth(tile):
    x, r, length = tile
    assert length == pytest.approx(0.1) and np.all((x[:, 0] >= 0) & (x[:, 0] < length))
    approach = inflow.ApproachFlow(2.0, 0.035, 1800.0)
    head = inflow.head_length(0.035, 12.0)
    assert head == pytest.approx(0.035 / math.tan(math.radians(12.0))) and inflow.head_length(0.035, 12.0, 0.1) == 0.1
    cx, cr, phi = inflow.conveyor(tile, approach, inlet_x_m=1.0, feed_s=0.2, width_m=0.05, d_max_m=0.01, head_m=head)
    assert np.all(cx[:, 0] < 1.0) and 0.45 < phi < 0.62
    body = [surface_height(cx, cr, lo, lo + 0.02, 0.05, 0.01) for lo in np.arange(1.0 - 0.4 - head, 1.0 - head - 0.02, 0.01)]
    assert np.mean(body) == pytest.approx(0.035, rel=0.03)  # the rule on the body reads h
    tip = surface_height(cx, cr, 1.0 - 0.02, 1.0, 0.05, 0.01)
    assert tip < 0.5 * 0.035  # the head slopes up from the inlet
    assert cx[:, 0].min() > 1.0 - (0.4 + head) - 0.011  # feed_s v of body behind the head, no more


def test_the_bed_of_a_uniform_reach_has_friction_tan_theta():
    assert inflow.uniform_bed_friction(20.0) == pytest.approx(0.36397, rel=1e-4)


def test_a_small_steady_replicate_reproduces_the_imposed_v_and_h_rerun_stiffer_when_too_soft():
    """A check dam on a 28 deg slope (not an example slope), v = 1.7 m/s, h = 3.5 Dmax, fed for
    0.12 s on a slice four grains wide: the DEM's v within 5 % and h within 10 %, by the video
    rules on the DEM tracks. The grains start five times softer than the default (E = 1e7 Pa;
    one grain hitting a wall would overlap it by max_overlap only at 3.8 m/s), and the front
    jammed at the dam overlaps past it: the replicate reruns once at STIFFEN_FACTOR x E (the
    default 5e7 Pa) and says so."""
    from pipeline.replicate.replica import STIFFEN_FACTOR

    m = manifest(inclination_deg=28.0, width_m=0.2, barrier_x_m=0.6,
                 dem={"approach": "inflow", "width_m": 0.04, "feed_s": 0.12, "duration_s": 0.35,
                      "time_step_fraction": 0.04, "replicas": 1, "youngs_modulus_pa": 1e7})
    config = dem_config(m)
    target = inflow.ApproachFlow(1.7, 0.035, 1590.0)
    result = replicate({"run_id": "T1", "manifest": m, "config": config.to_dict(), "approach": target.to_dict()})
    assert "dem_stiffened" in result["flags"]
    assert result["config"]["youngs_modulus_pa"] == pytest.approx(1e7 * STIFFEN_FACTOR)
    assert result["max_overlap"] < 0.25
    _, reduced = reduce_replicate(m, result)
    match = verdict.approach_match(target.to_dict(), reduced.values)
    assert match["ok"], match
    assert result["geometry"]["bed_friction"] == pytest.approx(math.tan(math.radians(28.0)))
    assert "dem_too_shallow" not in result["flags"]


def test_the_feed_is_corrected_by_measured_over_dem_when_off_by_more_than_half_the_tolerance():
    target = inflow.ApproachFlow(2.0, 0.04, 1700.0)
    assert inflow.corrected(target, target, 2.04, 0.041) is None  # +2 %, +2.5 %: inside
    fed = inflow.corrected(target, target, 2.16, 0.04)  # 8 % fast: feed slower
    assert fed.velocity_m_s == pytest.approx(2.0 * 2.0 / 2.16) and fed.depth_m == pytest.approx(0.04)
    again = inflow.corrected(target, fed, 2.0 * 1.03, 0.036)  # from a corrected feed: relative to it
    assert again.velocity_m_s == pytest.approx(fed.velocity_m_s / 1.03)
    assert again.depth_m == pytest.approx(0.04 * 0.04 / 0.036)
    assert inflow.corrected(target, target, 4.0, 0.04).velocity_m_s == pytest.approx(2.0 / 1.25)  # bounded
    assert inflow.corrected(target, target, float("nan"), 0.04) is None  # nothing to correct by
