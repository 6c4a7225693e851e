"""The DEM reference records (``chute.npz``): a small chute scene simulated on one thread.

    .venv/bin/python tests/dem/reference/make.py

``tests/dem/test_reference.py`` reruns the scene and asks for the same bits: a refactoring of
``dem`` must leave every position, velocity, spin and wall force as it was. Rewrite the file
only when a change of results is intended and understood (a contact law changed on purpose, a
numba or numpy upgrade reordered floating-point operations), with the physics tests still
passing, and say why in the commit.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

import dem

REFERENCE = Path(__file__).with_name("chute.npz")
DURATION_S, RECORD_S = 0.05, 0.01


def scene() -> dem.Scene:
    """~100 frictional, rolling-resistant spheres down a 29 degree chute into a box, periodic
    across the chute: Hertz contacts, rolling and twisting friction, a plane, a box, periodicity."""
    mat = dem.Material(density=2500.0, youngs_modulus=5e7, restitution=0.5, friction=0.5, rolling_friction=0.1)
    s = dem.Scene(mat, gravity=(9.81 * np.sin(0.5), 0.0, -9.81 * np.cos(0.5)))
    x, r = dem.lattice_packing((0, 0, 0), (0.06, 0.04, 0.04), 0.01, spread=0.2, jitter=0.8, seed=4)
    s.add_spheres(x=x, radius=r)
    s.add_plane((0, 0, 0), (0, 0, 1))
    s.add_box((0.08, -0.01, 0), (0.09, 0.05, 0.03), name="dam")
    s.set_periodic(y=(0.0, 0.04))
    return s


def records() -> dict[str, np.ndarray]:
    out = dem.simulate(scene(), DURATION_S, record_every=RECORD_S, threads=1)
    return {"x": out.x, "v": out.v, "omega": out.omega, "wall_forces": out.wall_forces}


if __name__ == "__main__":
    arrays = records()
    np.savez_compressed(REFERENCE, **arrays)
    print(f"{REFERENCE}: written ({', '.join(f'{k} {v.shape}' for k, v in arrays.items())})")
