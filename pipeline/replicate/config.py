"""The ``[dem]`` table of a run (run.toml, or campaign.toml defaults; the run wins): defaults,
validation with file + field errors, and the values a replicate is built from.

Every field is optional (``raw_schema/flume-run-1.schema.json``, object ``dem``, documents them
too). Lengths are along the bed coordinates of :mod:`pipeline.replicate.scene` (x downstream from
the gate, y across, z normal to the bed).

======================  ===========  ===================================================================
field                   default      meaning
======================  ===========  ===================================================================
release_length_m        0.5          length of the release box behind the gate, x in [-L, 0], m
release_height_m        0.2          height of the release box, z in [0, H], m
width_m                 flume width  simulated width; smaller gives a periodic lateral slice (flag
                                     ``dem_periodic_slice``), rounded to whole slit periods for a
                                     slit dam (at least as many as 4 grains across need)
scale                   1.0          particle-count scale in (0, 1]: every diameter is multiplied by
                                     scale^(-1/3), so the count falls by ``scale`` while the geometry
                                     stays (flag ``dem_coarse_grained``); the CLI's ``--scale``
                                     overrides it
d_min_ratio             0.6          radii uniform in [d_min_ratio, 1] Dmax/2 (1: monodisperse)
youngs_modulus_pa       5e7          Hertz Young's modulus: a softened stiffness (see below)
poisson_ratio           0.3
restitution             0.5          normal coefficient of restitution
friction                0.5          grain-grain Coulomb friction
bed_friction            0.4          grain-bed friction (wet runs: reduced, see scene.py)
wall_friction           0.3          grain-side wall (and back wall, gate, catch wall) friction
barrier_friction        0.3          grain-barrier friction
rolling_friction        0.3          rolling resistance mu_r of grains and every wall (dem.Material;
                                     how 0.3 was chosen: docs/dem_replicate.md)
duration_s              2.0          longest simulated time after the gate opens, s (the run stops
                                     earlier once the barrier load is static, sensors.py)
record_hz               1000         rate of the virtual sensors, Hz
seed                    0            seed of the packing (positions and radii)
depth_station_x_m       see below    where the approach depth is read: the manifest's
                                     ``video.depth_station_x_m``, else barrier x - 0.2 m
pore_pressure_ratio     (measured)   basal pore-pressure ratio lambda of a wet run; default the run's
                                     measured value from ``/reduced``
time_step_fraction      0.02         time step as a fraction of the shortest contact time
                                     (``dem.DT_FRACTION``; an addition, for the convergence study)
approach                "inflow"     ``"inflow"``: the run's measured approach flow is fed in a short
                                     way upstream of the depth station (:mod:`.inflow`); ``"release"``:
                                     the grains of the release box are released at t = 0 (a dam break)
inlet_offset_m          0.05         inflow: distance of the inlet upstream of the depth station, m
feed_s                  (record)     inflow: how long the inlet feeds, s; default the measured depth
                                     record at the station plus 0.15 s
head_slope_deg          12           inflow: slope of the fed head's surface to the bed, degrees
replicas                3            replicas per run with seeds seed, seed + 1, ... (the spread)
======================  ===========  ===================================================================

With ``approach = "inflow"`` the release box, the bed friction and the pore-pressure ratio are not
used (the inlet imposes what they would have produced); ``release_length_m`` and
``release_height_m`` still bound ``depth_station_x_m`` from upstream.

Why E = 5e7 Pa: glass or quartz grains have E ~ 5e10-7e10 Pa; the Hertz contact time scales as
E^(-2/5), so a 1000x softer grain lets the time step be ~16x larger. Static loads, rebound
velocities and the flow (governed by friction and restitution) are unchanged: under 0.1 m of
deposit a contact overlaps by about 1 % of a radius. Each grain impact's peak force falls as
E^(2/5) and its duration grows as E^(-2/5), with the same impulse (``dem.material`` notes); the
virtual sensors average over each record interval, so while a contact (~0.5 ms for 1 cm grains)
is shorter than the interval they see the impulse, not the peak: P_peak and F'_peak are little
affected, the sharpest single-grain spikes are. The limit is the impact speed: a grain hitting a
wall at v overlaps it by (15 pi rho v^2 / (12 E*))^(2/5) of its radius, 25 % (dem's blow-up
limit) near 4 m/s at 1e7 Pa and 14 % at 4.5 m/s at the default 5e7 Pa (the wet example runs reach
4.5 m/s); a run that reaches the limit fails saying so (docs/dem_replicate.md).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass, fields
from typing import Any

from pipeline.errors import InputError

#: Grains across the simulated width, at least (a slice narrower than this is one grain column).
MIN_GRAINS_ACROSS = 4
#: Grains along each edge of the release box, at least.
MIN_GRAINS_RELEASE = 2
#: Distance of the default depth station upstream of the barrier face, m.
DEFAULT_STATION_OFFSET_M = 0.2


@dataclass(frozen=True)
class DemConfig:
    """A replicate's settings, validated and resolved (module docstring for each field).

    ``width_m`` and ``depth_station_x_m`` are resolved against the manifest by
    :func:`dem_config`; ``pore_pressure_ratio`` stays None unless the table sets it.
    """

    release_length_m: float = 0.5
    release_height_m: float = 0.2
    width_m: float | None = None
    scale: float = 1.0
    d_min_ratio: float = 0.6
    youngs_modulus_pa: float = 5e7
    poisson_ratio: float = 0.3
    restitution: float = 0.5
    friction: float = 0.5
    bed_friction: float = 0.4
    wall_friction: float = 0.3
    barrier_friction: float = 0.3
    rolling_friction: float = 0.3
    duration_s: float = 2.0
    record_hz: float = 1000.0
    seed: int = 0
    depth_station_x_m: float | None = None
    pore_pressure_ratio: float | None = None
    time_step_fraction: float = 0.02
    approach: str = "inflow"
    inlet_offset_m: float = 0.05
    feed_s: float | None = None
    head_slope_deg: float = 12.0
    replicas: int = 3

    @property
    def inflow(self) -> bool:
        """The approach flow is fed in (not released from the box)."""
        return self.approach == "inflow"

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-able values (a task's spec, the fingerprint, ``/dem`` attrs)."""
        return asdict(self)

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> DemConfig:
        """Back from :meth:`to_dict` (no validation: the values were validated once)."""
        return cls(**{f.name: values[f.name] for f in fields(cls) if f.name in values})


FIELDS = tuple(f.name for f in fields(DemConfig))

# (low, high, low open, high open) of each number; None: unbounded on that side
_BOUNDS: dict[str, tuple[float | None, float | None, bool, bool]] = {
    "release_length_m": (0.0, None, True, False),
    "release_height_m": (0.0, None, True, False),
    "width_m": (0.0, None, True, False),
    "scale": (0.0, 1.0, True, False),
    "d_min_ratio": (0.0, 1.0, True, False),
    "youngs_modulus_pa": (0.0, None, True, False),
    "poisson_ratio": (-1.0, 0.5, True, True),
    "restitution": (0.0, 1.0, True, False),
    "friction": (0.0, None, False, False),
    "bed_friction": (0.0, None, False, False),
    "wall_friction": (0.0, None, False, False),
    "barrier_friction": (0.0, None, False, False),
    "rolling_friction": (0.0, None, False, False),
    "duration_s": (0.0, 60.0, True, False),
    "record_hz": (0.0, 1e5, True, False),
    "seed": (0.0, None, False, False),
    "depth_station_x_m": (None, None, False, False),
    "pore_pressure_ratio": (0.0, 1.0, False, False),
    "time_step_fraction": (0.0, 0.5, True, False),
    "inlet_offset_m": (0.0, None, True, False),
    "feed_s": (0.0, 60.0, True, False),
    "head_slope_deg": (0.0, 90.0, True, False),
    "replicas": (1.0, 20.0, False, False),
}
#: Values of ``approach``.
APPROACHES = ("inflow", "release")
#: Fields that must be integers.
_INTEGERS = ("seed", "replicas")


def _domain(low, high, low_open, high_open) -> str:
    parts = []
    if low is not None:
        parts.append(f"{'>' if low_open else '>='} {low:g}")
    if high is not None:
        parts.append(f"{'<' if high_open else '<='} {high:g}")
    return " and ".join(parts) or "finite"


def replicate_d_max(d_max_m: float, scale: float) -> float:
    """Largest grain diameter of a replicate, m: Dmax scale^(-1/3) (count down by ``scale``)."""
    return float(d_max_m) * float(scale) ** (-1.0 / 3.0)


def dem_config(manifest: dict[str, Any], *, file: str | Callable[[str], str] = "run.toml",
               scale: float | None = None) -> DemConfig:
    """The validated, resolved ``[dem]`` settings of a run.

    Parameters
    ----------
    manifest : dict
        The merged run manifest (README, "A campaign folder") with its optional ``dem`` table.
    file : str or callable
        How to name the manifest in messages, or a function of the field name (``"dem.scale"``)
        giving the file that set it (``campaign.toml`` for a campaign default).
    scale : float, optional
        Overrides ``dem.scale`` (the CLI's ``--scale``).

    Returns
    -------
    DemConfig

    Raises
    ------
    InputError
        Naming the file and the field (``dem.scale``, ``dem.width_m``, ...), with what is allowed.
    """
    where = file if callable(file) else (lambda _field, _file=file: _file)

    def fail(field: str, message: str) -> InputError:
        return InputError(where(field), field, message)

    table = manifest.get("dem", {}) or {}
    if not isinstance(table, dict):
        raise fail("dem", "must be a table")
    unknown = sorted(set(table) - set(FIELDS))
    if unknown:
        raise fail(f"dem.{unknown[0]}", f"unknown field (allowed: {', '.join(FIELDS)})")
    values: dict[str, Any] = {}
    for name in FIELDS:
        if name not in table:
            continue
        value = table[name]
        if name == "approach":
            if value not in APPROACHES:
                raise fail("dem.approach", f"must be one of {', '.join(map(repr, APPROACHES))}, got {value!r}")
            values[name] = value
            continue
        if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
            raise fail(f"dem.{name}", f"must be a finite number, got {value!r}")
        if name in _INTEGERS and not isinstance(value, int):
            raise fail(f"dem.{name}", f"must be an integer, got {value!r}")
        values[name] = value
    if scale is not None:
        values["scale"] = scale
    for name, value in values.items():
        if name == "approach":
            continue
        low, high, low_open, high_open = _BOUNDS[name]
        bad_low = low is not None and (value <= low if low_open else value < low)
        bad_high = high is not None and (value >= high if high_open else value > high)
        if bad_low or bad_high:
            origin = " (from --scale)" if name == "scale" and scale is not None else ""
            raise fail(f"dem.{name}", f"must be {_domain(low, high, low_open, high_open)}, got {value!r}{origin}")
    config = DemConfig(**values)
    return _resolve(config, manifest, fail, scale_given=scale is not None or "scale" in table,
                    width_given="width_m" in table)


def post_width_m(flume_width_m: float, n_slits: int, slit_width_m: float) -> float:
    """Width of each of the n + 1 posts of a slit dam, m: the solid width w - n b shared by
    n + 1 equal posts, the two end posts against the side walls."""
    return (flume_width_m - n_slits * slit_width_m) / (n_slits + 1)


def is_slit(barrier: dict[str, Any]) -> bool:
    """A slit dam with at least one slit of positive width (else a check dam: a plate)."""
    return (barrier.get("type") == "slit" and float(barrier.get("slit_width_m", 0) or 0) > 0
            and int(barrier.get("n_slits", 0) or 0) > 0)


def _resolve(config: DemConfig, manifest: dict[str, Any], fail, *, scale_given: bool,
             width_given: bool) -> DemConfig:
    """Fill the defaults that depend on the manifest and check what depends on it."""
    flume, barrier = manifest.get("flume", {}), manifest.get("barrier", {})
    material, video = manifest.get("material", {}), manifest.get("video", {}) or {}
    table = manifest.get("dem", {}) or {}
    flume_width = float(flume["width_m"])
    d_eff = replicate_d_max(material["d_max_m"], config.scale)
    x_barrier = float(barrier["x_m"])
    grain = f"{d_eff:.4g} m (Dmax {material['d_max_m']:g} m" + (
        f" coarse-grained by scale {config.scale:g})" if config.scale < 1 else ")")

    width = flume_width if config.width_m is None else float(config.width_m)
    if width > flume_width * (1 + 1e-9):
        raise fail("dem.width_m", f"{width:g} m is wider than the flume ({flume_width:g} m)")
    if width < flume_width and is_slit(barrier):
        # a periodic slice holds whole periods (one post + one slit), else B would change
        period = post_width_m(flume_width, int(barrier["n_slits"]), float(barrier["slit_width_m"])) \
            + float(barrier["slit_width_m"])
        # ... and at least as many as MIN_GRAINS_ACROSS grains need
        periods = max(1, round(width / period), math.ceil(MIN_GRAINS_ACROSS * d_eff / period - 1e-9))
        width = flume_width if periods >= int(barrier["n_slits"]) + 1 else periods * period
    if width < MIN_GRAINS_ACROSS * d_eff:
        field = "dem.width_m" if width_given else "dem.scale"
        raise fail(field, f"the simulated width {width:g} m holds fewer than {MIN_GRAINS_ACROSS} "
                   f"grains of {grain}; widen dem.width_m or raise dem.scale")
    for name in ("release_length_m", "release_height_m"):
        size = getattr(config, name)
        if size < MIN_GRAINS_RELEASE * d_eff:
            field = f"dem.{name}" if name in table or not scale_given else "dem.scale"
            raise fail(field, f"{size:g} m holds fewer than {MIN_GRAINS_RELEASE} grains of {grain}")
    if not x_barrier > d_eff:
        raise fail("barrier.x_m", f"{x_barrier:g} m: a DEM replicate needs the barrier face "
                   "downstream of the gate (x = 0) by more than one grain")

    station = config.depth_station_x_m
    station_field = "dem.depth_station_x_m"
    if station is None:
        if "depth_station_x_m" in video:
            station, station_field = float(video["depth_station_x_m"]), "video.depth_station_x_m"
        else:
            station = x_barrier - DEFAULT_STATION_OFFSET_M
    if not -config.release_length_m < station < x_barrier - d_eff:
        raise fail(station_field, f"{station:g} m is not between the back of the release box "
                   f"({-config.release_length_m:g} m) and the barrier face ({x_barrier:g} m)")
    if config.inflow and not config.inlet_offset_m > d_eff:
        raise fail("dem.inlet_offset_m", f"{config.inlet_offset_m:g} m: the inlet must lie more than one grain "
                   f"({grain}) upstream of the depth station, outside its window")
    return DemConfig(**{**config.to_dict(), "width_m": width, "depth_station_x_m": float(station)})
