"""Virtual sensors of a replicate, read from the live DEM state at every record (numerics only).

:class:`VirtualSensors` is the ``monitor`` of :func:`dem.simulate` (called at t = 0 and at every
record); each rule is a function of plain arrays, so a test can apply it to a known state.
Positions are bed coordinates (:mod:`pipeline.replicate.scene`).

* **Barrier pressure** per manifest barrier sensor (:func:`band_pressures`): the face-normal (x)
  force on the barrier walls from the spheres whose centre height lies in the sensor's band
  (:func:`pipeline.replicate.scene.barrier_bands`: edges midway between sensor heights, the
  lowest from the bed, the highest to the barrier top; a centre above the top counts for the
  highest band), over band height x the barrier's solid width (the posts' width for a slit dam).
  Each sample is the mean of several snapshots of the contact forces spread over its record
  interval (:class:`VirtualSensors`), as a sensor's output integrates over its sampling interval.
  The band pressures integrate over the height to exactly the barrier's x-force per solid width.
* **Total barrier force** (:func:`barrier_force_x`): the x-force on the barrier walls; stored from
  ``SimulationResult.wall_forces`` (averaged over each record interval) for a check of F'.
* **Basal normal stress** per basal_normal sensor (:func:`basal_stress`): the elastic normal force
  (Hertz, ``material.normal_force(overlap, r)``; the dashpot part averages out over a contact)
  of the spheres overlapping the bed, overlap = r - z, whose centre lies in the patch
  |x - x_m| < 0.025 m (at least one grain diameter) across the simulated width, over the
  patch area. No pore-pressure channel: the replicate has no fluid.
* **Front** (:func:`front_position`): the most downstream grain front x + r once the leading
  grains that make less than one grain layer across the width (max(3, width / Dmax) grains) are
  set aside: a few grains rolling or saltating ahead of the body do not count, as the video's
  rule (a run of material at least 1 cm long) does not count them. (A rule on the height profile,
  bins one Dmax long covered at least one grain deep and contiguous from the body, was tried
  first: on the thin, ragged head of a flow a few grains wide its front jumped back and forth
  by several bins from frame to frame, which the velocity fit cannot use.)
* **Surface height at a station** (:func:`surface_height`): the grains with centre within
  +-Dmax of the station (along x) are split into lateral strips one Dmax wide; each strip's
  surface is its highest grain top z + r (0 if empty), and the station's height is the 90th
  percentile of the strips' surfaces, taken as a strip's own value (numpy ``method="lower"``:
  of 10 strips the second highest, of 4 the second highest). Why: the side camera sees the highest material along its
  line of sight, i.e. the top of the grain layer, which a percentile of *all* grains' z + r
  would put about 10 % too low; the percentile over strips drops the top tenth of the width,
  where a single airborne grain sits. ``depth_station_m`` uses the depth station;
  ``face_height_m`` the same rule on the window of two Dmax just upstream of the barrier face.
* **Bulk density at the station** (:func:`station_bulk_density`): solid volume of the grains
  with centre in the station window and below its surface height, over the window's volume
  (2 Dmax x width x height); NaN below two mean diameters of depth (a single grain layer's
  "bulk density" depends on where its rough top is put).
* **Stop rule** (:class:`StaticLoadStop`): the run stops early once the barrier load is static:
  at least ``STATIC_HOLD_S`` (0.3 s) after the first barrier contact, with the barrier's x-force
  (50 ms running mean) within +-5 % of its current value over the last 0.3 s and the grains'
  kinetic energy below 1 % of its maximum so far (a sloshing or draining pile is not static);
  or once every grain is at rest (rms speed below 1 % of sqrt(g Dmax) for 0.1 s, after the
  first 0.2 s), when the flow stopped short of the barrier.
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pipeline.replicate.scene import SensorLayout
from pipeline.store.dem import TRACKS  # what /dem/tracks stores: the records kept here

#: Percentile of the lateral strips' surfaces giving a station's height.
SURFACE_PERCENTILE = 90.0
#: A station's bulk density needs a flow at least this many mean grain diameters deep.
DENSITY_MIN_DIAMETERS = 2.0
#: Window of the face height, upstream of the face, in replicate Dmax.
FACE_WINDOW_DMAX = 2.0
#: The barrier load must have been static this long, s (and this long after the first contact).
STATIC_HOLD_S = 0.3
#: ... within this relative band of its current value ...
STATIC_BAND = 0.05
#: ... after a running mean over this window, s ...
STATIC_SMOOTH_S = 0.05
#: ... with the kinetic energy below this fraction of its maximum.
STATIC_KINETIC_FRACTION = 0.01
#: Grains at rest: rms speed below this fraction of sqrt(g Dmax) ...
REST_SPEED_FRACTION = 0.01
#: ... for this long, s, and not before REST_EARLIEST_S.
REST_HOLD_S = 0.1
REST_EARLIEST_S = 0.2


def barrier_force_x(contact_wall: np.ndarray, contact_force: np.ndarray, barrier_index: np.ndarray) -> float:
    """x-force on the barrier walls (indices ``barrier_index``) from the given contacts, N."""
    on = np.isin(contact_wall, barrier_index)
    return float(contact_force[on, 0].sum())


def band_pressures(x: np.ndarray, contact_sphere: np.ndarray, contact_wall: np.ndarray,
                   contact_force: np.ndarray, barrier_index: np.ndarray, edges: np.ndarray,
                   solid_width_m: float) -> np.ndarray:
    """Pressure in each band of the barrier face, Pa (module docstring rule).

    Parameters
    ----------
    x : (n, 3) float, m
        Sphere centres (the rows ``contact_sphere`` indexes).
    contact_sphere, contact_wall : (k,) int
    contact_force : (k, 3) float, N
        Force on the wall from the sphere.
    barrier_index : (m,) int
        Wall indices of the barrier.
    edges : (nb + 1,) float, m
        Band edges, lowest first.
    solid_width_m : float, m
    """
    nb = len(edges) - 1
    on = np.isin(contact_wall, barrier_index)
    z = x[contact_sphere[on], 2]
    band = np.clip(np.searchsorted(edges, z, side="right") - 1, 0, nb - 1)
    force = np.bincount(band, weights=contact_force[on, 0], minlength=nb)
    return force / (np.diff(edges) * solid_width_m)


def basal_stress(x: np.ndarray, radius: np.ndarray, normal_force: Callable, x_m: float,
                 half_length_m: float, area_m2: float) -> float:
    """Basal normal stress on a bed patch, Pa (module docstring rule).

    ``normal_force(overlap, r_eff)`` is the material's elastic normal force
    (:meth:`dem.Material.normal_force`); a sphere-plane contact has r_eff = r.
    """
    near = (np.abs(x[:, 0] - x_m) < half_length_m) & (x[:, 2] < radius)
    if not near.any():
        return 0.0
    overlap = radius[near] - x[near, 2]
    return float(np.sum(normal_force(overlap, radius[near])) / area_m2)


def front_position(x: np.ndarray, radius: np.ndarray, n_ignored: int) -> float:
    """Front x, m: the largest grain front x + r once the ``n_ignored`` most downstream grains are
    set aside (module docstring)."""
    if len(x) <= n_ignored:
        return math.nan
    ahead = x[:, 0] + radius
    return float(np.partition(ahead, len(ahead) - 1 - n_ignored)[len(ahead) - 1 - n_ignored])


def surface_height(x: np.ndarray, radius: np.ndarray, x_lo: float, x_hi: float, width_m: float,
                   strip_m: float) -> float:
    """Surface height over the window x_lo <= x < x_hi, m: the 90th percentile over lateral
    strips of the strips' highest grain top (module docstring)."""
    n_strips = max(1, int(round(width_m / strip_m)))
    inside = (x[:, 0] >= x_lo) & (x[:, 0] < x_hi)
    surface = np.zeros(n_strips)
    if inside.any():
        strip = np.clip((x[inside, 1] / width_m * n_strips).astype(np.int64), 0, n_strips - 1)
        np.maximum.at(surface, strip, x[inside, 2] + radius[inside])
    return float(np.percentile(surface, SURFACE_PERCENTILE, method="lower"))


def station_bulk_density(x: np.ndarray, radius: np.ndarray, density: float, x_lo: float,
                         x_hi: float, width_m: float, height_m: float, min_height_m: float) -> float:
    """Bulk density of the grains in the station window below ``height_m``, kg/m^3 (NaN when
    ``height_m`` < ``min_height_m``)."""
    if not height_m >= min_height_m:
        return math.nan
    inside = (x[:, 0] >= x_lo) & (x[:, 0] < x_hi) & (x[:, 2] < height_m)
    solid = 4.0 / 3.0 * math.pi * float(np.sum(radius[inside] ** 3))
    return density * solid / ((x_hi - x_lo) * width_m * height_m)


@dataclass
class StaticLoadStop:
    """The early-stop rule (module docstring): feed it (t, barrier force, rms speed, kinetic
    energy) per record."""

    record_dt_s: float
    rest_speed_m_s: float
    t: list = field(default_factory=list)
    force: list = field(default_factory=list)
    first_contact_s: float = math.nan
    rest_since_s: float = math.nan
    kinetic_max_j: float = 0.0
    reason: str = ""

    def update(self, t: float, force_n: float, rms_speed: float, kinetic_j: float) -> bool:
        """True when the run may stop after this record."""
        self.t.append(t)
        self.force.append(force_n)
        self.kinetic_max_j = max(self.kinetic_max_j, kinetic_j)
        if force_n != 0.0 and math.isnan(self.first_contact_s):
            self.first_contact_s = t
        if rms_speed < self.rest_speed_m_s and t >= REST_EARLIEST_S:
            if math.isnan(self.rest_since_s):
                self.rest_since_s = t
            if t - self.rest_since_s >= REST_HOLD_S:
                self.reason = "grains_at_rest"
                return True
        else:
            self.rest_since_s = math.nan
        if (math.isnan(self.first_contact_s) or t - self.first_contact_s < STATIC_HOLD_S
                or kinetic_j > STATIC_KINETIC_FRACTION * self.kinetic_max_j):
            return False
        window = max(1, int(round(STATIC_SMOOTH_S / self.record_dt_s)))
        held = int(round(STATIC_HOLD_S / self.record_dt_s)) + 1
        if len(self.force) < held + window:
            return False
        recent = np.convolve(np.asarray(self.force[-(held + window - 1):]), np.ones(window) / window,
                             mode="valid")
        now = recent[-1]
        if now > 0 and np.all(np.abs(recent - now) <= STATIC_BAND * now):
            self.reason = "static_barrier_load"
            return True
        return False


class VirtualSensors:
    """The ``monitor`` of a replicate: every virtual sensor, at every record.

    The monitor is called ``snapshots`` times per record interval (``dem.simulate``'s
    ``record_every`` is the interval / snapshots). Barrier pressures, the barrier force and basal
    stresses are the means of the snapshots of each interval (a sensor's output integrates over
    its sampling interval; one instantaneous snapshot per sample would alias the impacts of single
    grains, shorter than a record interval, into spikes); the tracks are read at the records.

    Parameters
    ----------
    layout : SensorLayout
    material : dem.Material
        For the elastic normal force of the basal patches.
    record_dt_s : float, s
        Record interval (for the stop rule's windows).
    gravity_m_s2 : float, m/s^2
    snapshots : int
        Monitor calls per record interval (see above).
    stop_early : bool
        Apply the stop rule (:class:`StaticLoadStop`).
    progress : callable, optional
        ``progress(t_s)`` after each record.
    """

    def __init__(self, layout: SensorLayout, material, record_dt_s: float, gravity_m_s2: float,
                 *, snapshots: int = 1, stop_early: bool = True,
                 progress: Callable[[float], None] | None = None):
        self.layout = layout
        self.material = material
        self.snapshots = int(snapshots)
        self.progress = progress
        self.stop_early = stop_early
        self.edges = np.array([b.z_lo_m for b in layout.bands] + ([layout.bands[-1].z_hi_m] if layout.bands else []))
        #: the front ignores this many leading grains: one grain layer across the width
        self.n_ignored = max(3, int(round(layout.width_m / layout.bin_m)))
        self.rows: dict[str, list] = {name: [] for name in TRACKS}
        self.pressures: list[np.ndarray] = []
        self.basal: list[np.ndarray] = []
        self.stop = StaticLoadStop(record_dt_s, REST_SPEED_FRACTION * math.sqrt(gravity_m_s2 * layout.bin_m))
        self._barrier_index: np.ndarray | None = None
        self._calls = 0
        self._sum_pressure = np.zeros(len(layout.bands))
        self._sum_basal = np.zeros(len(layout.basal))
        self._sum_force = 0.0
        self.final_x: np.ndarray | None = None  # the latest positions, in scene order

    def __call__(self, state) -> bool:
        lay = self.layout
        if self._barrier_index is None:
            self._barrier_index = np.array([state.wall_names.index(w) for w in lay.barrier_walls])
        x, r = state.x, state.radius
        if lay.bands:
            self._sum_pressure += band_pressures(x, state.contact_sphere, state.contact_wall, state.contact_force,
                                                 self._barrier_index, self.edges, lay.barrier_solid_width_m)
        self._sum_basal += [basal_stress(x, r, self.material.normal_force, p.x_m, p.half_length_m, p.area_m2)
                            for p in lay.basal]
        self._sum_force += barrier_force_x(state.contact_wall, state.contact_force, self._barrier_index)
        calls, self._calls = self._calls, self._calls + 1
        if calls % self.snapshots:
            return False  # a snapshot between records
        n = 1 if calls == 0 else self.snapshots  # the record at t = 0 is one snapshot
        self.pressures.append(self._sum_pressure / n)
        self.basal.append(self._sum_basal / n)
        force = self._sum_force / n
        self._sum_pressure, self._sum_basal, self._sum_force = np.zeros_like(self._sum_pressure), np.zeros_like(self._sum_basal), 0.0

        if self.final_x is None:
            self.final_x = np.empty_like(x)
        self.final_x[state.ids] = x
        rows = self.rows
        rows["t_s"].append(float(state.t))
        rows["front_x_m"].append(front_position(x, r, self.n_ignored))
        d = lay.bin_m
        xs = lay.depth_station_x_m
        depth = surface_height(x, r, xs - d, xs + d, lay.width_m, d)
        rows["depth_station_m"].append(depth)
        rows["face_height_m"].append(surface_height(x, r, lay.barrier_x_m - FACE_WINDOW_DMAX * d,
                                                    lay.barrier_x_m, lay.width_m, d))
        rows["bulk_density_station_kg_m3"].append(station_bulk_density(
            x, r, self.material.density, xs - d, xs + d, lay.width_m, depth,
            DENSITY_MIN_DIAMETERS * lay.mean_diameter_m))
        rows["passed_fraction"].append(float(np.mean(x[:, 0] > lay.barrier_x_m + lay.barrier_thickness_m)))
        speed2 = np.sum(state.v**2, axis=1)
        kinetic = float(0.5 * np.dot(state.mass, speed2))
        rows["kinetic_energy_j"].append(kinetic)
        rows["barrier_force_x_sampled_n"].append(force)
        if self.progress is not None:
            self.progress(float(state.t))
        if not self.stop_early:
            return False
        return self.stop.update(float(state.t), force, float(math.sqrt(speed2.mean())), kinetic)

    def arrays(self) -> dict[str, np.ndarray]:
        """Everything recorded: the tracks, ``barrier_pressure_pa`` (bands, records) and
        ``basal_normal_pa`` (patches, records)."""
        out = {name: np.asarray(values, dtype=float) for name, values in self.rows.items()}
        n = len(out["t_s"])
        out["barrier_pressure_pa"] = np.asarray(self.pressures, dtype=float).T.reshape(len(self.layout.bands), n)
        out["basal_normal_pa"] = np.asarray(self.basal, dtype=float).T.reshape(len(self.layout.basal), n)
        return out
