"""Per-wall friction, moving fixed spheres, the steady inflow boundary and the monitor."""
import math

import numpy as np
import pytest

import dem

G = 9.81


def _material(friction=0.5, restitution=0.5, youngs=5e7):
    return dem.Material(density=2500.0, youngs_modulus=youngs, poisson_ratio=0.3,
                        restitution=restitution, friction=friction)


@pytest.mark.parametrize("grain_mu, bed_mu", [(0.5, 0.2), (0.0, 0.2)])
def test_wall_friction_sets_the_sliding_acceleration(grain_mu, bed_mu):
    """A block (rotation locked) on a 30 deg bed slides at g (sin t - mu_bed cos t), whatever
    the grains' own coefficient; a frictionless material with a frictional wall still gets
    tangential forces from that wall."""
    theta, r = math.radians(30.0), 0.005
    scene = dem.Scene(_material(grain_mu), gravity=(G * math.sin(theta), 0, -G * math.cos(theta)),
                      rotation=False)
    scene.add_spheres(x=[[0.0, 0.0, r]], radius=r)
    scene.add_plane(point=(0, 0, 0), normal=(0, 0, 1), name="bed", friction=bed_mu)
    assert scene.frictional
    out = dem.simulate(scene, 0.3, record_every=1e-3)
    keep = out.t >= 0.03
    accel = 2.0 * np.polyfit(out.t[keep], out.x[keep, 0, 0], 2)[0]
    exact = G * (math.sin(theta) - bed_mu * math.cos(theta))
    assert accel == pytest.approx(exact, rel=0.01)


def test_wall_friction_is_validated():
    scene = dem.Scene(_material())
    with pytest.raises(ValueError, match="friction must be >= 0"):
        scene.add_plane(point=(0, 0, 0), normal=(0, 0, 1), friction=-0.1)


def test_a_fixed_sphere_with_a_velocity_moves_at_it_and_pushes():
    """A kinematic sphere keeps its velocity exactly and shoves a free sphere ahead of it
    (no gravity): after the contact the free sphere moves faster than the pusher."""
    r = 0.005
    scene = dem.Scene(_material(0.0, restitution=0.9), gravity=(0, 0, 0))
    scene.add_spheres(x=[[0.0, 0, 0]], radius=r, v=[[0.5, 0, 0]], fixed=True)
    scene.add_spheres(x=[[0.02, 0, 0]], radius=r)
    out = dem.simulate(scene, 0.1, record_every=1e-3)
    np.testing.assert_allclose(out.x[:, 0, 0], 0.5 * out.t, rtol=0, atol=1e-12)
    assert np.all(out.v[:, 0, 0] == 0.5)
    assert out.v[-1, 1, 0] > 0.5 * 1.5  # e = 0.9 off an infinite mass: 0.5 (1 + e)


def _conveyor(u0=1.0, depth=0.03, d=0.006, width=0.03, length=0.3, inlet=0.0):
    x, radius = dem.lattice_packing(lo=(inlet - length, 0, 0), hi=(inlet, width, depth),
                                    diameter=d, spread=0.1, seed=3)
    return x, radius, (u0, 0.0, 0.0)


def test_inflow_delivers_the_set_flux_at_the_set_velocity():
    """Frictionless horizontal bed: grains cross the inlet at u0 and leave at u0 (no force
    slows them), and the count released by time t is the count upstream of the inlet that a
    rigid conveyor at u0 brings there: the inflow rate is the set one."""
    u0, inlet = 1.0, 0.0
    x, radius, velocity = _conveyor(u0=u0, inlet=inlet)
    scene = dem.Scene(_material(0.0), gravity=(0, 0, -G))
    scene.add_inflow(x, radius, velocity, release_x=inlet)
    scene.add_plane(point=(0, 0, 0), normal=(0, 0, 1), name="bed")
    scene.set_periodic(y=(0.0, 0.03))
    duration = 0.15
    out = dem.simulate(scene, duration, record_every=0.01)
    expected = int(np.sum(x[:, 0] + u0 * duration >= inlet))
    assert abs(out.released - expected) <= 10  # those crossing during the last step or so
    free = out.x[-1, :, 0] >= inlet + 0.01
    np.testing.assert_allclose(out.v[-1, free, 0], u0, rtol=0.05)
    # the conveyor itself never deforms: held spheres keep their spacing exactly
    held = out.x[-1, :, 0] < inlet - 0.01
    np.testing.assert_allclose(out.x[-1, held, 0] - x[held, 0], u0 * out.t[-1], atol=1e-9)


def test_inflow_is_refused_downstream_of_its_inlet():
    scene = dem.Scene(_material())
    with pytest.raises(ValueError, match="upstream of release_x"):
        scene.add_inflow([[0.1, 0, 0.01]], 0.005, (1.0, 0, 0), release_x=0.0)
    with pytest.raises(ValueError, match="x component"):
        scene.add_inflow([[-0.1, 0, 0.01]], 0.005, (-1.0, 0, 0), release_x=0.0)


def test_monitor_sees_the_state_and_the_wall_contacts_and_can_stop():
    """A sphere resting on a bed: the monitor's contact force is its weight; returning True
    stops the run at that record."""
    r = 0.005
    scene = dem.Scene(_material(0.3), gravity=(0, 0, -G))
    scene.add_spheres(x=[[0.0, 0.0, r * 0.999]], radius=r)
    scene.add_plane(point=(0, 0, 0), normal=(0, 0, 1), name="bed")
    seen = []

    def monitor(state):
        seen.append((state.t, state.contact_force.copy(), state.contact_wall.copy(),
                     state.ids[state.contact_sphere].copy()))
        return state.t >= 0.1 - 1e-12

    out = dem.simulate(scene, 0.5, record_every=0.01, record=(), monitor=monitor)
    assert out.stopped_early and out.t[-1] == pytest.approx(0.1)
    assert len(seen) == len(out.t) and out.x.shape == (len(out.t), 0, 3)
    t, force, wall, sphere = seen[-1]
    weight = float(scene.mass[0]) * G
    assert list(wall) == [0] and list(sphere) == [0]
    assert force[0, 2] == pytest.approx(-weight, rel=1e-3)  # force on the bed, pointing down


def test_blas_is_held_to_one_thread_during_a_run_and_released_after():
    """OpenBLAS's spinning threads take the cores from the kernels' (a recorded flume ran 2.2x
    slower on 2 threads than on 1): the run holds BLAS to one thread, monitors included."""
    threadpoolctl = pytest.importorskip("threadpoolctl")
    blas = [p for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]
    if not blas:
        pytest.skip("numpy is linked to no BLAS that threadpoolctl can see")
    before = {p["filepath"]: p["num_threads"] for p in blas}
    scene = dem.Scene(_material(0.3), gravity=(0, 0, -G))
    scene.add_spheres(x=[[0.0, 0.0, 0.01]], radius=0.005)
    during = []

    def monitor(state):
        during.extend(p["num_threads"] for p in threadpoolctl.threadpool_info()
                      if p["user_api"] == "blas")

    dem.simulate(scene, 0.01, record_every=0.005, monitor=monitor, threads=2)
    assert during and set(during) == {1}
    after = {p["filepath"]: p["num_threads"] for p in threadpoolctl.threadpool_info()}
    assert {path: after[path] for path in before} == before
