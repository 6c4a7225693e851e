"""Manifest -> scene: geometry, walls and their friction, grains, wet-run bed friction."""
import math

import numpy as np
import pytest
from replicate.support import SENSOR_HEIGHTS_M, manifest
from scipy.spatial import cKDTree

from pipeline.replicate.config import dem_config
from pipeline.replicate.scene import (
    BARRIER_THICKNESS_M,
    RELEASE_SOLID_FRACTION,
    build_scene,
    mean_grain_volume,
)


def walls(replica):
    return {w.name: w for w in replica.scene.walls}


def test_a_check_dam_has_one_plate_and_no_posts_and_a_dry_run_no_fluid_terms():
    m = manifest(width_m=0.1, barrier_x_m=0.5, dem={"bed_friction": 0.45, "barrier_friction": 0.2})
    replica = build_scene(m, dem_config(m))
    by_name = walls(replica)
    assert [w.name for w in replica.scene.walls if w.kind == "box"] == ["plate"]
    assert not any(name.startswith("post") for name in by_name) and "catch" not in by_name
    plate = by_name["plate"].params
    assert plate[0] == 0.5 and plate[3] == pytest.approx(0.5 + BARRIER_THICKNESS_M) and plate[5] == 0.3
    # dry: the bed friction is the configured one, no pore-pressure ratio, no wet flag
    assert by_name["bed"].friction == 0.45 and by_name["plate"].friction == 0.2
    assert by_name["side_left"].friction == 0.3 and by_name["back"].friction == 0.3
    assert replica.geometry["pore_pressure_ratio"] is None and replica.flags == []
    assert replica.layout.barrier_walls == ("plate",) and replica.layout.barrier_solid_width_m == 0.1
    assert replica.scene.period[1] == 0  # full width: side walls, not periodic


@pytest.mark.parametrize(("measured", "override", "expected_ratio", "flag"), [
    (0.5, None, 0.5, None),          # the run's measured u/sigma
    (0.5, 0.2, 0.2, None),           # [dem] pore_pressure_ratio wins
    (None, None, 0.0, "dem_no_pore_pressure"),
    (0.99, None, 0.95, None),        # clipped: lambda -> 1 would be a frictionless bed
])
def test_a_wet_run_has_its_bed_friction_reduced_by_the_pore_pressure_ratio(measured, override, expected_ratio, flag):
    table = {"bed_friction": 0.4} | ({} if override is None else {"pore_pressure_ratio": override})
    m = manifest(width_m=0.1, fluid_density_kg_m3=1000.0, dem=table)
    replica = build_scene(m, dem_config(m), measured_pore_pressure_ratio=measured)
    assert walls(replica)["bed"].friction == pytest.approx(0.4 * (1 - expected_ratio))
    assert replica.geometry["pore_pressure_ratio"] == pytest.approx(expected_ratio)
    assert (flag in replica.flags) if flag else replica.flags == []
    # the grains themselves keep their friction: no buoyancy, no drag
    assert replica.scene.material.friction == 0.5 and np.allclose(replica.scene.gravity[1], 0)


def test_a_slit_dam_has_posts_between_the_slits_and_a_catch_wall():
    m = manifest(width_m=0.2, barrier="slit", slit_width_m=0.02, n_slits=2, barrier_x_m=0.6)
    replica = build_scene(m, dem_config(m))
    posts = [w for w in replica.scene.walls if w.name.startswith("post")]
    s = (0.2 - 2 * 0.02) / 3
    assert [w.name for w in posts] == ["post0", "post1", "post2"]
    assert np.ravel([(p.params[1], p.params[4]) for p in posts]) == pytest.approx(
        [0, s, s + 0.02, 2 * s + 0.02, 2 * s + 0.04, 0.2])
    assert walls(replica)["catch"].params[0] == pytest.approx(1.1)
    assert replica.layout.barrier_solid_width_m == pytest.approx(3 * s)
    assert replica.geometry["open_fraction"] == pytest.approx(0.2) and replica.geometry["b_over_dmax"] == pytest.approx(2)


def test_a_periodic_slice_of_a_slit_dam_is_whole_periods_and_flagged():
    m = manifest(width_m=0.2, barrier="slit", slit_width_m=0.05, n_slits=1, dem={"width_m": 0.1})
    replica = build_scene(m, dem_config(m))
    period = 0.075 + 0.05
    assert replica.scene.period[1] == pytest.approx(period) and "side_left" not in walls(replica)
    posts = [w.params for w in replica.scene.walls if w.name.startswith("post")]
    assert np.ravel([(p[1], p[4]) for p in posts]) == pytest.approx([-0.0375, 0.0375, period - 0.0375, period + 0.0375])
    assert replica.geometry["open_fraction"] == pytest.approx(0.05 / period)
    assert replica.layout.barrier_solid_width_m == pytest.approx(0.075)
    assert "dem_periodic_slice" in replica.flags


def test_the_release_fills_the_box_at_the_stated_solid_fraction_and_scale_divides_the_count():
    table = {"release_length_m": 0.2, "release_height_m": 0.1}
    m = manifest(width_m=0.1, dem=table)
    full = build_scene(m, dem_config(m))
    r = full.scene.radius
    expected = RELEASE_SOLID_FRACTION * 0.2 * 0.1 * 0.1 / mean_grain_volume(0.01, 0.6)
    assert full.scene.n_spheres == pytest.approx(expected, abs=1)
    assert r.max() <= 0.005 + 1e-12 and r.min() >= 0.6 * 0.005 - 1e-12
    x = full.scene.x
    assert (x[:, 0] - r >= -0.2 - 1e-12).all() and (x[:, 0] + r <= 0).all() and (x[:, 2] - r >= 0).all()
    pairs = cKDTree(x).query_pairs(0.01, output_type="ndarray")  # neighbours within one Dmax
    gaps = np.linalg.norm(x[pairs[:, 0]] - x[pairs[:, 1]], axis=1) - r[pairs].sum(axis=1)
    assert gaps.min() > 0  # no initial overlap
    coarse = build_scene(m, dem_config(m, scale=0.125))
    assert coarse.scene.n_spheres == pytest.approx(full.scene.n_spheres * 0.125, rel=0.02)
    assert coarse.scene.radius.max() == pytest.approx(0.01, rel=1e-3)  # Dmax x 2 (largest drawn radius)
    assert "dem_coarse_grained" in coarse.flags
    again = build_scene(m, dem_config(m))
    assert np.array_equal(again.scene.x, x) and np.array_equal(again.scene.radius, r)  # seeded


def test_sensor_bands_split_the_face_midway_between_sensors():
    m = manifest(width_m=0.1)
    bands = build_scene(m, dem_config(m)).layout.bands
    z = SENSOR_HEIGHTS_M
    assert [b.name for b in bands] == ["P1", "P2", "P3", "P4"]
    assert [b.z_lo_m for b in bands] == pytest.approx([0, (z[0] + z[1]) / 2, (z[1] + z[2]) / 2, (z[2] + z[3]) / 2])
    assert bands[-1].z_hi_m == 0.3  # the highest band reaches the barrier top


def test_gravity_is_tilted_into_bed_coordinates():
    m = manifest(inclination_deg=30.0, width_m=0.1)
    g = build_scene(m, dem_config(m)).scene.gravity
    assert g == pytest.approx([9.81 * 0.5, 0.0, -9.81 * math.cos(math.radians(30))])
