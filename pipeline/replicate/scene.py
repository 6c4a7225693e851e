"""A run's manifest -> the DEM scene of its replicate and the layout of its virtual sensors.

Pure: :func:`build_scene` takes the merged manifest (a dict) and a :class:`DemConfig` and returns
a :class:`ReplicaScene` (a ``dem.Scene``, a :class:`SensorLayout` and a JSON-able description);
it runs nothing and opens no file. The replicate (:mod:`pipeline.replicate.replica`), the runup
sweep and the convergence study build their scenes with it.

Coordinates (the manifest's, README "A campaign folder"): the bed is the plane z = 0, x runs along the
bed downstream from the gate (the manifest's ``barrier.x_m`` is the face's x), y across the
channel (0..width), z normal to the bed; gravity is g (sin theta, 0, -cos theta).

* **Grains**: solid density ``material.solid_density_kg_m3``; diameters D = Dmax scale^(-1/3)
  (coarse-graining, :func:`replicate_d_max`), radii uniform in [d_min_ratio, 1] D/2, seeded
  (``dem.seed``). Their number is what fills the release box x in [-release_length_m, 0], z in
  [0, release_height_m] over the simulated width at solid fraction 0.6 (a poured packing); they
  start on a cubic lattice of spacing 1.05 D over the box's footprint, each centre jittered in its
  free gap (the 5 % keeps a monodisperse packing off a perfect crystal), stacked as high as
  needed (a loose lattice has a solid fraction of 0.25-0.45), and before t = 0 they settle
  behind the closed gate (the plane x = 0, :mod:`replicate`) to about the box's height.
* **Walls** (each with its own friction): the bed ``bed`` (z = 0; friction ``bed_friction``, for a
  wet run reduced as below), the back wall ``back`` at x = -release_length_m, side walls
  ``side_left`` (y = 0) and ``side_right`` (y = width) unless the width is a periodic slice, and the
  barrier: a check dam is one box ``plate`` (x from x_b to x_b + 0.02 m, the full width, z up to
  ``barrier.height_m``); a slit dam is n + 1 boxes ``post0..postN``, posts of width
  (w - n b)/(n + 1) between the n slits of width b, the end posts against the side walls, and a
  catch wall ``catch`` (plane x = x_b + 0.5 m, normal -x) keeps what passed in the domain. A
  check dam has no post geometry and no catch wall.
* **Periodic slice** (``dem.width_m`` below the flume width; flag ``dem_periodic_slice``): y is
  periodic with no side walls; for a slit dam the slice holds k whole periods (one post + one
  slit, k = round(width / (s + b))), the posts centred on y = j (s + b), j = 0..k (post0 and
  postk are the two images of the post on the periodic boundary). Its open fraction is
  b / (s + b), close to the flume's n b / w.
* **Rolling resistance**: grains and every wall have ``rolling_friction`` mu_r (the bed's reduced
  with its friction on a wet run, below).
* **Wet runs** (``fluid_density_kg_m3 > 0``): the fluid is represented by a pore-pressure-reduced
  basal friction, mu_bed,eff = mu_bed (1 - lambda), and rolling resistance, mu_r,bed,eff = mu_r (1 -
  lambda): both limits scale with the effective normal stress. lambda = the run's measured basal
  pore-pressure ratio u/sigma (``/reduced`` ``pore_pressure_ratio``; ``dem.pore_pressure_ratio``
  overrides it; neither: lambda = 0 and flag ``dem_no_pore_pressure``), clipped to [0, 0.95].
  No buoyancy and no drag: the measured lambda is the total pore pressure over the total normal
  stress, which already contains the hydrostatic part that buoyancy would model, so adding
  buoyancy would count it twice; drag relative to the grains' own mean velocity only damps their
  fluctuations. The reduced friction costs nothing per step. A dry run computes none of it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

import dem
from pipeline.physics import G_M_S2
from pipeline.replicate.config import DemConfig, is_slit, post_width_m, replicate_d_max

#: Barrier plate / post thickness along x, m.
BARRIER_THICKNESS_M = 0.02
#: Distance of the catch wall of a slit dam downstream of the barrier face, m.
CATCH_WALL_OFFSET_M = 0.5
#: Lattice spacing of the initial packing over the largest diameter (free gap for jitter).
LATTICE_GAP = 1.05
#: Solid fraction of the settled release the grain count is chosen for (poured spheres: 0.55-0.64).
RELEASE_SOLID_FRACTION = 0.6
#: Largest pore-pressure ratio applied to the bed friction (lambda -> 1 would be frictionless).
MAX_PORE_PRESSURE_RATIO = 0.95
#: Half-length of a basal stress patch along x, m (at least one replicate grain diameter).
BASAL_PATCH_HALF_M = 0.025
#: Height resolution of the virtual video (``cell_m`` of :func:`pipeline.video.measure.measure`),
#: as a fraction of the replicate's Dmax: the surface of a granular flow is rough on that scale.
HEIGHT_CELL_FRACTION = 0.25

BARRIER_SENSOR_KINDS = ("barrier_pressure", "barrier_force")


@dataclass(frozen=True)
class BarrierBand:
    """One barrier sensor's band of the face: contacts of spheres with centre height in
    [z_lo_m, z_hi_m) count for it."""

    name: str
    height_m: float
    z_lo_m: float
    z_hi_m: float


@dataclass(frozen=True)
class BasalPatch:
    """One basal normal-stress sensor: the bed patch |x - x_m| < half_length_m, full width."""

    name: str
    x_m: float
    half_length_m: float
    area_m2: float


@dataclass(frozen=True)
class SensorLayout:
    """Where the virtual sensors of :mod:`pipeline.replicate.sensors` look (SI units).

    Attributes
    ----------
    barrier_walls : tuple of str
        The barrier's walls (``plate``, or ``post0..postN``).
    barrier_x_m, barrier_thickness_m, barrier_height_m : float
    barrier_solid_width_m : float
        The face area per unit height that carries the load: the simulated width for a check
        dam, the posts' total width inside the slice for a slit dam.
    bands : tuple of BarrierBand
        One per manifest barrier sensor, lowest first: edges at the midpoints between sensor
        heights, the lowest from the bed, the highest to the barrier top.
    bed_wall : str
    basal : tuple of BasalPatch
    depth_station_x_m : float
    width_m : float
        Simulated width.
    bin_m : float
        The replicate's Dmax: half-width of the station windows, width of their lateral strips.
    mean_diameter_m : float
        Mean grain diameter (sets the least depth for a station's bulk density).
    height_cell_m : float
        Height resolution handed to the video measurement rules.
    """

    barrier_walls: tuple[str, ...]
    barrier_x_m: float
    barrier_thickness_m: float
    barrier_height_m: float
    barrier_solid_width_m: float
    bands: tuple[BarrierBand, ...]
    bed_wall: str
    basal: tuple[BasalPatch, ...]
    depth_station_x_m: float
    width_m: float
    bin_m: float
    mean_diameter_m: float
    height_cell_m: float


@dataclass(frozen=True)
class InflowGrains:
    """The conveyor of an imposed approach flow (:mod:`pipeline.replicate.inflow`): grain
    centres upstream of the inlet and radii, m; their velocity, m/s; the inlet's x, m; the
    grains' density, kg/m^3; the bed's friction and rolling resistance."""

    x: np.ndarray
    radius: np.ndarray
    velocity_m_s: float
    inlet_x_m: float
    grain_density_kg_m3: float
    bed_friction: float


@dataclass
class ReplicaScene:
    """A built replicate: the scene, its sensor layout, and what it is (JSON-able ``geometry``:
    grain size, widths, open fraction, frictions, lambda, counts) with its flags."""

    scene: dem.Scene
    layout: SensorLayout
    geometry: dict[str, Any] = field(default_factory=dict)
    flags: list[str] = field(default_factory=list)


def gravity_vector(inclination_deg: float) -> np.ndarray:
    """g (sin theta, 0, -cos theta), m/s^2: gravity in bed coordinates."""
    theta = math.radians(inclination_deg)
    return G_M_S2 * np.array([math.sin(theta), 0.0, -math.cos(theta)])


def effective_bed_friction(manifest: dict[str, Any], config: DemConfig,
                           measured_ratio: float | None) -> tuple[float, float | None, list[str]]:
    """mu_bed,eff, the lambda used (None for a dry run) and flags (module docstring rule)."""
    if not float(manifest.get("material", {}).get("fluid_density_kg_m3", 0.0) or 0.0) > 0:
        return config.bed_friction, None, []
    flags = []
    ratio = config.pore_pressure_ratio
    if ratio is None:
        ratio = measured_ratio if measured_ratio is not None and math.isfinite(measured_ratio) else None
    if ratio is None:
        ratio = 0.0
        flags.append("dem_no_pore_pressure")
    ratio = min(max(float(ratio), 0.0), MAX_PORE_PRESSURE_RATIO)
    return config.bed_friction * (1.0 - ratio), ratio, flags


def barrier_bands(sensors: list[dict[str, Any]], barrier_height_m: float) -> tuple[BarrierBand, ...]:
    """Bands of the manifest's barrier sensors (midpoints between heights; bed; barrier top).

    Sensors without a height or at/above the barrier top get no band (the reduction ignores
    them too, flags ``sensor_without_height``, ``sensor_above_barrier``); equal heights share
    the first one's band.
    """
    usable = sorted(((float(s["height_m"]), s["name"]) for s in sensors
                     if s.get("kind") in BARRIER_SENSOR_KINDS and s.get("height_m") is not None
                     and 0 <= float(s["height_m"]) < barrier_height_m), key=lambda p: p[0])
    heights = []
    for height, name in usable:
        if heights and abs(height - heights[-1][0]) < 1e-9:
            continue
        heights.append((height, name))
    if not heights:
        return ()
    z = np.array([h for h, _ in heights])
    edges = np.concatenate(([0.0], 0.5 * (z[1:] + z[:-1]), [barrier_height_m]))
    return tuple(BarrierBand(name, float(h), float(edges[i]), float(edges[i + 1]))
                 for i, (h, name) in enumerate(heights))


def _posts(config: DemConfig, flume_width: float, barrier: dict[str, Any]) -> tuple[list[tuple[float, float]], dict]:
    """(y_lo, y_hi) of every post, and the slit geometry of the simulated width."""
    n, b = int(barrier["n_slits"]), float(barrier["slit_width_m"])
    s = post_width_m(flume_width, n, b)
    if config.width_m >= flume_width * (1 - 1e-9):
        posts = [(j * (s + b), j * (s + b) + s) for j in range(n + 1)]
        return posts, {"n_slits": n, "post_width_m": s, "solid_width_m": (n + 1) * s,
                       "open_fraction": n * b / flume_width}
    k = max(1, round(config.width_m / (s + b)))  # config already rounded the width to k periods
    posts = [(j * (s + b) - 0.5 * s, j * (s + b) + 0.5 * s) for j in range(k + 1)]
    return posts, {"n_slits": k, "post_width_m": s, "solid_width_m": k * s,
                   "open_fraction": b / (s + b)}


def mean_grain_volume(d_max_m: float, d_min_ratio: float) -> float:
    """Mean volume of a grain with radius uniform in [d_min_ratio, 1] d_max/2, m^3:
    (4/3) pi E[r^3], E[r^3] = (b^4 - a^4) / (4 (b - a))."""
    b = 0.5 * d_max_m
    a = d_min_ratio * b
    mean_r3 = b**3 if b - a < 1e-12 * b else (b**4 - a**4) / (4.0 * (b - a))
    return 4.0 / 3.0 * math.pi * mean_r3


def release_packing(config: DemConfig, d_max_m: float, width_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Grain centres and radii of the release (module docstring), m.

    The grains that fill the release box at solid fraction ``RELEASE_SOLID_FRACTION`` are put on
    the box's footprint on a loose lattice (spacing 1.05 Dmax, jittered), as many layers high as
    they need, lowest layers first: they settle behind the gate to about the box height.
    """
    spacing = LATTICE_GAP * d_max_m
    length = config.release_length_m
    n_grains = max(1, round(RELEASE_SOLID_FRACTION * length * width_m * config.release_height_m
                            / mean_grain_volume(d_max_m, config.d_min_ratio)))
    columns = int(length // spacing) * int(width_m // spacing)
    layers = max(1, math.ceil(n_grains / columns))
    x, r = dem.lattice_packing((-length, 0.0, 0.0), (0.0, width_m, layers * spacing), spacing,
                               spread=1.0 - config.d_min_ratio, jitter=1.0, seed=config.seed)
    keep = np.argsort(x[:, 2], kind="stable")[:n_grains]
    return x[keep], r[keep] / LATTICE_GAP


def build_scene(manifest: dict[str, Any], config: DemConfig, *,
                measured_pore_pressure_ratio: float | None = None,
                grains: tuple[np.ndarray, np.ndarray] | None = None,
                gate: bool = False, inflow: InflowGrains | None = None) -> ReplicaScene:
    """The replicate's scene and sensor layout (module docstring).

    Parameters
    ----------
    manifest : dict
        The merged run manifest (README, "A campaign folder").
    config : DemConfig
        Resolved by :func:`pipeline.replicate.config.dem_config`.
    measured_pore_pressure_ratio : float, optional
        The run's measured basal u/sigma (wet runs; ``dem.pore_pressure_ratio`` wins).
    grains : (x, radius), optional
        Grain centres (n, 3) and radii (n,), m, instead of the release packing (the settled
        packing, or a test's own).
    gate : bool
        Add the closed gate ``gate`` (plane x = 0, normal -x), for settling before release.
    inflow : InflowGrains, optional
        Feed the grains in through an inlet instead of releasing them (no release box, no
        back wall; the bed's friction and the grains' density are the inflow's).

    Returns
    -------
    ReplicaScene
    """
    flume, material, barrier = manifest["flume"], manifest["material"], manifest["barrier"]
    flume_width = float(flume["width_m"])
    width = float(config.width_m)
    periodic = width < flume_width * (1 - 1e-9)
    d_eff = replicate_d_max(material["d_max_m"], config.scale)
    flags = (["dem_periodic_slice"] if periodic else []) + (["dem_coarse_grained"] if config.scale < 1 else [])
    bed = _bed(manifest, config, measured_pore_pressure_ratio, inflow)
    flags += bed.flags

    mat = dem.Material(density=bed.grain_density,
                       youngs_modulus=config.youngs_modulus_pa, poisson_ratio=config.poisson_ratio,
                       restitution=config.restitution, friction=config.friction, contact="hertz",
                       rolling_friction=config.rolling_friction)
    scene = dem.Scene(mat, gravity=gravity_vector(float(flume["inclination_deg"])))
    if inflow is not None:
        radius = inflow.radius
        scene.add_inflow(inflow.x, radius, (inflow.velocity_m_s, 0.0, 0.0), inflow.inlet_x_m)
    else:
        x, radius = release_packing(config, d_eff, width) if grains is None else grains
        scene.add_spheres(x=x, radius=radius)
    _add_flume_walls(scene, config, bed, width, periodic, back=inflow is None, gate=gate)

    geometry: dict[str, Any] = {
        "d_max_m": d_eff, "d_max_manifest_m": float(material["d_max_m"]), "scale": config.scale,
        "width_m": width, "flume_width_m": flume_width, "periodic": periodic,
        "barrier_type": "slit" if is_slit(barrier) else "check", "barrier_thickness_m": BARRIER_THICKNESS_M,
        "bed_friction": bed.friction, "bed_rolling_friction": bed.rolling_friction,
        "pore_pressure_ratio": bed.pore_pressure_ratio, "n_particles": int(scene.n_spheres),
    }
    walls, solid = _add_barrier(scene, config, barrier, geometry, d_eff, width, flume_width, periodic)
    layout = _sensor_layout(manifest, config, barrier, walls, solid, d_eff, width, radius)
    geometry["barrier_solid_width_m"] = solid
    return ReplicaScene(scene=scene, layout=layout, geometry=geometry, flags=flags)


@dataclass(frozen=True)
class _Bed:
    """The bed's contact with the grains, and the grains' density: dry, wet (effective stress)
    or as an inflow states them."""

    friction: float
    rolling_friction: float
    pore_pressure_ratio: float | None
    grain_density: float
    flags: list[str]


def _bed(manifest: dict[str, Any], config: DemConfig, measured_pore_pressure_ratio: float | None,
         inflow: InflowGrains | None) -> _Bed:
    if inflow is not None:
        return _Bed(inflow.bed_friction, inflow.bed_friction, None, inflow.grain_density_kg_m3, [])
    mu_bed, ratio, wet_flags = effective_bed_friction(manifest, config, measured_pore_pressure_ratio)
    bed_rolling = config.rolling_friction * (1.0 - (ratio or 0.0))  # effective stress
    return _Bed(mu_bed, bed_rolling, ratio, float(manifest["material"]["solid_density_kg_m3"]), list(wet_flags))


def _add_flume_walls(scene, config: DemConfig, bed: _Bed, width: float, periodic: bool, *, back: bool,
                     gate: bool) -> None:
    """The bed, the release box's back wall, the side walls (or a periodic slice) and the gate."""
    scene.add_plane((0, 0, 0), (0, 0, 1), name="bed", friction=bed.friction, rolling_friction=bed.rolling_friction)
    if back:
        scene.add_plane((-config.release_length_m, 0, 0), (1, 0, 0), name="back",
                        friction=config.wall_friction)
    if periodic:
        scene.set_periodic(y=(0.0, width))
    else:
        scene.add_plane((0, 0, 0), (0, 1, 0), name="side_left", friction=config.wall_friction)
        scene.add_plane((0, width, 0), (0, -1, 0), name="side_right", friction=config.wall_friction)
    if gate:
        scene.add_plane((0, 0, 0), (-1, 0, 0), name="gate", friction=config.wall_friction)


def _add_barrier(scene, config: DemConfig, barrier: dict[str, Any], geometry: dict[str, Any], d_eff: float,
                 width: float, flume_width: float, periodic: bool) -> tuple[tuple[str, ...], float]:
    """The barrier's boxes (a slit dam's posts and the catch wall behind, or a check dam's
    plate); returns the walls' names and the barrier's solid width, m. ``geometry`` gets the
    slits' numbers."""
    x_b, h_b = float(barrier["x_m"]), float(barrier["height_m"])
    below = -d_eff  # the barrier's boxes reach below the bed: no edge for grains to catch on
    if is_slit(barrier):
        posts, slits = _posts(config, flume_width, barrier)
        walls = tuple(scene.add_box((x_b, y_lo, below), (x_b + BARRIER_THICKNESS_M, y_hi, h_b),
                                    name=f"post{j}", friction=config.barrier_friction)
                      for j, (y_lo, y_hi) in enumerate(posts))
        catch_x = x_b + CATCH_WALL_OFFSET_M
        scene.add_plane((catch_x, 0, 0), (-1, 0, 0), name="catch", friction=config.wall_friction)
        b = float(barrier["slit_width_m"])
        geometry.update(slits, slit_width_m=b, b_over_dmax=b / d_eff, catch_wall_x_m=catch_x)
        return walls, slits["solid_width_m"]
    pad = d_eff if periodic else 0.0
    walls = (scene.add_box((x_b, -pad, below), (x_b + BARRIER_THICKNESS_M, width + pad, h_b),
                           name="plate", friction=config.barrier_friction),)
    geometry.update(n_slits=0, open_fraction=0.0, b_over_dmax=0.0)
    return walls, width


def _sensor_layout(manifest: dict[str, Any], config: DemConfig, barrier: dict[str, Any], walls, solid: float,
                   d_eff: float, width: float, radius: np.ndarray) -> SensorLayout:
    """Where the replicate's virtual sensors read: the barrier's bands, the basal patches, the
    depth station."""
    h_b = float(barrier["height_m"])
    basal = tuple(
        BasalPatch(s["name"], float(s["x_m"]), max(BASAL_PATCH_HALF_M, d_eff),
                   2.0 * max(BASAL_PATCH_HALF_M, d_eff) * width)
        for s in manifest.get("sensors", []) if s.get("kind") == "basal_normal" and s.get("x_m") is not None)
    return SensorLayout(
        barrier_walls=walls, barrier_x_m=float(barrier["x_m"]), barrier_thickness_m=BARRIER_THICKNESS_M,
        barrier_height_m=h_b, barrier_solid_width_m=solid,
        bands=barrier_bands(manifest.get("sensors", []), h_b), bed_wall="bed", basal=basal,
        depth_station_x_m=float(config.depth_station_x_m), width_m=width, bin_m=d_eff,
        mean_diameter_m=float(2.0 * radius.mean()), height_cell_m=HEIGHT_CELL_FRACTION * d_eff,
    )
