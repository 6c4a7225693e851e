"""One run's DEM replicate: build its scene (fed by the measured approach flow, or released from a
box), simulate with virtual sensors, and turn the records into a :class:`pipeline.run.Run` of the
same shape as an experiment, so that :func:`pipeline.reduce.reduction.reduce_run` reduces it
exactly like one.

* :func:`replicate_task` (``spec -> result``, both plain data: picklable for
  :func:`pipeline.scaleout.map_tasks`) runs the simulation; it opens no file.
  ``spec = {"run_id", "manifest", "config" (DemConfig.to_dict()), "pore_pressure_ratio"
  (the run's measured u/sigma or None), "approach" (the measured approach flow,
  :meth:`pipeline.replicate.inflow.ApproachFlow.to_dict`, for ``approach = "inflow"``), "files"
  (optional: the file that set each ``dem.*`` field, for messages), "threads" (optional, default 1: runs go in parallel as tasks, not
  threads, and a shared two-core machine loses more than it gains from numba threads)}``.
* :func:`replica_run` and :func:`reduce_replicate` build the replica Run and reduce it
  (numerics only); the stage (:mod:`pipeline.replicate.stage`) does the file I/O.

The inflow (``approach = "inflow"``, the default; :mod:`pipeline.replicate.inflow`): a tile of the
replicate's grains settles (its time is ``settle_s``), the conveyor cut from it feeds the
measured flow from t = 0, and the flow runs for what the measurement needs
(:func:`pipeline.replicate.inflow.flow_seconds`, at most ``dem.duration_s``) or until the stop
rule holds.

The release (``approach = "release"``): the grains of :func:`pipeline.replicate.scene.build_scene`
first settle behind the closed gate (plane x = 0) until their rms speed is below 2 % of
sqrt(g Dmax) (at most ``SETTLE_MAX_S``); the settled packing is released at rest at t = 0, the
gate removed (the DAQ trigger is t = 0 in the experiments too). The flow then runs for
``dem.duration_s`` or until the stop rule of :mod:`pipeline.replicate.sensors` holds.

The replica's manifest is the run's with what the replicate actually is: ``material.d_max_m``
the replicate's grain size, ``flume.width_m`` and ``barrier.n_slits`` the simulated slice,
``material.bulk_density_kg_m3`` the grains' bulk density measured at the depth station in the
approach flow (mean over the records before the reflected shock where the depth is at least
half its maximum; its standard deviation as ``_u``; a flow too thin there for a bulk density,
under two grain diameters, gets the release's 0.6 rho_s, flag ``dem_density_assumed``), the barrier and basal sensors it emulates
(``gain_rel_u = 0``: no calibration), no ``[reduce]`` overrides of v and h (the DEM measures its
own), the static-load window matched to the stop rule (``static_window_s = 0.2``,
``static_min_delay_s = 0.1``), and a ``dem`` source. Channels start ``PRE_TRIGGER_S`` before
t = 0 with the state at rest behind the gate (exact: nothing moves before the release), so the
reduction's noise window sees an exactly quiet sensor. A flow that never reaches the depth
station has no approach depth (NaN, flag ``no_depth``), not h = 0.
"""
from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import asdict
from typing import Any

import numpy as np

import dem
from dem.simulate import MAX_OVERLAP
from pipeline import __version__
from pipeline.physics import G_M_S2
from pipeline.reduce.reduction import ReducedRun, reduce_run
from pipeline.replicate import inflow
from pipeline.replicate.config import DemConfig, replicate_d_max
from pipeline.replicate.scene import RELEASE_SOLID_FRACTION, InflowGrains, ReplicaScene, build_scene
from pipeline.replicate.sensors import VirtualSensors
from pipeline.run import Run, Source
from pipeline.store.dem import TRACKS
from pipeline.video.measure import measure

#: Longest settling behind the gate, s (simulated).
SETTLE_MAX_S = 1.0
#: Settled: rms grain speed below this fraction of sqrt(g Dmax).
SETTLE_SPEED_FRACTION = 0.02
#: Settling is never shorter than this, s.
SETTLE_MIN_S = 0.05
#: Settling check interval, s.
SETTLE_RECORD_S = 0.005
#: Samples before t = 0 in the replica's channels, s.
PRE_TRIGGER_S = 0.05
#: Static-load window of the replica's reduction, s (inside the 0.3 s static hold of the stop rule).
REPLICA_STATIC_WINDOW_S = 0.2
REPLICA_STATIC_MIN_DELAY_S = 0.1
#: Young's modulus factor of the one stiffer rerun of a replicate whose grains overlapped past
#: ``max_overlap`` (a dense front jammed against a wall: force chains load single contacts far
#: beyond one grain's impact). Hertz overlap at a given load falls as E^(-2/3), at a given
#: impact speed as E^(-2/5): x5 -> 0.34 and 0.53 of the overlap; the time step shrinks as
#: E^(-2/5), so the rerun costs ~1.9x the run it replaces (flag ``dem_stiffened``).
STIFFEN_FACTOR = 5.0
#: Channel kinds the replicate emulates.
EMULATED_KINDS = ("barrier_pressure", "barrier_force", "basal_normal")


def time_step(replica: ReplicaScene, config: DemConfig, record_dt_s: float) -> float:
    """``time_step_fraction`` of the scene's shortest contact time, shortened to a whole number
    of steps per record, s."""
    info = dem.timestep_info(replica.scene)
    dt = config.time_step_fraction * info.contact_time
    return record_dt_s / math.ceil(record_dt_s / dt) if record_dt_s > dt else dt


def sampling(replica: ReplicaScene, config: DemConfig) -> tuple[float, int, float]:
    """(record interval, snapshots per record, time step), s.

    The record interval is 1 / ``record_hz``; the virtual sensors take ``snapshots`` =
    ceil(2 interval / contact time) snapshots of the contact forces per record (every contact is
    seen at least twice, :class:`VirtualSensors`); the step is ``time_step_fraction`` of the
    shortest contact time, shortened to a whole number of steps per snapshot.
    """
    info = dem.timestep_info(replica.scene)
    record_dt = 1.0 / config.record_hz
    snapshots = max(1, math.ceil(2.0 * record_dt / info.contact_time))
    snapshot_dt = record_dt / snapshots
    dt = config.time_step_fraction * info.contact_time
    return record_dt, snapshots, snapshot_dt / math.ceil(snapshot_dt / dt - 1e-9)


def settle(replica: ReplicaScene, config: DemConfig, *, threads: int = 1) -> tuple[np.ndarray, float]:
    """Let the grains of a gated scene come to rest; their centres (scene order), m, and the
    settling time, s (module docstring)."""
    scene = replica.scene
    rest = SETTLE_SPEED_FRACTION * math.sqrt(G_M_S2 * replica.layout.bin_m)
    positions = scene.x.copy()
    elapsed = [0.0]

    def at_rest(state) -> bool:
        positions[state.ids] = state.x
        elapsed[0] = float(state.t)
        return state.t >= SETTLE_MIN_S and math.sqrt(np.mean(np.sum(state.v**2, axis=1))) < rest

    dt = time_step(replica, config, SETTLE_RECORD_S)
    dem.simulate(scene, SETTLE_MAX_S, dt=dt, record_every=SETTLE_RECORD_S, record=(),
                 monitor=at_rest, threads=threads)
    return positions, elapsed[0]


class ReplicateError(Exception):
    """A replicate that cannot run as configured; the message names the file and field
    (a plain exception, so it pickles back from a scale-out worker)."""


class TooSoftError(ReplicateError):
    """Grains overlapped past ``max_overlap``: the replicate's stiffness is too low for it."""


def _released_scene(spec, manifest, config, threads, progress) -> tuple[ReplicaScene, float]:
    """The release-box scene, settled behind the gate (module docstring); and the settling time."""
    ratio = spec.get("pore_pressure_ratio")
    gated = build_scene(manifest, config, measured_pore_pressure_ratio=ratio, gate=True)
    if progress is not None:
        progress(0.0, SETTLE_MAX_S + config.duration_s)
    settled, settle_s = settle(gated, config, threads=threads)
    replica = build_scene(manifest, config, measured_pore_pressure_ratio=ratio,
                          grains=(settled, gated.scene.radius.copy()))
    return replica, settle_s


def _inflow_plan(approach: inflow.ApproachFlow, manifest, config) -> tuple[float, float, float, float]:
    """(inlet x, feed, head length, flow time) of a fed replicate, m and s."""
    inlet = float(config.depth_station_x_m) - config.inlet_offset_m
    feed = inflow.feed_seconds(approach, config.feed_s)
    x_barrier = float(manifest["barrier"]["x_m"])
    head = inflow.head_length(approach.depth_m, config.head_slope_deg,
                              inflow.HEAD_REACH_FRACTION * (x_barrier - float(config.depth_station_x_m)))
    return inlet, feed, head, min(config.duration_s, inflow.flow_seconds(approach, feed, head, x_barrier - inlet))


def _inflow_tile(approach: inflow.ApproachFlow, manifest, config, threads, progress):
    """The settled tile of the conveyor (deep enough for a corrected feed) and its settling time."""
    material = manifest["material"]
    d_eff = replicate_d_max(material["d_max_m"], config.scale)
    width = float(config.width_m)
    periodic = width < float(manifest["flume"]["width_m"]) * (1 - 1e-9)
    grains = dem.Material(density=float(material["solid_density_kg_m3"]), youngs_modulus=config.youngs_modulus_pa,
                          poisson_ratio=config.poisson_ratio, restitution=config.restitution,
                          friction=config.friction, contact="hertz", rolling_friction=config.rolling_friction)
    total = inflow.TILE_SETTLE_MAX_S + _inflow_plan(approach, manifest, config)[3]
    settled = [0.0]

    def settling(t: float) -> None:
        settled[0] = t
        if progress is not None:
            progress(t, total)

    tile = inflow.settle_tile(grains, d_eff, config.d_min_ratio, width, periodic,
                              inflow.MAX_CORRECTION * approach.depth_m, config.seed, threads=threads,
                              progress=settling)
    return tile, settled[0]


def _inflow_scene(target: inflow.ApproachFlow, fed: inflow.ApproachFlow, tile, manifest, config) -> ReplicaScene:
    """The scene fed with ``fed`` (the measured approach flow ``target``, or its correction)."""
    d_eff = replicate_d_max(manifest["material"]["d_max_m"], config.scale)
    inlet, feed, head, flow_s = _inflow_plan(fed, manifest, config)
    x, radius, phi = inflow.conveyor(tile, fed, inlet, feed, float(config.width_m), d_eff, head)
    bed = inflow.uniform_bed_friction(float(manifest["flume"]["inclination_deg"]))
    density = target.bulk_density_kg_m3 / phi
    replica = build_scene(manifest, config, inflow=InflowGrains(x, radius, fed.velocity_m_s, inlet, density, bed))
    replica.geometry.update(
        approach=target.to_dict(), fed_velocity_m_s=fed.velocity_m_s, fed_depth_m=fed.depth_m,
        inlet_x_m=inlet, feed_s=feed, head_m=head, conveyor_solid_fraction=phi, grain_density_kg_m3=density,
        tile_grains=int(len(tile[1])), depth_over_dmax=target.depth_m / d_eff, flow_s=flow_s)
    if target.depth_m < inflow.MIN_DEPTH_OVER_DMAX * d_eff:
        replica.flags.append("dem_too_shallow")
    return replica


def _simulate(spec, replica: ReplicaScene, config, threads, progress, offset_s: float):
    """Run a built replicate with its virtual sensors: (dem result, sensors, record dt, snapshots)."""
    scene, layout = replica.scene, replica.layout
    flow_s = float(replica.geometry.get("flow_s", config.duration_s))
    flow_progress = None if progress is None else (lambda t: progress(offset_s + t, offset_s + flow_s))
    record_dt, snapshots, dt = sampling(replica, config)
    sensors = VirtualSensors(layout, scene.material, record_dt, G_M_S2, snapshots=snapshots, progress=flow_progress)
    duration = record_dt * math.ceil(flow_s / record_dt - 1e-9)
    try:
        result = dem.simulate(scene, duration, dt=dt, record_every=record_dt / snapshots, record=(),
                              monitor=sensors, threads=threads)
    except dem.BlowUpError as exc:
        if "overlap" not in str(exc):
            raise
        field = "dem.youngs_modulus_pa"
        where = spec.get("files", {}).get(field, f"{spec['run_id']}/run.toml")
        e_star = config.youngs_modulus_pa / (2.0 * (1.0 - config.poisson_ratio**2))
        rho = float(scene.material.density)
        v_limit = math.sqrt(MAX_OVERLAP ** 2.5 * 12.0 * e_star / (15.0 * math.pi * rho))
        raise TooSoftError(
            f"{where}: {field}: {exc}. The grains are too soft for this flow's impact speeds: a grain "
            "hitting a wall at v overlaps it by (15 pi rho v^2 / (12 E*))^(2/5) of its radius "
            f"(Hertz, E* = E / (2 (1 - nu^2))), the stop limit at v = {v_limit:.2g} m/s with "
            f"E = {config.youngs_modulus_pa:.3g} Pa; raise dem.youngs_modulus_pa (x5 raises that speed "
            "x2.2)") from None
    return result, sensors, record_dt, snapshots


def _approach_read(sensors: VirtualSensors, layout) -> tuple[float, float]:
    """The DEM's v and h by the video rules (as :func:`replica_run` reads them)."""
    rows = sensors.rows
    m = measure(np.asarray(rows["t_s"]), np.asarray(rows["front_x_m"]), np.asarray(rows["depth_station_m"]),
                np.asarray(rows["face_height_m"]), x_barrier=layout.barrier_x_m, cell_m=layout.height_cell_m)
    return float(m.velocity_m_s), float(m.depth_m)


def replicate(spec: dict[str, Any], progress: Callable[[float, float], None] | None = None) -> dict[str, Any]:
    """Simulate one run's replicate (module docstring); plain arrays and dicts out.

    Parameters
    ----------
    spec : dict
        See the module docstring.
    progress : callable, optional
        ``progress(done_s, total_s)``: simulated seconds done, of an estimated total, from the
        first second (the settling of the packing included).

    Returns
    -------
    dict
        ``run_id``, ``wall_names``, ``arrays`` (the records of :class:`VirtualSensors`, plus ``barrier_force_x_n``:
        the barrier's x-force averaged over each record interval; ``wall_forces_n`` (records,
        walls, 3) every wall's, in the order of ``wall_names``; ``final_x_m`` (n, 3) and
        ``radius_m`` (n,): the grains at the end, scene order), ``layout`` and ``geometry``
        (dicts), ``flags``, ``config``, and the run figures ``n_particles``, ``dt_s``,
        ``dt_limit_s``, ``contact_time_s``, ``record_dt_s``, ``snapshots``, ``simulated_s``, ``settle_s``,
        ``wall_s``, ``n_steps``, ``max_overlap``, ``threads``, ``stopped_early``, ``stop_reason``,
        ``mass_kg``.
    """
    start = time.perf_counter()
    config = DemConfig.from_dict(spec["config"])
    stiffened = False
    try:
        replica, result, sensors, record_dt, snapshots, settle_s, corrections = _run(spec, config, progress)
    except TooSoftError:  # once more, stiffer (STIFFEN_FACTOR); a second failure is the user's
        exc_e = config.youngs_modulus_pa
        config = dataclasses.replace(config, youngs_modulus_pa=config.youngs_modulus_pa * STIFFEN_FACTOR)
        stiffened = True
        try:
            replica, result, sensors, record_dt, snapshots, settle_s, corrections = _run(spec, config, progress)
        except TooSoftError as again:
            raise TooSoftError(f"{again} (this was already the rerun x{STIFFEN_FACTOR:g} stiffer; "
                               f"the first run failed at E = {exc_e:.3g} Pa)") from None
    scene, layout = replica.scene, replica.layout
    arrays = sensors.arrays()
    # wall forces: the snapshots' interval means, averaged over each record interval
    walls = result.wall_forces
    whole = (len(walls) - 1) // snapshots * snapshots
    walls = np.concatenate([walls[:1], walls[1:1 + whole].reshape(-1, snapshots, *walls.shape[1:]).mean(axis=1)])
    barrier = [result.wall_names.index(w) for w in layout.barrier_walls]
    arrays["barrier_force_x_n"] = walls[:, barrier, 0].sum(axis=1)
    arrays["wall_forces_n"] = walls
    arrays["final_x_m"] = sensors.final_x
    arrays["radius_m"] = scene.radius.copy()
    flags = list(replica.flags)
    if corrections:
        flags.append("dem_feed_corrected")
    if stiffened:
        flags.append("dem_stiffened")
    if result.stopped_early:
        flags.append("dem_stopped_early")
    return {
        "run_id": spec["run_id"], "arrays": arrays, "layout": asdict(layout),
        "geometry": replica.geometry, "flags": flags, "wall_names": list(result.wall_names), "config": config.to_dict(),
        "n_particles": int(scene.n_spheres), "mass_kg": float(scene.mass.sum()),
        "dt_s": float(result.dt), "dt_limit_s": float(result.dt_limit),
        "contact_time_s": float(result.contact_time), "record_dt_s": float(record_dt),
        "snapshots": int(snapshots),
        "simulated_s": float(result.t[-1]), "settle_s": float(settle_s),
        "n_steps": int(result.n_steps), "max_overlap": float(result.max_overlap),
        "threads": int(result.threads), "stopped_early": bool(result.stopped_early),
        "stop_reason": sensors.stop.reason, "wall_s": time.perf_counter() - start,
        "package_version": __version__,
    }


def _run(spec: dict[str, Any], config: DemConfig, progress):
    """Build and simulate one replicate with ``config``: (replica, dem result, sensors, record dt,
    snapshots, settling time, feed corrections)."""
    manifest = spec["manifest"]
    threads = int(spec.get("threads") or 1)
    corrections = 0
    if not config.inflow:
        replica, settle_s = _released_scene(spec, manifest, config, threads, progress)
        result, sensors, record_dt, snapshots = _simulate(spec, replica, config, threads, progress, settle_s)
    else:
        target = inflow.ApproachFlow.from_dict(spec["approach"])
        tile, settle_s = _inflow_tile(target, manifest, config, threads, progress)
        fed, offset = target, settle_s
        while True:
            replica = _inflow_scene(target, fed, tile, manifest, config)
            result, sensors, record_dt, snapshots = _simulate(spec, replica, config, threads, progress, offset)
            v, h = _approach_read(sensors, replica.layout)
            fed_next = inflow.corrected(target, fed, v, h)
            if fed_next is None or corrections >= inflow.MAX_CORRECTIONS:
                break
            fed, corrections, offset = fed_next, corrections + 1, offset + float(result.t[-1])
        replica.geometry["corrections"] = corrections
    return replica, result, sensors, record_dt, snapshots, settle_s, corrections


def replicate_task(spec: dict[str, Any]) -> dict[str, Any]:
    """:func:`replicate` without progress: the module-level, picklable task of one run."""
    return replicate(spec)


# --------------------------------------------------------------------------------------------
# the replica as a Run
# --------------------------------------------------------------------------------------------


def approach_bulk_density(t: np.ndarray, depth: np.ndarray, density: np.ndarray,
                          depth_m: float, shock_arrival_s: float) -> tuple[float, float]:
    """Mean and standard deviation of the station's bulk density over the approach flow
    (records before the shock where the depth is at least half of ``depth_m``), kg/m^3."""
    before = t <= shock_arrival_s if math.isfinite(shock_arrival_s) else np.ones(len(t), bool)
    use = before & (depth >= 0.5 * depth_m) & np.isfinite(density)
    if not use.any():
        return math.nan, math.nan
    return float(density[use].mean()), float(density[use].std())


def replica_manifest(manifest: dict[str, Any], result: dict[str, Any], bulk_density: tuple[float, float]) -> dict[str, Any]:
    """The replica's manifest (module docstring)."""
    out = copy.deepcopy(manifest)
    geometry = result["geometry"]
    out["material"]["d_max_m"] = geometry["d_max_m"]
    out["flume"]["width_m"] = geometry["width_m"]
    if geometry["barrier_type"] == "slit":
        out["barrier"]["n_slits"] = int(geometry["n_slits"])
    if math.isfinite(bulk_density[0]):
        out["material"]["bulk_density_kg_m3"] = bulk_density[0]
        out["material"]["bulk_density_kg_m3_u"] = bulk_density[1]
    out["sensors"] = [{**s, "gain_rel_u": 0.0} for s in manifest.get("sensors", [])
                      if s.get("kind") in EMULATED_KINDS]
    out["logs"] = []
    out.pop("video", None)
    reduce = {k: v for k, v in (manifest.get("reduce") or {}).items()
              if k not in ("velocity_m_s", "velocity_m_s_u", "depth_m", "depth_m_u")}
    if "lowpass_hz" in reduce and not reduce["lowpass_hz"] < 0.5 / result["record_dt_s"]:
        del reduce["lowpass_hz"]  # above the replicate's Nyquist frequency: use the default
    reduce.update(static_window_s=REPLICA_STATIC_WINDOW_S, static_min_delay_s=REPLICA_STATIC_MIN_DELAY_S)
    out["reduce"] = reduce
    out["dem"] = result["config"]
    return out


def replica_run(manifest: dict[str, Any], result: dict[str, Any]) -> Run:
    """The replicate as a :class:`Run` (channels, tracks, video measurements, manifest)."""
    record_dt = result["record_dt_s"]
    arrays = result["arrays"]  # records every record_dt from t = 0 (whole steps: see sampling)
    layout = result["layout"]
    t = arrays["t_s"]
    n_pre = int(round(PRE_TRIGGER_S / record_dt))
    channels: dict[str, dict[str, Any]] = {}

    def channel(values: np.ndarray) -> np.ndarray:
        return np.concatenate((np.full(n_pre, values[0]), values))  # at rest before t = 0

    for band, values in zip(layout["bands"], arrays["barrier_pressure_pa"], strict=True):
        channels[band["name"]] = {
            "values": channel(values), "kind": "barrier_pressure", "sample_rate_hz": 1.0 / record_dt,
            "t0_s": -n_pre * record_dt,
            "meta": {"height_m": band["height_m"], "band_m": [band["z_lo_m"], band["z_hi_m"]], "source": "dem"}}
    for patch, values in zip(layout["basal"], arrays["basal_normal_pa"], strict=True):
        channels[patch["name"]] = {
            "values": channel(values), "kind": "basal_normal", "sample_rate_hz": 1.0 / record_dt,
            "t0_s": -n_pre * record_dt,
            "meta": {"x_m": patch["x_m"], "area_m2": patch["area_m2"], "source": "dem"}}

    m = measure(t, arrays["front_x_m"], arrays["depth_station_m"], arrays["face_height_m"],
                x_barrier=layout["barrier_x_m"], cell_m=layout["height_cell_m"])
    # a flow that never reached the station (or the face) has no h (or v): unknown, not zero
    for name in ("velocity_m_s", "depth_m"):
        if not getattr(m, name) > 0:
            setattr(m, name, math.nan)
    density = approach_bulk_density(t, arrays["depth_station_m"], arrays["bulk_density_station_kg_m3"],
                                    m.depth_m, m.shock_arrival_s)
    flags = list(result["flags"])
    if not math.isfinite(density[0]):  # too thin at the station: the release's packing, grains only
        density = (RELEASE_SOLID_FRACTION * float(manifest["material"]["solid_density_kg_m3"]), 0.0)
        flags.append("dem_density_assumed")
    run = Run.from_arrays(result["run_id"], channels, manifest=replica_manifest(manifest, result, density),
                          flags=list(dict.fromkeys(flags + m.flags)))
    run.tracks = {name: np.asarray(arrays[name], dtype=float) for name in TRACKS}  # the virtual sensors' records
    run.attrs["video"] = {
        "measurements": {k: v for k, v in asdict(m).items() if k != "flags"},
        "source": "dem", "cell_m": layout["height_cell_m"], "x_station_m": layout["depth_station_x_m"],
        "x_barrier_m": layout["barrier_x_m"], "flags": m.flags,
    }
    run.sources["dem"] = Source(name="dem", file="", sha256="", size_bytes=0, mtime_ns=0, format="dem",
                                reader=f"dem (pipeline {result['package_version']})",
                                header={"config": result["config"], "geometry": result["geometry"]})
    return run


def reduce_replicate(manifest: dict[str, Any], result: dict[str, Any]) -> tuple[Run, ReducedRun]:
    """The replica Run and its reduction by :func:`reduce_run` (numerics only)."""
    run = replica_run(manifest, result)
    return run, reduce_run(run, file=f"{result['run_id']} (DEM replicate)")
