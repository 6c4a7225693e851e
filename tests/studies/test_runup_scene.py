"""The steady-inflow scene: conveyor layout, geometry, depth rule, spec validation (no DEM run)."""
from __future__ import annotations

import math

import numpy as np
import pytest

from pipeline.physics import G_M_S2
from pipeline.studies import RunupSpec, build_runup_scene
from pipeline.studies.runup_scene import COLUMN_GAP, centroid_depth, column_lattice


def test_columns_touch_vertically_and_never_laterally():
    d, width = 0.01, 0.0408
    x, r, row = column_lattice(0.0, 0.2, width, d, layers=3, spread=0.1,
                               rng=np.random.default_rng(1))
    assert np.all(x[:, 0] < 0) and np.all(r <= d / 2) and np.all(r >= 0.45 * d)
    cols = x.reshape(-1, 3, 3)
    radii = r.reshape(-1, 3)
    # grains of a column share x and y exactly and touch the one below (and the bed)
    assert np.all(cols[:, :, :2] == cols[:, :1, :2])
    np.testing.assert_allclose(cols[:, 0, 2], radii[:, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(np.diff(cols[:, :, 2], axis=1), radii[:, 1:] + radii[:, :-1],
                               rtol=0, atol=1e-15)
    # column axes are at least (1 + gap) Dmax apart, across the periodic width too
    axes = cols[:, 0, :2]
    dx = axes[:, None, 0] - axes[None, :, 0]
    dy = axes[:, None, 1] - axes[None, :, 1]
    dy -= width * np.rint(dy / width)
    dist = np.hypot(dx, dy) + np.eye(len(axes)) * 1.0
    assert dist.min() >= (1 + COLUMN_GAP) * d - 1e-12


def test_centroid_rule_is_exact_for_a_uniform_column():
    d, n = 0.01, 5
    z = d / 2 + d * np.arange(n)
    assert centroid_depth(z, np.full(n, 1.0)) == pytest.approx(n * d, rel=1e-12)
    # and is blind to how the column is split laterally (any number of equal stacks)
    assert centroid_depth(np.tile(z, 7), np.full(7 * n, 2.0)) == pytest.approx(n * d, rel=1e-12)


def test_check_dam_scene_has_no_post_and_the_set_froude_number():
    scene = build_runup_scene(RunupSpec(froude=2.0, B=0.0, duration_s=0.1))
    kinds = {w.name: w.kind for w in scene.scene.walls}
    assert kinds == {"bed": "plane", "dam": "plane"}
    assert scene.scene.walls[0].friction == 0.0  # the model has no basal friction
    assert scene.u_in == pytest.approx(2.0 * math.sqrt(G_M_S2 * scene.h_in), rel=1e-12)
    assert np.all(np.diff(scene.stations.x) > 2 * scene.stations.half_width)
    assert scene.stations.x[0] - scene.stations.half_width > 0  # kernels downstream of the inlet
    assert scene.stations.x[-1] < scene.stations.face_bin[0] < scene.stations.x_dam
    assert np.all(scene.scene.x[:, 0] < 0) and np.all(scene.scene.fixed)


def test_slit_scene_has_one_post_and_one_slit_of_the_set_width():
    spec = RunupSpec(froude=2.0, B=0.4, b_over_dmax=3.0, duration_s=0.1)
    scene = build_runup_scene(spec)
    (post,) = [w for w in scene.scene.walls if w.kind == "box"]
    lo, hi = np.array(post.params[:3]), np.array(post.params[3:6])
    width = scene.stations.width
    assert width == pytest.approx(3.0 * 0.01 / 0.4)
    assert hi[1] - lo[1] == pytest.approx((1 - 0.4) * width)  # post: (1 - B) W; slit: B W = b
    assert scene.scene.period[1] == pytest.approx(width)
    assert lo[0] == pytest.approx(scene.stations.x_dam)
    assert scene.stations.face_bin[2:] == pytest.approx((lo[1], hi[1]))
    assert scene.b_over_dmax == pytest.approx(3.0)


def test_coarser_grains_keep_the_geometry_and_the_depth():
    fine = build_runup_scene(RunupSpec(froude=3.0, B=0.2, grain_scale=0.75, duration_s=0.05))
    coarse = build_runup_scene(RunupSpec(froude=3.0, B=0.2, grain_scale=1.5, duration_s=0.05))
    assert fine.stations.width == coarse.stations.width
    assert fine.stations.x_dam == pytest.approx(coarse.stations.x_dam, rel=0.02)
    assert fine.h_in == pytest.approx(coarse.h_in, rel=0.03)  # 4 x 0.75 = 2 x 1.5 Dmax
    assert fine.n_spheres > 5 * coarse.n_spheres
    assert coarse.b_over_dmax == pytest.approx(2.0)


@pytest.mark.parametrize("field, value, message", [
    ("froude", -1.0, "froude must be a finite number > 0"),
    ("B", 1.0, "B must be in \\[0, 1\\)"),
    ("dt_fraction", 2.0, "dt_fraction must be in \\(0, 1\\]"),
])
def test_spec_names_the_bad_field(field, value, message):
    args = {"froude": 2.0, field: value}
    with pytest.raises(ValueError, match=message):
        RunupSpec(**args)


def test_spec_round_trips_through_a_plain_dict():
    spec = RunupSpec(froude=2.5, B=0.2, seed=4)
    assert RunupSpec.from_dict(spec.to_dict()) == spec
