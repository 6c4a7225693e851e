"""Tangential history is carried across neighbour-list rebuilds (pairs and walls).

Static friction holds a sphere on a support tilted below the friction angle only through the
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
