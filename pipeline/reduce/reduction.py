"""One run -> its reduced values: the numerics of :mod:`signal`, :mod:`impact`, :mod:`flow` and
:mod:`uncertainty` put together. Takes a :class:`pipeline.run.Run` already in memory and
returns a :class:`ReducedRun`; it opens no file (the stage and :mod:`results` do the I/O).

Options (``[reduce]`` table of run.toml, README, input contract; every one optional, and every one
used is recorded in the output): ``velocity_m_s``, ``depth_m`` (overrides, with optional
``velocity_m_s_u``, ``depth_m_u``), ``lowpass_hz`` (barrier sensors), and the window rules
``frontal_window_s``, ``static_window_s``, ``static_min_delay_s`` (defaults in
:mod:`pipeline.reduce.impact`). Basal sensors are filtered at the default cutoff of their rate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.physics import froude_number
from pipeline.reduce import impact, signal
from pipeline.reduce import uncertainty as unc
from pipeline.reduce.flow import FlowQuantities, flow_quantities
from pipeline.run import Channel, Run

BARRIER_KINDS = ("barrier_pressure", "barrier_force")
#: Two basal sensors closer than this along the bed form a pore-pressure/normal-stress pair, m.
BASAL_PAIR_TOLERANCE_M = 0.005
#: Options of the ``[reduce]`` table this stage reads, with their defaults (None: none).
OPTION_DEFAULTS: dict[str, Any] = {
    "velocity_m_s": None,
    "velocity_m_s_u": None,
    "depth_m": None,
    "depth_m_u": None,
    "lowpass_hz": None,
    "frontal_window_s": impact.FRONTAL_WINDOW_S,
    "static_window_s": impact.STATIC_WINDOW_S,
    "static_min_delay_s": impact.STATIC_MIN_DELAY_S,
}
NAN = float("nan")


@dataclass
class BarrierSensor:
    """A barrier sensor after conditioning, with what the profile and uncertainty need."""

    name: str
    kind: str
    height_m: float
    gain_rel_u: float
    record: signal.Conditioned


@dataclass
class ReducedRun:
    """Reduced values of one run.

    Attributes
    ----------
    values : dict
        Column name -> number or text (results.csv names, SI units in the names).
    flags : list of str
        Short codes: the run's ingest flags, then the reduction's.
    details : dict
        JSON-able: per-sensor cutoffs, noise, thresholds, NaN counts, the rules used.
    options : dict
        The ``[reduce]`` options in effect (defaults filled in).
    datasets : dict of str to ndarray
        Series for the ``/reduced`` group (paths relative to it).
    """

    run_id: str
    values: dict[str, Any] = field(default_factory=dict)
    flags: list[str] = field(default_factory=list)
    details: dict[str, Any] = field(default_factory=dict)
    options: dict[str, Any] = field(default_factory=dict)
    datasets: dict[str, np.ndarray] = field(default_factory=dict)

    def flag(self, code: str) -> None:
        if code not in self.flags:
            self.flags.append(code)


def reduce_options(manifest: dict[str, Any]) -> dict[str, Any]:
    """The ``[reduce]`` options of a run with defaults filled in (the fingerprint's part)."""
    given = manifest.get("reduce", {}) or {}
    options = {key: given.get(key, default) for key, default in OPTION_DEFAULTS.items()}
    unknown = sorted(set(given) - set(OPTION_DEFAULTS))
    if unknown:
        options["unknown"] = {key: given[key] for key in unknown}
    return options


def _positive_option(options: dict[str, Any], key: str, file: str) -> float:
    value = options[key]
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = NAN
    if not (math.isfinite(number) and number > 0):
        raise InputError(file, f"reduce.{key}", f"must be a number > 0, got {value!r}")
    return number


def _gain_rel_u(manifest: dict[str, Any], name: str) -> float:
    for entry in manifest.get("sensors", []) or []:
        if entry.get("name") == name:
            value = entry.get("gain_rel_u", unc.DEFAULT_GAIN_REL_U)
            try:
                value = float(value)
            except (TypeError, ValueError):
                return unc.DEFAULT_GAIN_REL_U
            return value if math.isfinite(value) and value >= 0 else unc.DEFAULT_GAIN_REL_U
    return unc.DEFAULT_GAIN_REL_U


def _condition(channel: Channel, cutoff_hz: float | None, file: str, field_name: str) -> signal.Conditioned:
    rate = channel.sample_rate_hz
    if cutoff_hz is not None and rate is not None and not cutoff_hz < 0.5 * rate:
        raise InputError(file, field_name, f"{cutoff_hz:g} Hz is not below the Nyquist frequency "
                         f"{0.5 * rate:g} Hz of sensor {channel.name!r}")
    return signal.condition(channel.t, channel.values, rate, cutoff_hz)


def reduce_run(run: Run, *, file: str | None = None) -> ReducedRun:
    """Reduce one run (module docstring; rules in :mod:`pipeline.reduce.impact` and
    :mod:`pipeline.reduce.flow`).

    Parameters
    ----------
    run : Run
        As read back from ``OUT/runs/<run_id>.h5`` (channels, manifest, video attrs, tracks).
    file : str, optional
        How to name the run in messages (default ``<run_id>/run.toml``).

    Returns
    -------
    ReducedRun

    Raises
    ------
    InputError
        A value that makes the run's reduction meaningless (v = 0, h = 0, a cutoff above the
        Nyquist frequency, a non-positive window), naming the field.
    """
    file = file or f"{run.run_id}/run.toml"
    out = ReducedRun(run.run_id)
    for code in run.flags:
        out.flag(code)
    options = reduce_options(run.manifest)
    out.options = options
    for key in ("frontal_window_s", "static_window_s", "static_min_delay_s"):
        options[key] = _positive_option(options, key, file)
    cutoff = None if options["lowpass_hz"] is None else _positive_option(options, "lowpass_hz", file)

    video = run.attrs.get("video") if isinstance(run.attrs.get("video"), dict) else None
    flow = flow_quantities(run.manifest, video, file=file)
    for code in flow.flags:
        if "no_video" not in out.flags:
            out.flag(code)

    values = out.values
    values.update(
        run_id=run.run_id, barrier_type=flow.barrier_type, inclination_deg=flow.inclination_deg,
        solid_fraction=flow.solid_fraction, B=flow.open_fraction, b_over_dmax=flow.b_over_dmax,
        density_kg_m3=flow.density.value, density_kg_m3_u=flow.density.u,
        velocity_m_s=flow.velocity.value, velocity_m_s_u=flow.velocity.u,
        depth_m=flow.depth.value, depth_m_u=flow.depth.u,
        runup_m=flow.runup.value, runup_m_u=flow.runup.u,
        shock_depth_m=flow.shock_depth.value, shock_depth_m_u=flow.shock_depth.u,
        velocity_source=flow.velocity.source, depth_source=flow.depth.source,
        density_source=flow.density.source, impact_time_video_s=flow.impact_time_s,
    )
    _froude_and_ratios(values, flow)

    sensors = _barrier_sensors(run, out, cutoff, file)
    _impact(run, out, sensors, flow, options)
    _pore_pressure(run, out, file)
    _coefficients(values, flow)
    return out


def _froude_and_ratios(values: dict[str, Any], flow: FlowQuantities) -> None:
    v, h = flow.velocity, flow.depth
    fr = froude_number(v.value, h.value, flow.inclination_deg)
    values["froude"] = fr
    values["froude_u"] = unc.froude_u(fr, v.value, v.u, h.value, h.u) if math.isfinite(fr) else NAN
    for name, num in (("runup_ratio", flow.runup), ("shock_depth_ratio", flow.shock_depth)):
        if num.known and h.known:
            values[name], values[f"{name}_u"] = unc.ratio(num.value, num.u, h.value, h.u)
        else:
            values[name], values[f"{name}_u"] = NAN, NAN


def _barrier_sensors(run: Run, out: ReducedRun, cutoff: float | None, file: str) -> list[BarrierSensor]:
    """Barrier sensors usable for the profile, conditioned, sorted by height (lowest first)."""
    height_limit = float(run.manifest.get("barrier", {}).get("height_m", math.inf) or math.inf)
    sensors: list[BarrierSensor] = []
    for code in ("nan_samples", "spikes_removed"):
        out.details.setdefault(code, {})
    for channel in (c for c in run.channels.values() if c.kind in BARRIER_KINDS):
        height = channel.meta.get("height_m")
        if height is None or not math.isfinite(float(height)):
            out.flag("sensor_without_height")
            continue
        if float(height) >= height_limit:
            out.flag("sensor_above_barrier")
            continue
        try:
            record = _condition(channel, cutoff, file, "reduce.lowpass_hz")
        except ValueError as exc:  # too few finite samples
            out.flag("sensor_unusable")
            out.details.setdefault("unusable_sensors", {})[channel.name] = str(exc)
            continue
        _count_repairs(out, channel.name, record)
        if not record.filtered_ok:
            out.flag("irregular_sampling")
        if any(abs(s.height_m - float(height)) < 1e-9 for s in sensors):
            out.flag("duplicate_sensor_height")
            continue
        sensors.append(BarrierSensor(channel.name, channel.kind, float(height),
                                     _gain_rel_u(run.manifest, channel.name), record))
    sensors.sort(key=lambda s: s.height_m)
    out.details["barrier_sensors"] = {
        s.name: {"kind": s.kind, "height_m": s.height_m, "cutoff_hz": s.record.cutoff_hz,
                 "noise_pa": s.record.noise, "noise_raw_pa": s.record.noise_raw, "gain_rel_u": s.gain_rel_u}
        for s in sensors
    }
    return sensors


def _count_repairs(out: ReducedRun, name: str, record: signal.Conditioned) -> None:
    """Flag and count a record's filled NaN samples and replaced isolated spikes (details
    ``nan_samples`` and ``spikes_removed``: sensor -> count)."""
    for code, count in (("nan_samples", record.nan_samples), ("spikes_removed", record.spike_samples)):
        if count:
            out.details.setdefault(code, {})[name] = count
            out.flag(code)


def _face_height_on(t: np.ndarray, tracks: dict[str, np.ndarray]) -> np.ndarray | None:
    """The video face height eta(t) interpolated onto sensor times (NaN outside the video)."""
    t_video, eta = tracks.get("t_s"), tracks.get("face_height_m")
    if t_video is None or eta is None:
        return None
    ok = np.isfinite(t_video) & np.isfinite(eta)
    if ok.sum() < 2:
        return None
    return np.interp(t, t_video[ok], eta[ok], left=np.nan, right=np.nan)


@dataclass
class _FaceRecords:
    """Every barrier sensor on the lowest one's time base, with what the load rules need."""

    t: np.ndarray
    pressures: np.ndarray  # (sensors, samples), Pa
    nan_masks: np.ndarray  # (sensors, samples): the sample was filled in, not measured
    z: np.ndarray  # sensor heights, m
    noise: np.ndarray  # noise standard deviations, Pa
    gains: np.ndarray  # relative gain uncertainties
    eta: np.ndarray | None  # the video's material height at the face, m
    thresholds: np.ndarray  # load thresholds, Pa

    @classmethod
    def of(cls, run: Run, sensors: list[BarrierSensor]) -> _FaceRecords:
        lowest = sensors[0]
        t = lowest.record.t
        pressures = np.vstack([
            s.record.filtered if s is lowest else np.interp(t, s.record.t, s.record.filtered, left=np.nan, right=np.nan)
            for s in sensors
        ])
        nan_masks = np.vstack([
            s.record.nan_mask if s is lowest else np.interp(t, s.record.t, s.record.nan_mask.astype(float), left=0.0, right=0.0) > 0
            for s in sensors
        ])
        noise = np.array([s.record.noise for s in sensors])
        return cls(t, pressures, nan_masks, np.array([s.height_m for s in sensors]), noise,
                   np.array([s.gain_rel_u for s in sensors]), _face_height_on(t, run.tracks),
                   impact.load_thresholds(noise, pressures))


def _impact(run: Run, out: ReducedRun, sensors: list[BarrierSensor], flow: FlowQuantities,
            options: dict[str, Any]) -> None:
    """The impact quantities: arrival and P_peak on the lowest sensor, F'(t) and F'_peak from
    the profile of all barrier sensors, and the static load after the impact."""
    values = out.values
    for key in ("p_peak_pa", "p_peak_pa_u", "p_peak_raw_pa", "p_peak_time_s", "arrival_time_s",
                "f_peak_n_per_m", "f_peak_n_per_m_u", "f_peak_time_s", "static_f_n_per_m",
                "static_f_n_per_m_u", "lowpass_hz"):
        values[key] = NAN
    values["p_peak_sensor"] = ""
    values["n_barrier_sensors"] = len(sensors)
    if not sensors:
        out.flag("no_barrier_sensor")
        return
    t_arr = _arrival_and_peak(out, sensors, options)
    if not math.isfinite(t_arr):
        return
    face = _FaceRecords.of(run, sensors)
    _force_peak(out, sensors, face, flow, t_arr)
    _static_force(out, face, flow, sensors[0].record.cutoff_hz, t_arr, options)


def _arrival_and_peak(out: ReducedRun, sensors: list[BarrierSensor], options: dict[str, Any]) -> float:
    """Arrival, P_peak and saturation on the lowest barrier sensor; returns the arrival time
    (NaN, flagged, when no impact is found)."""
    values = out.values
    lowest = sensors[0]
    rec = lowest.record
    t = rec.t
    values["p_peak_sensor"] = lowest.name
    values["lowpass_hz"] = rec.cutoff_hz
    t_arr, _, arrival_threshold = impact.arrival_time(t, rec.filtered, rec.noise)
    values["arrival_time_s"] = t_arr
    out.details["arrival_threshold_pa"] = arrival_threshold
    out.datasets["time_s"] = t
    out.datasets["lowest_sensor_filtered_pa"] = rec.filtered
    if not math.isfinite(t_arr):
        out.flag("no_impact_detected")
        return t_arr

    peak = impact.frontal_peak(t, rec.filtered, rec.raw, t_arr, options["frontal_window_s"])
    for code in peak.flags:
        out.flag(code)
    values["p_peak_pa"], values["p_peak_time_s"], values["p_peak_raw_pa"] = peak.value, peak.time, peak.raw_value
    values["p_peak_pa_u"] = unc.peak_pressure_u(peak.value, rec.noise, lowest.gain_rel_u)
    out.details["frontal_window_s"] = list(peak.window)
    out.details["later_max_pa"] = peak.later_max
    near_peak = (t >= peak.window[0]) & (t <= peak.window[1])
    if rec.nan_mask[near_peak].any():
        out.flag("nan_at_peak")

    saturated = [s.name for s in sensors
                 if impact.flat_top(s.record.raw[s.record.t >= 0.0], impact.saturation_samples(s.record.t))]
    if saturated or "sensor_saturated" in peak.flags:
        out.flag("sensor_saturated")
        out.details["saturated_sensors"] = sorted(set(saturated) | ({lowest.name} if "sensor_saturated" in peak.flags else set()))
    return t_arr


def _force_peak(out: ReducedRun, sensors: list[BarrierSensor], face: _FaceRecords, flow: FlowQuantities,
                t_arr: float) -> None:
    """F'(t) from the pressure profile and its peak F'_peak with its uncertainty."""
    values = out.values
    force, rule = impact.force_per_width(face.z, face.pressures, face.thresholds, flow.barrier_height_m, face.eta)
    out.details["load_thresholds_pa"] = dict(zip([s.name for s in sensors], face.thresholds.tolist(), strict=True))
    out.datasets["force_per_width_n_per_m"] = force
    out.datasets["profile_rule"] = rule
    fpk = impact.force_peak(face.t, force, rule, t_arr)
    out.details["f_peak_profile_rule"] = impact.RULE_NAMES.get(fpk.rule, "")
    if fpk.index < 0:
        out.flag("profile_single_sensor" if len(sensors) == 1 else "no_force")
    else:
        if len(sensors) == 1 or fpk.rule in (impact.RULE_SINGLE_VIDEO, impact.RULE_SINGLE_ASSUMED):
            out.flag("profile_single_sensor")
        if fpk.rule == impact.RULE_TOP_ASSUMED:
            out.flag("profile_top_assumed")
        if face.nan_masks[:, max(fpk.index - 2, 0): fpk.index + 3].any():
            out.flag("nan_at_peak")
        at = face.pressures[:, fpk.index]
        eta_at = NAN if face.eta is None else float(face.eta[fpk.index])
        weights = impact.force_gradient(face.z, at, face.thresholds, flow.barrier_height_m, eta_at)
        values["f_peak_n_per_m"], values["f_peak_time_s"] = fpk.value, fpk.time
        values["f_peak_n_per_m_u"] = unc.force_u(weights, at, face.noise, face.gains)
        out.details["f_peak_weights_m"] = dict(zip([s.name for s in sensors], weights.tolist(), strict=True))
    if len(sensors) == 1:  # F' rests on an assumed profile shape, whatever the face height
        out.flag("profile_single_sensor")


def _static_force(out: ReducedRun, face: _FaceRecords, flow: FlowQuantities, cutoff_hz: float, t_arr: float,
                  options: dict[str, Any]) -> None:
    """The static F' of the deposit after the impact, with noise and calibration uncertainty."""
    t, eta = face.t, face.eta
    static = impact.static_load(t, face.z, face.pressures, face.noise, t_arr, flow.barrier_height_m, cutoff_hz,
                                eta, options["static_window_s"], options["static_min_delay_s"])
    for code in static.flags:
        out.flag(code)
    out.details["static_window_s"] = list(static.window)
    out.details["static_drift_rel"] = static.drift_rel
    if math.isfinite(static.value):
        eta_mean = NAN
        if eta is not None:
            inside = (t >= static.window[0]) & (t <= static.window[1]) & np.isfinite(eta)
            eta_mean = float(eta[inside].mean()) if inside.any() else NAN
        weights = impact.force_gradient(face.z, static.pressures, static.thresholds, flow.barrier_height_m, eta_mean)
        u_noise = unc.force_u(weights, static.pressures, face.noise, np.zeros_like(face.gains)) / math.sqrt(
            static.independent)
        u_cal = unc.force_u(weights, static.pressures, np.zeros_like(face.noise), face.gains)
        out.values["static_f_n_per_m"], out.values["static_f_n_per_m_u"] = static.value, math.hypot(u_noise, u_cal)


def _pore_pressure(run: Run, out: ReducedRun, file: str) -> None:
    """u/sigma for every pore-pressure sensor with a basal-normal sensor at the same x."""
    values = out.values
    values.update(pore_pressure_ratio=NAN, pore_pressure_ratio_u=NAN, pore_pressure_ratio_time_s=NAN)
    normals = run.channels_of_kind("basal_normal")
    pairs = out.details.setdefault("pore_pressure_ratio", {})
    first = True
    for pore in run.channels_of_kind("pore_pressure"):
        x = pore.meta.get("x_m")
        partner = next((n for n in normals if x is not None and n.meta.get("x_m") is not None
                        and abs(float(n.meta["x_m"]) - float(x)) <= BASAL_PAIR_TOLERANCE_M), None)
        if partner is None:
            continue
        try:
            sig = _condition(partner, None, file, "")
            por = _condition(pore, None, file, "")
        except (ValueError, InputError):
            out.flag("sensor_unusable")
            continue
        for name, rec in ((partner.name, sig), (pore.name, por)):
            _count_repairs(out, name, rec)
        ratio = impact.pore_pressure_ratio(sig.t, sig.filtered, sig.noise, por.t, por.filtered)
        u_sigma = math.hypot(sig.noise, _gain_rel_u(run.manifest, partner.name) * ratio.sigma_peak)
        u_pore = math.hypot(por.noise, _gain_rel_u(run.manifest, pore.name) * ratio.u_at_peak)
        u_ratio = abs(ratio.value) * unc.relative_quadrature((ratio.sigma_peak, u_sigma, 1), (ratio.u_at_peak, u_pore, 1)) \
            if math.isfinite(ratio.value) and ratio.u_at_peak != 0 else NAN
        pairs[pore.name] = {"normal_sensor": partner.name, "x_m": float(x), "ratio_at_peak_normal": ratio.value,
                            "ratio_u": u_ratio, "time_s": ratio.time, "sigma_peak_pa": ratio.sigma_peak}
        out.datasets[f"pore_pressure_ratio/{pore.name}/time_s"] = ratio.t
        out.datasets[f"pore_pressure_ratio/{pore.name}/ratio"] = ratio.ratio
        if first:
            values.update(pore_pressure_ratio=ratio.value, pore_pressure_ratio_u=u_ratio,
                          pore_pressure_ratio_time_s=ratio.time)
            first = False


def _coefficients(values: dict[str, Any], flow: FlowQuantities) -> None:
    """alpha1 = P_peak/(rho v^2), alpha2 = F'_peak/(rho v^2 h) (README, Reduction)."""
    rho, v, h = flow.density, flow.velocity, flow.depth
    values["alpha1"] = values["alpha1_u"] = values["alpha2"] = values["alpha2_u"] = NAN
    if not (rho.known and v.known and rho.value > 0):
        return
    if math.isfinite(values["p_peak_pa"]):
        values["alpha1"], values["alpha1_u"] = unc.alpha1(values["p_peak_pa"], values["p_peak_pa_u"], rho.value, rho.u, v.value, v.u)
    if math.isfinite(values["f_peak_n_per_m"]) and h.known:
        values["alpha2"], values["alpha2_u"] = unc.alpha2(values["f_peak_n_per_m"], values["f_peak_n_per_m_u"],
                                                          rho.value, rho.u, v.value, v.u, h.value, h.u)
