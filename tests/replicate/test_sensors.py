"""Virtual sensors: each rule on arrays with a known answer, and on DEM states at rest."""
import math

import numpy as np
import pytest
from replicate.support import FRICTIONLESS, manifest

import dem
from pipeline.replicate.config import dem_config
from pipeline.replicate.scene import build_scene
from pipeline.replicate.sensors import (
    StaticLoadStop,
    band_pressures,
    basal_stress,
    front_position,
    surface_height,
)

RHO = 2650.0


def test_band_pressures_sort_contacts_by_centre_height_and_integrate_to_the_force():
    x = np.array([[0, 0, 0.01], [0, 0, 0.04], [0, 0, 0.05], [0, 0, 0.35], [0, 0, 0.02]])
    sphere = np.array([0, 1, 2, 3, 4])
    wall = np.array([2, 2, 3, 2, 0])  # the last contact is on the bed (wall 0), not the barrier
    force = np.array([[10.0, 1, 0], [4.0, 0, 0], [6.0, 0, 0], [1.0, 0, 0], [50.0, 0, 0]])
    edges = np.array([0.0, 0.03, 0.3])
    p = band_pressures(x, sphere, wall, force, np.array([2, 3]), edges, solid_width_m=0.1)
    # band 0: 10 N over 0.03 m x 0.1 m; band 1: 4 + 6 N, and the centre above the top counts there
    assert p == pytest.approx([10.0 / 0.003, 11.0 / (0.27 * 0.1)])
    assert np.sum(p * np.diff(edges)) * 0.1 == pytest.approx(21.0)


def test_surface_height_is_the_top_of_the_layer_not_a_saltating_grain():
    # ten strips of 1 cm across 0.1 m, each with a grain column topped at 5 cm; one airborne grain
    r = 0.005
    x = [[0.0, 0.005 + 0.01 * k, z] for k in range(10) for z in (0.005, 0.015, 0.025, 0.035, 0.045)]
    x.append([0.002, 0.055, 0.2])
    x = np.array(x)
    radius = np.full(len(x), r)
    assert surface_height(x, radius, -0.01, 0.01, 0.1, 0.01) == pytest.approx(0.05)
    # the 90th percentile of the strips: one strip in ten is ignored, two are not
    x[0, 2] = x[5, 2] = 0.3
    assert surface_height(x, radius, -0.01, 0.01, 0.1, 0.01) > 0.05


def test_the_front_is_the_end_of_the_body_not_a_grain_ahead_of_it():
    r = 0.005
    body = [[xi, y, 0.005] for xi in np.arange(0.005, 0.2, 0.01) for y in (0.005, 0.015, 0.025, 0.035)]
    ahead = [[0.305, 0.005, 0.005], [0.405, 0.015, 0.03], [0.5, 0.0, 0.2]]  # rolling, saltating
    x = np.array(body + ahead)
    assert front_position(x, np.full(len(x), r), n_ignored=3) == pytest.approx(0.2)
    assert front_position(x[:-3], np.full(len(x) - 3, r), n_ignored=3) == pytest.approx(0.2)  # a row of 4


def test_static_load_stop_waits_for_a_steady_load_and_still_grains():
    stop = StaticLoadStop(record_dt_s=0.01, rest_speed_m_s=1e-3)
    times = np.arange(0, 2.0, 0.01)
    load = np.where(times < 0.5, 0.0, np.where(times < 0.8, 100 * np.sin(20 * times) + 150, 100.0))
    kinetic = np.where(times < 0.8, 1.0, 0.001)
    fired = [t for t, f, k in zip(times, load, kinetic, strict=True) if stop.update(t, f, 1.0, k)]
    assert stop.reason == "static_barrier_load"
    # steady from 0.8 s, 0.3 s hold + the 50 ms running mean's reach back into the oscillation
    assert 1.1 <= fired[0] <= 1.2


def _settle_and_capture(scene, duration):
    """Run ``scene`` with a monitor keeping the last state's positions and contacts."""
    last = {}

    def keep(state):
        last.update(x=state.x.copy(), radius=state.radius.copy(), sphere=state.contact_sphere.copy(),
                    wall=state.contact_wall.copy(), force=state.contact_force.copy(), names=list(state.wall_names),
                    speed=float(np.sqrt(np.mean(np.sum(state.v**2, axis=1)))))

    out = dem.simulate(scene, duration, record_every=0.01, record=(), monitor=keep)
    return out, last


def test_basal_stress_of_a_layer_at_rest_is_its_weight_over_the_area():
    mat = dem.Material(density=RHO, youngs_modulus=1e7, restitution=0.1, friction=0.5)
    scene = dem.Scene(mat, gravity=(0.0, 0.0, -9.81))
    x, r = dem.lattice_packing((0, 0, 0), (0.1, 0.1, 0.03), 0.0105, spread=0.3, jitter=1.0, seed=2)
    scene.add_spheres(x=x, radius=r / 1.05)
    scene.add_plane((0, 0, 0), (0, 0, 1), name="bed")
    scene.set_periodic(x=(0.0, 0.1), y=(0.0, 0.1))
    _, last = _settle_and_capture(scene, 0.6)
    assert last["speed"] < 2e-3  # at rest
    weight = scene.mass.sum() * 9.81
    whole = basal_stress(last["x"], last["radius"], mat.normal_force, 0.05, 0.05, 0.01)
    assert whole == pytest.approx(weight / 0.01, rel=0.01)  # the bed carries the whole weight
    half = basal_stress(last["x"], last["radius"], mat.normal_force, 0.05, 0.025, 0.005)
    assert half == pytest.approx(weight / 0.01, rel=0.10)  # a patch of ~40 contacts: a few %


def test_barrier_bands_of_a_pile_at_rest_carry_its_weight_down_the_slope():
    # frictionless grains on a frictionless 30 deg bed, resting against the plate as a pool with a
    # level surface that stops short of the back wall: the plate holds the whole M g sin(theta)
    # (nothing else can), and the bands integrate to exactly that
    m = manifest(inclination_deg=30.0, width_m=0.2, barrier_x_m=0.012,
                 dem={**FRICTIONLESS, "restitution": 0.2, "width_m": 0.04, "release_length_m": 0.2,
                      "release_height_m": 0.03, "depth_station_x_m": -0.05})
    replica = build_scene(m, dem_config(m))
    out, last = _settle_and_capture(replica.scene, 1.2)  # the pool sloshes for ~0.9 s
    assert last["speed"] < 0.02
    lay = replica.layout
    index = np.array([last["names"].index(w) for w in lay.barrier_walls])
    edges = np.array([b.z_lo_m for b in lay.bands] + [lay.bands[-1].z_hi_m])
    p = band_pressures(last["x"], last["sphere"], last["wall"], last["force"], index, edges,
                       lay.barrier_solid_width_m)
    held = np.sum(p * np.diff(edges)) * lay.barrier_solid_width_m
    weight_along = replica.scene.mass.sum() * 9.81 * math.sin(math.radians(30.0))
    assert held == pytest.approx(weight_along, rel=0.03)
    assert out.wall_force("plate")[-1, 0] == pytest.approx(weight_along, rel=0.03)
    assert p[0] > p[1] > 0  # deeper in the pile, higher pressure
