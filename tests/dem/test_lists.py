"""Neighbour lists: when they are rebuilt, and what survives a rebuild.

Rebuild rule (dem.kernels._rebuild_due): a pair outside the list was more than the skin apart,
so the lists are rebuilt once the spread of the displacements (over all spheres) or, with
walls, one sphere's displacement reaches the skin. A uniform translation never rebuilds; a
gas whose spheres fly at each other loses no collision against lists that hold every pair.

History: static friction holds a sphere on a support tilted below the friction angle only through the
tangential spring: if a rebuild dropped the spring, the sphere would slip until the spring had
stretched again, once per rebuild, and creep down. A fixed sphere far away drifts at a constant
velocity, so the lists are rebuilt every few hundred steps while the held spheres stay put.
"""
from __future__ import annotations

import math

import numpy as np

import dem

R = 0.005
THETA = math.radians(20.0)  # tan 20 = 0.36 < mu = 0.5: held by static friction


def _held_spheres(drive_speed):
    mat = dem.Material(density=2500.0, youngs_modulus=5e7, poisson_ratio=0.3, restitution=0.5,
                       friction=0.5)
    scene = dem.Scene(mat, gravity=(9.81 * math.sin(THETA), 0.0, -9.81 * math.cos(THETA)),
                      rotation=False)  # a block: held by the spring alone
    scene.add_spheres(x=[[0.0, 0.0, 2 * R]], radius=R, fixed=True)  # pair support
    scene.add_spheres(x=[[0.0, 0.0, 4 * R]], radius=R)  # on top of it: pair history
    scene.add_spheres(x=[[0.1, 0.0, R]], radius=R)  # on the bed: wall history
    scene.add_spheres(x=[[-0.1, 0.0, 0.05]], radius=R, v=[[0.0, drive_speed, 0.0]], fixed=True)
    scene.add_plane((0, 0, 0), (0, 0, 1), name="bed")
    return scene


def _creep(drive_speed):
    out = dem.simulate(_held_spheres(drive_speed), 0.25, record_every=0.005)
    settled = out.t >= 0.05
    moved = np.abs(out.x[settled][-1, 1:3, 0] - out.x[settled][0, 1:3, 0])
    return moved, out.rebuilds


def test_static_friction_holds_through_many_rebuilds():
    creep, rebuilds = _creep(drive_speed=1.0)
    assert rebuilds > 100  # the driver moves half the skin every 0.5 ms
    assert np.all(creep < 1e-8), creep  # m over 0.2 s, pair and wall contact alike
    still, none = _creep(drive_speed=0.0)
    assert none == 0 and np.all(still < 1e-8)


def _cluster(speed, wall):
    mat = dem.Material(density=2500.0, youngs_modulus=5e7, restitution=0.5, friction=0.0)
    scene = dem.Scene(mat, gravity=(0.0, 0.0, 0.0))
    x, r = dem.lattice_packing((0, 0, 0), (0.05, 0.05, 0.05), 0.01, seed=0)
    scene.add_spheres(x=x, radius=r, v=np.tile([speed, 0.0, 0.0], (len(r), 1)))
    if wall:
        scene.add_plane((-1.0, 0, 0), (1, 0, 0))  # far behind: never touched
    return scene


def test_a_uniform_translation_needs_no_rebuild_but_walls_do():
    free = dem.simulate(_cluster(1.0, wall=False), 0.05)  # 50 mm: 50 skins of travel
    assert free.rebuilds == 0
    walled = dem.simulate(_cluster(1.0, wall=True), 0.05)
    assert walled.rebuilds >= 40  # every skin (1 mm) of travel: the wall does not move
    assert np.array_equal(free.x, walled.x)


def _gas(skin):
    mat = dem.Material(density=2500.0, youngs_modulus=5e7, restitution=0.9, friction=0.0)
    scene = dem.Scene(mat, gravity=(0.0, 0.0, 0.0))
    x, r = dem.lattice_packing((0, 0, 0), (0.1, 0.1, 0.1), 0.02, spread=0.2, jitter=0.5,
                               seed=3)
    v = np.random.default_rng(3).normal(0.0, 1.0, (len(r), 3))
    scene.add_spheres(x=x, radius=r, v=v - v.mean(axis=0))
    scene.set_periodic(x=(0, 0.1), y=(0, 0.1), z=(0, 0.1))
    return dem.simulate(scene, 0.05, record_every=0.005, skin=skin)


def test_no_collision_is_missed_between_rebuilds():
    default = _gas(skin=None)  # 0.2 r_max: rebuilt on the spread rule
    wide = _gas(skin=0.02)  # a skin of two grain sizes: the lists hold every pair that meets
    assert default.rebuilds > 10 * max(wide.rebuilds, 1)
    collided = np.abs(default.v[-1] - default.v[0]).max(axis=1) > 0.1
    assert collided.mean() > 0.5  # most spheres have collided
    assert np.allclose(default.x, wide.x, rtol=0, atol=1e-9)
