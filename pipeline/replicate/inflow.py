"""The approach flow of a replicate: the run's measured flow, fed in by an inflow boundary a short
way upstream of the depth station.

A replicate is worth comparing with its run only when the flow that meets the simulated barrier
is the flow that met the lab's. The lab measures that flow at the depth station: the frontal
velocity v, the approach depth h, the bulk density rho and (with video) the depth history at
the station. The replicate imposes them, as DEM studies of flume impacts do (the model is
matched to the measured approach flow; its impact response is then the prediction):

* **Head**: the fed head's surface rises from the inlet at ``head_slope_deg`` (12 deg) to the
  bed, over at most 0.8 of the distance from the station to the barrier (so that the full depth
  passes the station before the front reaches the barrier, as the depth rule assumes; a head
  capped at half that distance, 20° steep for the example's depths, ran 4 % fast). A head
  as steep as the records show (a step) collapses forward on leaving the inlet: in trials on
  20 deg the front then reached the barrier 11 % faster than fed (2 % with the 12 deg head;
  on 25 deg 0.7 %).
* **Inlet**: a conveyor (:meth:`dem.Scene.add_inflow`) upstream of the inlet x_in =
  station - ``inlet_offset_m`` moves at the measured v; its grains are set free as they cross
  the inlet. The conveyor holds a settled random packing (:func:`settle_tile`, tiled along x),
  cut to the hydrograph: at a distance xi upstream of the inlet its surface is at the height
  the station saw a time xi / v after the front arrived (:func:`hydrograph`), so the head and
  the body of a surge are both fed. The cut is placed so that the surface rule of the virtual
  camera (:func:`pipeline.replicate.sensors.surface_height`) reads the measured depth on the
  conveyor itself (:func:`cut_offset`).
* **Hydrograph**: from the run's video track at the station (5-frame median, the depth rule's
  filter), from the front's arrival (the depth first above a fifth of h) to the reflected
  shock's arrival, divided by h; afterwards the inflow holds the last value. The inlet feeds
  for ``feed_s`` (default: that record's length plus ``FEED_TAIL_S``). A run without video
  (v and h from ``[reduce]``) or without a usable track is fed a constant depth h.
* **Bulk density**: the DEM grains carry no pore fluid, so a grain stands for itself and the
  fluid in its pores: its density is rho / phi, phi the conveyor packing's solid fraction
  read by the station's bulk-density rule. The fed flow then has the measured rho (and, for a
  dry run, rho / phi = rho_s Cs / phi is close to rho_s).
* **Bed**: friction and rolling resistance both tan(theta) (:func:`uniform_bed_friction`):
  a layer that slides or rolls on it is neither accelerated nor braked, so the flow that
  leaves the inlet at v reaches the barrier at v. The basal pore-pressure ratio of a wet run
  is not needed: it is what let the lab's flow reach v, which the inlet imposes.

* **Correction**: the DEM's v and h are read by the experiment's video rules at the end of the
  run; when v is off by more than 2.5 % or h by more than 5 % (half the acceptance tolerances),
  the fed v and h are scaled by measured / DEM (at most by a factor 1.25) and the flow is run
  once more from the same packing (flag ``dem_feed_corrected``; the fed values are stored):
  the reach's small acceleration or deceleration (the bed is tan(theta) for a sliding or
  rolling layer, but a sheared one is neither) is compensated at the inlet.

Limits: the flow is fed at one velocity (the measured frontal velocity) over its whole depth;
the reach from the inlet to the barrier is short (the default inlet is 0.05 m upstream of the
station), so the replicate reproduces the measured approach, not the flow's development down
the flume; the static load is that of the fed volume.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from scipy.ndimage import median_filter

from pipeline.physics import G_M_S2

#: Minimum approach depth in (replicate) Dmax: a shallower flow is a few grains whose "depth"
#: depends on where a rough top is put (flag ``dem_too_shallow``; the comparison is not made).
MIN_DEPTH_OVER_DMAX = 3.0
#: The front has arrived at the station once the depth exceeds this fraction of h.
ARRIVAL_FRACTION = 0.2
#: The inlet feeds this much longer than the measured hydrograph, s (the impact's aftermath).
FEED_TAIL_S = 0.15
#: Passes that correct the feed when the DEM's v or h is off (each a full re-run of the flow) ...
MAX_CORRECTIONS = 1
#: ... made when v is off by more than this fraction or h by more than twice it (half the
#: acceptance tolerances of 5 % and 10 %, so that the corrected replicate lands well inside) ...
CORRECT_ABOVE = 0.025
#: ... and never by more than this factor (also the tile's depth reserve).
MAX_CORRECTION = 1.25
#: The fed head is at most this fraction of the station-to-barrier distance long.
HEAD_REACH_FRACTION = 0.8
#: Feed of a run without a depth record, s.
FEED_CONSTANT_S = 0.3
#: The replicate runs this long after the last fed grain reaches the barrier, s, at most (the
#: deposit's static load; the stop rule may end it earlier, ``dem.duration_s`` caps it).
AFTER_FEED_S = 0.4
#: Length of the settled tile that is repeated along the conveyor, at least, m and in Dmax.
TILE_LENGTH_M = 0.1
TILE_LENGTH_DMAX = 8.0
#: The tile is settled this much higher than the deepest fed flow, in Dmax.
TILE_HEADROOM_DMAX = 2.0
#: Solid fraction the tile's grain count is chosen for.
TILE_SOLID_FRACTION = 0.6
#: Tile settled: rms speed below this fraction of sqrt(g Dmax); longest settling, s.
TILE_REST_FRACTION = 0.02
TILE_SETTLE_MAX_S = 1.0


@dataclass(frozen=True)
class ApproachFlow:
    """The measured approach flow a replicate feeds (SI units).

    Attributes
    ----------
    velocity_m_s, depth_m, bulk_density_kg_m3 : float
    hydrograph_t_s, hydrograph_depth : tuple of float
        Time since the front's arrival at the station and depth / h (empty: constant h).
    source : str
        ``"video"`` (a depth track) or ``"values"`` (v and h only, e.g. ``[reduce]``).
    """

    velocity_m_s: float
    depth_m: float
    bulk_density_kg_m3: float
    hydrograph_t_s: tuple[float, ...] = ()
    hydrograph_depth: tuple[float, ...] = ()
    source: str = "values"

    def to_dict(self) -> dict[str, Any]:
        return {"velocity_m_s": self.velocity_m_s, "depth_m": self.depth_m,
                "bulk_density_kg_m3": self.bulk_density_kg_m3,
                "hydrograph_t_s": list(self.hydrograph_t_s), "hydrograph_depth": list(self.hydrograph_depth),
                "source": self.source}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> ApproachFlow:
        return cls(float(values["velocity_m_s"]), float(values["depth_m"]), float(values["bulk_density_kg_m3"]),
                   tuple(float(v) for v in values.get("hydrograph_t_s", ())),
                   tuple(float(v) for v in values.get("hydrograph_depth", ())), str(values.get("source", "values")))

    def relative_depth(self, t_s: np.ndarray) -> np.ndarray:
        """Fed depth / h at times since the front crossed the inlet (the last value held)."""
        if not self.hydrograph_t_s:
            return np.ones_like(np.asarray(t_s, float))
        return np.interp(t_s, self.hydrograph_t_s, self.hydrograph_depth)

    def record_s(self) -> float:
        """Length of the measured hydrograph, s (0 without one)."""
        return float(self.hydrograph_t_s[-1]) if self.hydrograph_t_s else 0.0


def hydrograph(t_s: np.ndarray, depth_m: np.ndarray, depth: float,
               shock_arrival_s: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """The station's depth record from the front's arrival to the shock's, over h (module
    docstring); empty when the record never reaches ``ARRIVAL_FRACTION`` h before the shock."""
    t_s, depth_m = np.asarray(t_s, float), np.nan_to_num(np.asarray(depth_m, float))
    if len(t_s) < 2 or not depth > 0:
        return (), ()
    filtered = median_filter(depth_m, size=5, mode="nearest")
    end = len(t_s) if not math.isfinite(shock_arrival_s) else int(np.searchsorted(t_s, shock_arrival_s))
    arrived = np.flatnonzero(filtered[:end] > ARRIVAL_FRACTION * depth)
    if arrived.size < 2:
        return (), ()
    k0, k1 = int(arrived[0]), int(arrived[-1]) + 1
    rel = np.clip(filtered[k0:k1] / depth, 0.0, 1.0)
    return tuple(float(v) for v in t_s[k0:k1] - t_s[k0]), tuple(float(v) for v in rel)


def corrected(target: ApproachFlow, fed: ApproachFlow, v_m_s: float, h_m: float) -> ApproachFlow | None:
    """The feed for the next pass when the DEM read (v, h) off the target, else None (module
    docstring): the fed v and h scaled by target / DEM, each within a factor ``MAX_CORRECTION``
    of the target."""
    if not (v_m_s > 0 and h_m > 0):
        return None
    dv, dh = v_m_s / target.velocity_m_s - 1.0, h_m / target.depth_m - 1.0
    if abs(dv) <= CORRECT_ABOVE and abs(dh) <= 2 * CORRECT_ABOVE:
        return None

    def bounded(value: float, reference: float) -> float:
        return min(max(value, reference / MAX_CORRECTION), reference * MAX_CORRECTION)

    return ApproachFlow(bounded(fed.velocity_m_s * target.velocity_m_s / v_m_s, target.velocity_m_s),
                        bounded(fed.depth_m * target.depth_m / h_m, target.depth_m),
                        target.bulk_density_kg_m3, target.hydrograph_t_s, target.hydrograph_depth, target.source)


def uniform_bed_friction(inclination_deg: float) -> float:
    """Bed friction and rolling resistance of a uniform reach, tan(theta) (module docstring):
    a sliding layer feels mu g cos(theta) against g sin(theta), a rolling grain
    mu_r g cos(theta) likewise (dem.Material notes: a sphere on a plane rolls at
    g (sin theta - mu_r cos theta) / 1.4)."""
    return math.tan(math.radians(inclination_deg))


def flow_seconds(approach: ApproachFlow, feed_s: float, head_m: float, reach_m: float) -> float:
    """Simulated time the measurement needs, s: the conveyor (head and feed) and the reach from
    the inlet to the barrier crossed at v, then ``AFTER_FEED_S``."""
    return (head_m + reach_m) / approach.velocity_m_s + feed_s + AFTER_FEED_S


def feed_seconds(approach: ApproachFlow, feed_s: float | None) -> float:
    """How long the inlet feeds, s: ``feed_s``, else the hydrograph plus ``FEED_TAIL_S``."""
    if feed_s is not None:
        return float(feed_s)
    return approach.record_s() + FEED_TAIL_S if approach.hydrograph_t_s else FEED_CONSTANT_S


# --------------------------------------------------------------------------------------------
# the conveyor's packing
# --------------------------------------------------------------------------------------------


def tile_size(d_max_m: float, depth_m: float) -> tuple[float, float]:
    """(length, settled height) of the tile, m."""
    return max(TILE_LENGTH_M, TILE_LENGTH_DMAX * d_max_m), depth_m + TILE_HEADROOM_DMAX * d_max_m


def settle_tile(material, d_max_m: float, d_min_ratio: float, width_m: float, periodic: bool,
                depth_m: float, seed: int, *, threads: int = 1,
                progress=None) -> tuple[np.ndarray, np.ndarray, float]:
    """A settled random packing on a flat bed, periodic along x (and across when ``periodic``):
    grain centres and radii, m, and the tile length; the conveyor repeats it along x.

    The grains of a tile ``tile_size`` long filled at solid fraction 0.6 start as a loose
    seeded gas (:func:`dem.loose_packing`) and settle under gravity normal to the bed until
    their rms speed is below 2 % of sqrt(g Dmax) (at most 1 s).
    """
    import dem
    from pipeline.replicate.scene import mean_grain_volume

    length, height = tile_size(d_max_m, depth_m)
    n_grains = max(1, round(TILE_SOLID_FRACTION * length * width_m * height / mean_grain_volume(d_max_m, d_min_ratio)))
    spacing = 1.25
    pitch = spacing * d_max_m
    per_layer = max(1, int(length // pitch) * int(width_m // pitch))
    layers = math.ceil(n_grains / per_layer) + 1
    x, r = dem.loose_packing((0.0, 0.0, 0.0), (length, width_m, layers * pitch), d_max_m,
                             spacing=spacing, spread=1.0 - d_min_ratio, seed=seed)
    keep = np.argsort(x[:, 2], kind="stable")[:n_grains]
    x, r = x[keep], r[keep]
    scene = dem.Scene(material, gravity=(0.0, 0.0, -G_M_S2))
    scene.add_spheres(x, r)
    scene.add_plane((0, 0, 0), (0, 0, 1), name="bed")
    if periodic:
        scene.set_periodic(x=(0.0, length), y=(0.0, width_m))
    else:
        scene.set_periodic(x=(0.0, length))
        scene.add_plane((0, 0, 0), (0, 1, 0), name="side_left")
        scene.add_plane((0, width_m, 0), (0, -1, 0), name="side_right")
    rest = TILE_REST_FRACTION * math.sqrt(G_M_S2 * d_max_m)
    positions = scene.x.copy()

    def at_rest(state) -> bool:
        positions[state.ids] = state.x
        if progress is not None:
            progress(float(state.t))
        return state.t >= 0.1 and math.sqrt(np.mean(np.sum(state.v**2, axis=1))) < rest

    info = dem.timestep_info(scene)
    dem.simulate(scene, TILE_SETTLE_MAX_S, dt=0.02 * info.contact_time, record_every=0.005, record=(),
                 monitor=at_rest, threads=threads)
    positions[:, 0] %= length
    return positions, r, length


def _surface(x: np.ndarray, r: np.ndarray, length: float, width_m: float, d_max_m: float) -> np.ndarray:
    """The station surface rule on windows of 2 Dmax along a tile, m."""
    from pipeline.replicate.sensors import surface_height

    lows = np.arange(0.0, length - 2 * d_max_m + 1e-12, d_max_m)
    return np.array([surface_height(x, r, lo, lo + 2 * d_max_m, width_m, d_max_m) for lo in lows])


def cut_offset(x: np.ndarray, r: np.ndarray, length: float, width_m: float, d_max_m: float,
               depth_m: float) -> float:
    """How far below the wanted surface the tile is cut (grain centres above the cut are
    dropped) for the surface rule to read ``depth_m``, m: the rule's mean reading over the
    tile cut at ``depth_m`` less ``depth_m``, refined once."""
    offset = 0.0
    for _ in range(3):
        cut = depth_m - offset
        keep = x[:, 2] <= cut
        offset += float(np.mean(_surface(x[keep], r[keep], length, width_m, d_max_m))) - depth_m
    return offset


def tile_solid_fraction(x: np.ndarray, r: np.ndarray, length: float, width_m: float, depth_m: float) -> float:
    """Solid fraction of the tile below ``depth_m`` (the station's bulk-density rule)."""
    from pipeline.replicate.sensors import station_bulk_density

    return station_bulk_density(x, r, 1.0, 0.0, length, width_m, depth_m, 0.0)


def head_length(depth_m: float, head_slope_deg: float, max_head_m: float = math.inf) -> float:
    """Length of the fed head, m: the depth over tan(slope), at most ``max_head_m``."""
    return min(depth_m / math.tan(math.radians(head_slope_deg)), max_head_m)


def conveyor(tile: tuple[np.ndarray, np.ndarray, float], approach: ApproachFlow, inlet_x_m: float,
             feed_s: float, width_m: float, d_max_m: float, head_m: float = 0.0) -> tuple[np.ndarray, np.ndarray, float]:
    """The conveyor's grains (centres upstream of the inlet, radii) and their solid fraction.

    The tile is repeated upstream of the inlet for the head (``head_m`` long, the depth rising
    linearly from 0) and ``feed_s`` v of body, cut at ``h relative_depth(xi / v) - cut_offset``
    (module docstring).
    """
    tx, tr, length = tile
    v, h = approach.velocity_m_s, approach.depth_m
    offset = cut_offset(tx, tr, length, width_m, d_max_m, h)
    conveyor_length = max(v * feed_s + head_m, length)
    copies = math.ceil(conveyor_length / length)
    x = np.concatenate([tx + np.array([inlet_x_m - (k + 1) * length, 0.0, 0.0]) for k in range(copies)])
    r = np.tile(tr, copies)
    xi = inlet_x_m - x[:, 0]  # distance upstream of the inlet
    ramp = max(head_m, 1e-12)  # the head, ahead of the record
    rel = np.where(xi < ramp, xi / ramp * approach.relative_depth(0.0), approach.relative_depth((xi - head_m) / v))
    cut = h * rel - offset
    keep = (xi <= conveyor_length) & (x[:, 2] <= cut) & (xi > 0)
    keep_tile = tx[:, 2] <= h - offset
    phi = tile_solid_fraction(tx[keep_tile], tr[keep_tile], length, width_m, h)
    return x[keep], r[keep], phi


def measured_approach(reduced: dict[str, Any], tracks: dict[str, np.ndarray],
                      video: dict[str, Any]) -> ApproachFlow | None:
    """The approach flow a run's reduction measured (None without a positive v and h).

    ``reduced`` is the run's ``/reduced`` row (v, h and rho with their sources), ``tracks`` its
    video tracks and ``video`` the video measurements; the hydrograph is taken from the depth
    track only when h itself came from it (``depth_source = "video"``), so that a ``[reduce]``
    override of h is fed at that depth.
    """
    def number(key: str) -> float:
        try:
            value = float(reduced.get(key))
        except (TypeError, ValueError):
            return math.nan
        return value if math.isfinite(value) else math.nan

    v, h, rho = number("velocity_m_s"), number("depth_m"), number("density_kg_m3")
    if not (v > 0 and h > 0 and rho > 0):
        return None
    times: tuple[float, ...] = ()
    depths: tuple[float, ...] = ()
    if reduced.get("depth_source") == "video" and "depth_station_m" in tracks and "t_s" in tracks:
        shock = float(video.get("shock_arrival_s", math.nan))
        times, depths = hydrograph(tracks["t_s"], tracks["depth_station_m"], h, shock)
    return ApproachFlow(v, h, rho, times, depths, "video" if times else "values")
