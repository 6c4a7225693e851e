"""Run a scene: set up the kernel arrays, step in chunks between records, check stability."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

import numpy as np
from threadpoolctl import threadpool_limits

from . import kernels
from .errors import BlowUpError, TimeStepError
from .scene import WALL_ROW, Scene
from .timestep import timestep_info

#: Default largest overlap, as a fraction of the smaller radius, before a run is stopped.
MAX_OVERLAP = 0.25
#: Kinetic energy may exceed the scene's energy budget by this fraction before a run is stopped.
ENERGY_TOLERANCE = 0.05


@dataclass
class SimulationResult:
    """Recorded state of a run (record k at time ``t[k]``).

    Attributes
    ----------
    t : (r,) float, s
    x : (r, n, 3) float, m
        Centres (wrapped into the periodic box along periodic axes).
    v : (r, n, 3) float, m/s
    omega : (r, n, 3) float, rad/s
    wall_forces : (r, nw, 3) float, N
        Force of the spheres on each wall, averaged over the steps since the previous record
        (record 0: the initial force).
    wall_names : list of str
        Wall order of ``wall_forces``.
    dt : float, s
        Time step used.
    dt_limit : float, s
        Stability limit of the scene.
    contact_time : float, s
        Shortest binary contact time at the scene's speed bound.
    radius, mass : (n,) float, m and kg
    n_steps, rebuilds : int
        Steps taken, neighbour-list rebuilds.
    max_overlap : float, -
        Largest overlap / smaller radius seen.
    threads : int
        Threads used (the result does not depend on it: bit-identical for any count).
    stopped_early : bool
        The monitor stopped the run before ``duration``.
    released : int
        Inflow spheres set free during the run.
    """

    t: np.ndarray
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    wall_forces: np.ndarray
    wall_names: list
    dt: float
    dt_limit: float
    contact_time: float
    radius: np.ndarray
    mass: np.ndarray
    n_steps: int = 0
    rebuilds: int = 0
    max_overlap: float = 0.0
    threads: int = 1
    inertia: np.ndarray = field(default=None, repr=False)
    stopped_early: bool = False
    released: int = 0

    def kinetic_energy(self) -> np.ndarray:
        """Translational plus rotational kinetic energy of each record, J."""
        ke = 0.5 * np.einsum("i,rij,rij->r", self.mass, self.v, self.v)
        if self.omega.size:
            ke = ke + 0.5 * np.einsum("i,rij,rij->r", self.inertia, self.omega, self.omega)
        return ke

    def wall_force(self, name: str) -> np.ndarray:
        """Force on the wall called ``name``, (r, 3) N."""
        return self.wall_forces[:, self.wall_names.index(name)]


@dataclass
class MonitorState:
    """The live state handed to a ``monitor`` at each record (arrays are the simulation's own,
    in its internal cell order: read them, copy what you keep, never write).

    Attributes
    ----------
    t : float, s
    x, v, omega : (n, 3) float
        Positions (m), velocities (m/s), angular velocities (rad/s).
    radius, mass : (n,) float
    ids : (n,) int
        Scene index of each row.
    wall_names : list of str
    contact_sphere, contact_wall : (k,) int
        Row of the sphere and index of the wall of each sphere-wall contact of the last step.
    contact_force : (k, 3) float, N
        Force on the wall from that sphere at the last step (instantaneous, not averaged).
    """

    t: float
    x: np.ndarray
    v: np.ndarray
    omega: np.ndarray
    radius: np.ndarray
    mass: np.ndarray
    ids: np.ndarray
    wall_names: list
    contact_sphere: np.ndarray
    contact_wall: np.ndarray
    contact_force: np.ndarray


def simulate(scene: Scene, duration: float, dt: float | None = None,
             record_every: float | None = None, *, skin: float | None = None,
             threads: int | None = None, check_dt: bool = True,
             max_overlap: float = MAX_OVERLAP, record=("x", "v", "omega"),
             monitor=None) -> SimulationResult:
    """Simulate ``scene`` for ``duration`` with velocity Verlet.

    Parameters
    ----------
    scene : Scene
        Not modified.
    duration : float, s
    dt : float, s, optional
        Time step; default ``dem.timestep.DT_FRACTION`` (1/50) of the shortest contact time.
        A step above the stability limit raises :class:`TimeStepError` (unless
        ``check_dt=False``, for tests of the blow-up detection). The automatic step is
        shortened so that ``record_every`` is a whole number of steps.
    record_every : float, s, optional
        Record interval (rounded to whole steps); default: the start and the end only.
    skin : float, m, optional
        Neighbour-list skin (default 0.2 of the largest radius); lists are rebuilt when two
        spheres may have closed in by it since the last build: twice the largest displacement
        and the spread of the displacements (sqrt of the sum over axes of (max - min)^2) both
        exceed it, or, with walls, a sphere has moved by it
        (:func:`dem.kernels._rebuild_due`).
    threads : int, optional
        Threads; default 1. The force loop runs colour-ordered slabs of spheres (see
        :mod:`dem.kernels`) whose partition does not depend on the thread count, so results
        are bit-identical for any number of threads.
    max_overlap : float, -
        Overlap / smaller radius that stops the run with :class:`BlowUpError`.
    record : tuple of str
        Which of ``"x", "v", "omega"`` to record (others come back with zero size).
    monitor : callable, optional
        ``monitor(state: MonitorState) -> bool | None``, called at t = 0 and at every record:
        virtual sensors that need per-sphere data without storing it (``record=()``).
        Returning True stops the run after that record (``result.stopped_early``).

    Returns
    -------
    SimulationResult

    BLAS is held to one thread during the run, monitors included (threadpoolctl): OpenBLAS's
    threads spin after each call and took the cores from the kernels' threads (a flume scene
    recorded every 100 steps ran 2.2x slower on 2 threads than on 1, 2.7x slower than now).

    Raises
    ------
    TimeStepError
        ``dt`` above the stability limit.
    BlowUpError
        Overlap above ``max_overlap``, non-finite state, or kinetic energy above what the
        initial state and gravity can supply. ``error.result`` holds the records so far.
    """
    with threadpool_limits(limits=1, user_api="blas"):
        return _simulate(scene, duration, dt, record_every, skin, threads, check_dt,
                         max_overlap, record, monitor)


class NeighbourLists(NamedTuple):
    """The contact candidates of a list build, in cell order, with their contact history.

    Sphere pairs: sphere i's partners are ``nb_j[nb_start[i]:nb_start[i + 1]]`` (a half list),
    their history rows ``nb_hist`` (tangential spring; with rolling resistance also the rolling
    spring and the twist). Sphere-wall contacts likewise: ``wl_w`` the walls, ``wl_hist`` their
    history. The field order is the kernels' argument order (``*lists``).
    """

    nb_start: np.ndarray
    nb_j: np.ndarray
    nb_hist: np.ndarray
    wl_start: np.ndarray
    wl_w: np.ndarray
    wl_hist: np.ndarray

    @classmethod
    def empty(cls, n: int, width: int) -> NeighbourLists:
        """No contact yet: the lists the first build starts from."""
        starts, history = np.zeros(n + 1, np.int64), np.zeros((0, width))
        return cls(starts, np.zeros(0, np.uint32), history, starts, np.zeros(0, np.int64), history)


def _time_step(scene, dt, record_every, check_dt, info):
    """The step: the automatic one (a whole number per record) or the given one, checked."""
    if dt is None:
        dt = info.dt_auto
        if record_every is not None and record_every > dt:
            dt = record_every / math.ceil(record_every / dt)  # whole steps per record
    elif not dt > 0:
        raise ValueError("dt must be > 0")
    elif check_dt and dt > info.dt_limit:
        raise TimeStepError(
            f"dt = {dt:.4g} s is above the stability limit {info.dt_limit:.4g} s of this scene "
            f"(2/omega of the stiffest binary contact at {info.speed:.3g} m/s); use dt <= "
            f"{info.dt_limit:.4g} s, or dt=None for {info.dt_auto:.4g} s (1/50 of the "
            f"{info.contact_time:.4g} s contact time)")
    return dt


class _Spheres:
    """The run's state: per-sphere arrays (copies of the scene's, permuted together into cell
    order at every list build), the walls, the box and the contact model's switches."""

    def __init__(self, scene, skin):
        mat = scene.material
        n = scene.n_spheres
        self.x = scene.x.copy()
        for d in range(3):
            if scene.period[d] > 0:
                self.x[:, d] = scene.origin[d] + np.mod(self.x[:, d] - scene.origin[d], scene.period[d])
        self.v, self.omega = scene.v.copy(), scene.omega.copy()
        self.radius = scene.radius.copy()
        self.mass = scene.mass.copy()
        self.inertia = 0.4 * self.mass * self.radius**2  # solid sphere, I = (2/5) m r^2
        # in the scene's order, for the result
        self.radius0, self.mass0, self.inertia0 = self.radius.copy(), self.mass.copy(), self.inertia.copy()
        self.inv_mass = np.where(scene.fixed, 0.0, 1.0 / self.mass)
        self.inv_inertia = np.where(scene.fixed, 0.0, 1.0 / self.inertia)
        self.friction = scene.frictional
        self.rotation = self.friction and scene.rotation
        if self.friction and not self.rotation:
            self.omega[~scene.fixed] = 0.0  # locked rotation
        self.gravity = scene.gravity.copy()
        self.period, self.origin = scene.period.copy(), scene.origin.copy()
        self.rolling = scene.rolling_resistant
        self.width = 7 if self.rolling else 3  # contact history: tangential spring, rolling spring, twist
        self.walls = np.array([w.row(mat.friction, mat.rolling_friction) for w in scene.walls]
                              ).reshape(len(scene.walls), WALL_ROW)
        self.has_walls = len(scene.walls) > 0
        self.p = mat.kernel_parameters()
        self.skin = 0.2 * float(self.radius.max()) if skin is None else float(skin)
        for d in range(3):
            if 0 < self.period[d] < 2 * (2 * self.radius.max() + self.skin):
                raise ValueError(f"periodic length {self.period[d]:.4g} along axis {'xyz'[d]} is below "
                                 "2 (2 r_max + skin): a sphere could touch two images of another")
        self.f = np.zeros((n, 3))  # zero on entry to the force kernel (kick_drift zeroes it)
        self.torque = np.zeros((n, 3))
        self.wall_acc = np.zeros((len(self.walls), 3))
        self.mobile_mass = np.where(scene.fixed, 0.0, self.mass)
        self.release_x = scene.release_x.copy()  # inf: never released (free, or fixed for good)
        self.inflow = bool(np.isfinite(self.release_x).any())
        self.ids = np.arange(n)  # ids[i]: the scene's index of the sphere now at position i
        self.forces = (kernels.forces_rolling if self.rolling else
                       kernels.forces_friction if self.friction else kernels.forces_frictionless)

    def rebuild(self, old: NeighbourLists):
        """Sort the spheres into cell order and build the lists (``(lists, slab_start,
        ncolors)``); None if x is not finite."""
        perm, grid, cell_start, slab_start, ncolors, ok = kernels.cell_sort(
            self.x, self.radius, self.period, self.origin, self.skin)
        if not ok:
            return None
        kernels.permute_spheres(perm, (self.x, self.v, self.omega),
                                (self.radius, self.inv_mass, self.inv_inertia, self.mass, self.inertia,
                                 self.mobile_mass, self.release_x), self.ids)
        new = kernels.build_lists(self.x, self.radius, self.inv_mass, self.walls, self.period, self.skin, grid,
                                  cell_start, perm, *old, self.friction, self.width)
        return NeighbourLists(*new), slab_start, ncolors

    def force(self, dt, lists: NeighbourLists, wl_force, slab_start, ncolors, history: bool) -> float:
        """Contact forces and torques into ``f`` and ``torque`` (and ``wl_force``); returns the
        largest overlap over the smaller radius."""
        return self.forces(self.x, self.v, self.omega, self.radius, self.inv_mass, self.f, self.torque,
                           self.period, self.walls, self.p, self.rotation, history, dt, *lists, wl_force,
                           slab_start, ncolors)

    def kick_drift(self, dt, halves, spin, x_ref, entries, wl_force) -> bool:
        """Half kick(s) and a drift; True when the lists are due for a rebuild."""
        return kernels.kick_drift(dt, halves, self.x, self.v, self.omega, self.f, self.torque, self.inv_mass,
                                  self.inv_inertia, self.gravity, self.period, self.origin, spin, x_ref, self.skin,
                                  self.has_walls, entries, wl_force, self.wall_acc)

    def kick(self, dt, spin, entries, wl_force) -> None:
        """The closing half kick before a record."""
        kernels.kick(dt, self.v, self.omega, self.f, self.torque, self.inv_mass, self.inv_inertia, self.gravity,
                     spin, entries, wl_force, self.wall_acc)

    def release(self) -> int:
        """Set free the inflow spheres past their inlet; returns how many."""
        free = np.flatnonzero(self.x[:, 0] >= self.release_x)
        if free.size:
            self.inv_mass[free] = 1.0 / self.mass[free]
            self.inv_inertia[free] = 1.0 / self.inertia[free]
            self.mobile_mass[free] = self.mass[free]
            self.release_x[free] = np.inf
        return int(free.size)

    def kinetic_energy(self) -> float:
        return (0.5 * np.sum(self.mass * np.sum(self.v**2, axis=1))
                + 0.5 * np.sum(self.inertia * np.sum(self.omega**2, axis=1)))

    def potential(self) -> float:
        """Potential energy of the mobile spheres in gravity, up to a constant, J."""
        return float(self.mobile_mass @ (self.x @ self.gravity))


class _Records:
    """The records of a run and the monitor's view at each; builds the result."""

    def __init__(self, scene, spheres: _Spheres, n_records, record, monitor, dt, info, threads):
        n = scene.n_spheres
        self.spheres, self.record, self.monitor = spheres, record, monitor
        self.dt, self.info, self.threads = dt, info, threads
        self.rec = {name: np.zeros((n_records, n, 3) if name in record else (n_records, 0, 3))
                    for name in ("x", "v", "omega")}
        self.t = np.zeros(n_records)
        self.wall = np.zeros((n_records, len(spheres.walls), 3))
        self.wall_names = [w.name for w in scene.walls]
        self.count = 0  # records stored

    def store(self, step, steps_in_interval, lists: NeighbourLists, wl_force) -> bool:
        """The next record; returns True when the monitor asks to stop."""
        s, k = self.spheres, self.count
        self.t[k] = step * self.dt
        state = {"x": s.x, "v": s.v, "omega": s.omega}
        for name in self.record:
            self.rec[name][k][s.ids] = state[name]
        self.wall[k] = s.wall_acc / max(steps_in_interval, 1)
        s.wall_acc[:] = 0.0
        self.count += 1
        if self.monitor is None:
            return False
        touching = np.flatnonzero(np.any(wl_force != 0.0, axis=1))
        rows = np.repeat(np.arange(len(s.x)), np.diff(lists.wl_start))
        return bool(self.monitor(MonitorState(
            t=step * self.dt, x=s.x, v=s.v, omega=s.omega, radius=s.radius, mass=s.mass, ids=s.ids,
            wall_names=self.wall_names, contact_sphere=rows[touching],
            contact_wall=lists.wl_w[touching], contact_force=wl_force[touching])))

    def result(self, step, rebuilds, worst, released, stopped=False) -> SimulationResult:
        k, s = self.count, self.spheres
        return SimulationResult(
            t=self.t[:k].copy(), x=self.rec["x"][:k], v=self.rec["v"][:k], omega=self.rec["omega"][:k],
            wall_forces=self.wall[:k], wall_names=self.wall_names, dt=self.dt,
            dt_limit=self.info.dt_limit, contact_time=self.info.contact_time, radius=s.radius0,
            mass=s.mass0, n_steps=step, rebuilds=rebuilds, max_overlap=worst, threads=self.threads,
            inertia=s.inertia0, stopped_early=stopped, released=released)


def _simulate(scene, duration, dt, record_every, skin, threads, check_dt, max_overlap, record,
              monitor):
    """The run of :func:`simulate` (same arguments): set up, first lists and forces, then
    velocity Verlet with a fused kick + kick-drift between records."""
    if scene.n_spheres == 0:
        raise ValueError("the scene has no spheres")
    if not duration > 0:
        raise ValueError("duration must be > 0")
    info = timestep_info(scene)
    dt = _time_step(scene, dt, record_every, check_dt, info)
    n_steps = max(1, int(round(duration / dt)))
    every = n_steps if record_every is None else max(1, int(round(record_every / dt)))
    threads = kernels.set_threads(1 if threads is None else threads)
    s = _Spheres(scene, skin)

    built = s.rebuild(NeighbourLists.empty(scene.n_spheres, s.width))
    if built is None:
        raise ValueError("the scene has non-finite positions")
    lists, slab_start, ncolors = built
    wl_force = np.zeros((len(lists.wl_w), 3))
    x_ref = s.x.copy()
    worst = s.force(dt, lists, wl_force, slab_start, ncolors, history=False)
    if not worst <= max_overlap:
        raise BlowUpError(f"initial overlap of {worst:.3g} radii is above max_overlap = "
                          f"{max_overlap}: the packing is not a valid starting state")
    for k in range(len(lists.wl_w)):
        s.wall_acc[lists.wl_w[k]] += wl_force[k]

    # energy budget: KE(t) <= KE0 + elastic0 + work of gravity (only if g has no periodic part
    # and no moving fixed sphere, an inflow conveyor say, does work on the others)
    energy_check = not (np.any((s.period > 0) & (s.gravity != 0))
                        or np.any(scene.v[scene.fixed] != 0.0))
    budget0 = s.kinetic_energy() + _initial_elastic_energy(scene.material, s.x, s.radius, s.period, s.walls,
                                                           lists.nb_start, lists.nb_j, lists.wl_start, lists.wl_w)
    potential0 = s.potential()

    records = _Records(scene, s, (n_steps + every - 1) // every + 1, record, monitor, dt, info, threads)
    released, rebuilds, since_record = 0, 0, 0
    if records.store(0, 1, lists, wl_force):
        return records.result(0, 0, worst, released, stopped=True)
    spin = s.rotation
    no_entries, no_forces = np.zeros(0, np.int64), np.zeros((0, 3))  # kick_drift's 1-kick call

    def fail(message, step):
        return BlowUpError(f"blow-up at t = {step * dt:.6g} s (step {step}): {message}; dt = "
                           f"{dt:.4g} s, stability limit {info.dt_limit:.4g} s",
                           records.result(step - 1, rebuilds, worst, released))

    moved = None  # rebuild flag of a fused kick + kick-drift, None after a record
    for step in range(1, n_steps + 1):
        if moved is None:
            moved = s.kick_drift(dt, 1, spin, x_ref, no_entries, no_forces)
        if s.inflow:  # inflow spheres past the inlet are set free (a list build pairs them)
            freed = s.release()
            if freed:
                released += freed
                moved = True
        if moved:
            built = s.rebuild(lists)
            if built is None:
                raise fail("non-finite positions", step)
            lists, slab_start, ncolors = built
            wl_force = np.zeros((len(lists.wl_w), 3))
            x_ref[:] = s.x
            rebuilds += 1
        ratio = s.force(dt, lists, wl_force, slab_start, ncolors, history=True)
        if not ratio <= max_overlap:
            raise fail(f"an overlap reached {ratio:.3g} of the smaller radius (max_overlap = "
                       f"{max_overlap})", step)
        worst = max(worst, ratio)
        if since_record + 1 == every or step == n_steps:
            s.kick(dt, spin, lists.wl_w, wl_force)
            moved = None
        else:  # this step's second half kick and the next step's first half in one pass
            moved = s.kick_drift(dt, 2, spin, x_ref, lists.wl_w, wl_force)
        since_record += 1
        if since_record == every or step == n_steps:
            if not (np.isfinite(s.v).all() and np.isfinite(s.x).all()):
                raise fail("non-finite positions or velocities", step)
            if energy_check:
                kinetic = s.kinetic_energy()
                budget = budget0 + s.potential() - potential0
                if kinetic > (1.0 + ENERGY_TOLERANCE) * budget + 1e-300:
                    raise fail(f"kinetic energy {kinetic:.4g} J is above the {budget:.4g} J "
                               "that the initial state and gravity can supply", step)
            stop = records.store(step, since_record, lists, wl_force)
            since_record = 0
            if stop:
                return records.result(step, rebuilds, worst, released, stopped=True)
    return records.result(n_steps, rebuilds, worst, released)


def _initial_elastic_energy(mat, x, radius, period, walls, nb_start, nb_j, wl_start, wl_w):
    """Elastic energy of the initial overlaps (a source the energy check must allow), J."""
    i = np.repeat(np.arange(len(radius)), np.diff(nb_start))
    d = x[i] - x[nb_j]
    for axis in range(3):
        if period[axis] > 0:
            d[:, axis] -= period[axis] * np.rint(d[:, axis] / period[axis])
    overlap = radius[i] + radius[nb_j] - np.linalg.norm(d, axis=1)
    r_eff = radius[i] * radius[nb_j] / (radius[i] + radius[nb_j])
    energy = float(np.sum(mat.elastic_energy(overlap, r_eff)))
    iw = np.repeat(np.arange(len(radius)), np.diff(wl_start))
    for k in range(len(wl_w)):
        dist = kernels.wall_distance(walls, wl_w[k], *x[iw[k]])[0]
        energy += float(mat.elastic_energy(radius[iw[k]] - dist, radius[iw[k]]))
    return energy
