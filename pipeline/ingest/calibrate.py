"""Calibration and time alignment of a run's raw logs.

* Engineering value = gain * raw + offset (the manifest's gain/offset, in the manifest's unit;
  for a sensor that names a serial, those of its calibrations.toml entry, filled in when the
  manifest is loaded: :mod:`pipeline.calibrations`, whose record of the entry goes into the
  channel's meta), converted to SI (kPa -> Pa, kN -> N); a ``barrier_force`` load cell becomes a
  pressure, force / area_m2. All three factors are folded into one gain applied by
  :meth:`RawChannel.calibrated`, the only place a gain is applied.
* Time zero: the step of the log's trigger sensor (50 % level crossing, interpolated between
  samples). A log without a trigger is put on the run's time base through the absolute start
  times the files state, when both logs have one; otherwise it keeps its own clock and the run
  is flagged ``log_unsynced``. A start time without a zone (LVM: the writer's local clock) is
  placed in the zone the manifest gives for the log (:class:`~pipeline.manifest.LogClock`);
  two such times without a zone are taken to be of one clock, but one without a zone and one
  with (TDMS: UTC) cannot be compared, and the run fails naming the ``time_zone`` field to set.
  A local time that a daylight-saving change repeats or skips is refused too: which instant it
  means is unknown, and a fixed offset (``"+01:00"``) says it.
* Gaps: a sample that is not a finite number (an empty or ``nan`` cell, a dropped read, an
  overflow to inf) is interpolated linearly from its neighbours when it lies in a run of at most
  ``MAX_GAP_SAMPLES`` such samples and the channel holds at most ``MAX_GAP_FRACTION`` of them;
  the run is flagged ``gaps_interpolated`` and the channel's ``meta["gaps_interpolated"]``
  counts the samples. A longer hole, or more of them, is data lost rather than a glitch:
  interpolating it would invent the signal, so the run fails naming the log and the channel.
  This comes first, so a glitch reaches neither the trigger step nor the baseline.
* Baseline: a robust mean over the pre-trigger window (from the first sample to
  ``BASELINE_GUARD_S`` before the step) is removed from every non-trigger sensor, because the
  zero-load reading of a transducer drifts between tests. Robust (:func:`robust_level`): the
  mean of the samples within ``OUTLIER_SIGMAS`` robust standard deviations of the window's
  median, so an isolated outlier (a spike of 1e6) cannot move it while ordinary noise is
  averaged as by the plain mean; samples left out flag ``baseline_outliers``. The channel's
  ``meta`` keeps the level (``baseline``), the robust noise (``baseline_noise``, SI) and the
  count of samples left out. Without a trigger there is no known quiet window: the baseline is
  kept and the run is flagged ``no_baseline``.
"""
from __future__ import annotations

from collections import Counter
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import PurePosixPath
from typing import Any

import numpy as np

from pipeline.errors import InputError
from pipeline.manifest import LogClock
from pipeline.run import SENSOR_UNITS, STORED_UNIT, Channel, RawLog
from pipeline.trigger import find_trigger_step, interpolate_non_finite

#: gap between the end of the baseline window and the trigger step, s
BASELINE_GUARD_S = 0.005
#: fewest samples a baseline window may hold
MIN_BASELINE_SAMPLES = 10
#: longest run of non-finite samples interpolated: a glitch (an empty cell, a dropped read) is a
#: sample or a few; over more than 5 samples a linear fill could hide a rise the reduction
#: measures (a pressure front rises within a few ms, 5 samples at 1 kHz)
MAX_GAP_SAMPLES = 5
#: largest share of a channel's samples that may be non-finite and interpolated: more is a
#: failing sensor or logger, not a glitch
MAX_GAP_FRACTION = 0.01
#: a baseline sample further than this many robust standard deviations from the window's
#: median is an outlier (Gaussian noise goes that far once in ~1e15 samples)
OUTLIER_SIGMAS = 8.0
#: robust standard deviation = MAD_TO_SIGMA * median absolute deviation (exact for Gaussian noise)
MAD_TO_SIGMA = 1.4826


def gap_runs(bad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Start indices and lengths of the runs of True in a boolean array."""
    edges = np.diff(np.concatenate(([0], bad.view(np.int8), [0])))
    starts = np.flatnonzero(edges == 1)
    return starts, np.flatnonzero(edges == -1) - starts


@dataclass
class RobustLevel:
    """A window's level and noise, robust to isolated outliers (see :func:`robust_level`)."""

    level: float
    noise: float  # robust standard deviation
    outliers: int  # samples left out of the level


def robust_level(values: np.ndarray) -> RobustLevel:
    """The mean of the samples within ``OUTLIER_SIGMAS`` robust standard deviations of the
    median, and the robust standard deviation (``MAD_TO_SIGMA`` times the median absolute
    deviation).

    On a record with no spread at all (a noise-free or coarsely quantised window, MAD = 0) the
    smallest non-zero deviation stands in for the standard deviation, so that one step of
    the last digit is not taken for an outlier while a spike still is.
    """
    median = float(np.median(values))
    deviation = np.abs(values - median)
    noise = MAD_TO_SIGMA * float(np.median(deviation))
    nonzero = deviation[deviation > 0]
    scale = max(noise, float(nonzero.min()) if nonzero.size else 0.0)
    keep = deviation <= OUTLIER_SIGMAS * scale
    return RobustLevel(level=float(np.mean(values[keep])), noise=noise, outliers=int(values.size - keep.sum()))


def sensor_gain(sensor: dict[str, Any]) -> tuple[float, float]:
    """The one (gain, offset) that takes raw values to stored SI values for a sensor."""
    scale = SENSOR_UNITS[sensor["kind"]][sensor["unit"]]
    gain = float(sensor.get("gain", 1.0)) * scale
    offset = float(sensor.get("offset", 0.0)) * scale
    if sensor["kind"] == "barrier_force":  # pressure = force / sensing area
        gain /= sensor["area_m2"]
        offset /= sensor["area_m2"]
    return gain, offset


def calibrate_logs(
    sensors: list[dict[str, Any]],
    logs: dict[str, RawLog],
    manifest_file: str,
    log_files: dict[str, str],
    clocks: Mapping[str, LogClock] | None = None,
) -> tuple[dict[str, Channel], list[str], dict[str, Any]]:
    """Calibrated, aligned channels of a run.

    Parameters
    ----------
    sensors : list of dict
        The manifest's ``[[sensors]]`` entries.
    logs : dict of str to RawLog
        Read logs by manifest log name. Their channels are consumed (overwritten in place).
    manifest_file : str
        The run.toml as named in messages.
    log_files : dict of str to str
        Log name -> file as named in messages.
    clocks : dict of str to LogClock, optional
        Log name -> the zone of its file's local times (:meth:`Manifest.log_clocks`); without
        it no log has a zone.

    Returns
    -------
    channels : dict of str to Channel
    flags : list of str
    alignment : dict
        Per log: ``time_zero_s`` (log time of the run's t = 0) and the rule used.

    Raises
    ------
    InputError
        A sensor's channel is not in its log; a log must be aligned by absolute time and its
        start time has no zone while the other's has one.
    """
    flags: list[str] = []
    by_log: dict[str, list[tuple[int, dict[str, Any]]]] = {}
    for i, sensor in enumerate(sensors):
        by_log.setdefault(sensor["log"], []).append((i, sensor))
        raw = logs[sensor["log"]].channels
        if sensor["channel"] not in raw:
            have = ", ".join(repr(n) for n in list(raw)[:12]) + (", ..." if len(raw) > 12 else "")
            raise InputError(
                manifest_file,
                f"sensors[{i}].channel",
                f"{sensor['channel']!r} is not a channel of {log_files[sensor['log']]} (it has: {have})",
            )

    uses = Counter((s["log"], s["channel"]) for s in sensors)
    channels: dict[str, Channel] = {}
    for name, entries in by_log.items():
        for _, sensor in entries:  # calibrate in place first: no copy of a large log
            raw = logs[name].channels[sensor["channel"]]
            gain, offset = sensor_gain(sensor)
            consume = uses[name, sensor["channel"]] == 1  # a channel two sensors read is copied
            channels[sensor["name"]] = Channel(
                name=sensor["name"],
                kind=sensor["kind"],
                unit=STORED_UNIT[sensor["kind"]],
                values=raw.calibrated(gain, offset, consume=consume),
                dt_s=raw.dt_s,
                t0_s=raw.t0_s,
                time_s=raw.time_s,
                meta=_sensor_meta(sensor, name, gain, offset),
            )
            where = _log_display(manifest_file, log_files[name])
            _check_time_base(channels[sensor["name"]], where, sensor["channel"])
            _interpolate_gaps(channels[sensor["name"]], where, sensor["channel"], flags)

    alignment = {
        name: _trigger_alignment([channels[s["name"]] for _, s in by_log.get(name, [])])
        for name in logs
    }
    _align_untriggered(alignment, logs, flags, _Clocks(clocks or {}, manifest_file, log_files))

    for name, entries in by_log.items():
        zero = alignment[name]["time_zero_s"]
        step_s = alignment[name].get("trigger_step_s")
        for _, sensor in entries:
            channel = channels[sensor["name"]]
            channel.t0_s -= zero
            if channel.time_s is not None:
                channel.time_s = channel.time_s - zero
            if sensor["kind"] != "trigger" and sensor.get("baseline", True):
                _remove_baseline(channel, step_s, zero, flags)
    return channels, flags, alignment


def _trigger_alignment(log_channels: list[Channel]) -> dict[str, Any]:
    """Time zero of one log (in its own clock) from its trigger channel, if it has one."""
    trigger = next((c for c in log_channels if c.kind == "trigger"), None)
    if trigger is None:
        return {"time_zero_s": 0.0, "rule": "none"}
    step = find_trigger_step(trigger.values)
    if step is None:
        return {"time_zero_s": 0.0, "rule": f"trigger {trigger.name!r} shows no step", "no_step": True}
    time_s = step.time_s(trigger.t0_s, trigger.dt_s, trigger.time_s)
    return {
        "time_zero_s": time_s,
        "trigger_step_s": time_s,
        "rule": f"50% crossing of the {'rising' if step.rising else 'falling'} step of trigger {trigger.name!r}",
        "trigger_levels_v": [step.low_v, step.high_v],
    }


@dataclass
class _Clocks:
    """Turns a log's stated start time into an instant, in the zone the manifest gives."""

    clocks: Mapping[str, LogClock]
    manifest_file: str
    log_files: dict[str, str]

    def field(self, name: str) -> str:
        clock = self.clocks.get(name)
        return clock.field if clock else "time_zone"

    def start(self, name: str, log: RawLog) -> datetime | None:
        """The log's start: aware when its file or the manifest gives a zone, else naive."""
        start, clock = log.start_time, self.clocks.get(name)
        if start is None or start.tzinfo is not None or clock is None or clock.zone is None:
            return start  # a zone the file states (TDMS: UTC) wins over the manifest's
        first, second = start.replace(tzinfo=clock.zone, fold=0), start.replace(tzinfo=clock.zone, fold=1)
        if first.utcoffset() != second.utcoffset():
            raise InputError(
                self.manifest_file, clock.field,
                f"{self.log_files.get(name, name)} starts at {start.isoformat()} local time, which "
                f"{'does not exist' if _skipped(first) else 'occurs twice'} in {clock.zone} (a daylight-saving "
                f"change); give the zone as a fixed offset from UTC (e.g. '+01:00')",
            )
        return first

    def offset_s(self, name: str, start: datetime, ref: str, ref_start: datetime) -> float:
        """Seconds from ``ref``'s start to ``name``'s; both must have a zone, or neither."""
        if (start.tzinfo is None) != (ref_start.tzinfo is None):
            naive, aware = (name, ref) if start.tzinfo is None else (ref, name)
            naive_start = start if naive == name else ref_start
            raise InputError(
                self.manifest_file, self.field(naive),
                f"log {naive!r} ({self.log_files.get(naive, naive)}) states its start "
                f"{naive_start.isoformat()} in local time without a zone, log {aware!r} states its "
                f"own with one; set {self.field(naive)} (an IANA name such as 'Europe/Zurich', or "
                f"an offset such as '+01:00'; or time_zone for every log) to align the two",
            )
        return (start - ref_start).total_seconds()


def _skipped(moment: datetime) -> bool:
    """Whether an aware local time lies in the hour a daylight-saving change skips."""
    return moment.astimezone(UTC).astimezone(moment.tzinfo).replace(tzinfo=None) != moment.replace(tzinfo=None)


def _align_untriggered(
    alignment: dict[str, dict[str, Any]], logs: dict[str, RawLog], flags: list[str], clocks: _Clocks
) -> None:
    """Put logs without a trigger step on the time base of one with a step, via absolute times."""
    triggered = [n for n, a in alignment.items() if "trigger_step_s" in a]
    if any(a.get("no_step") for a in alignment.values()):
        flags.append("trigger_no_step")
    if not triggered:
        if len(logs) and "no_trigger" not in flags:
            flags.append("no_trigger")
        return
    ref = triggered[0]
    for name, entry in alignment.items():
        if "trigger_step_s" in entry:
            continue
        ref_start, start = clocks.start(ref, logs[ref]), clocks.start(name, logs[name])
        if ref_start is not None and start is not None:
            offset_s = clocks.offset_s(name, start, ref, ref_start)
            entry["time_zero_s"] = alignment[ref]["time_zero_s"] - offset_s
            entry["rule"] = f"absolute start time relative to log {ref!r}"
        elif "log_unsynced" not in flags:
            flags.append("log_unsynced")


def _log_display(manifest_file: str, log_file: str) -> str:
    """A log as messages name it: beside its run.toml (``R1/daq.csv``)."""
    parent = PurePosixPath(manifest_file).parent
    return str(parent / log_file) if str(parent) != "." else log_file


def _check_time_base(channel: Channel, where: str, field: str) -> None:
    """Refuse a time base with a non-finite start (readers check theirs; this keeps calibration's
    arithmetic from ever meeting one)."""
    first = channel.t0_s if channel.time_s is None else (channel.time_s[0] if len(channel.time_s) else 0.0)
    if not np.isfinite(first):
        raise InputError(where, field, f"the first sample's time is {first!r}, not a finite number")


def _interpolate_gaps(channel: Channel, where: str, field: str, flags: list[str]) -> None:
    """Interpolate short runs of non-finite samples in place, or refuse the channel (module
    docstring: the rule)."""
    bad = ~np.isfinite(channel.values)
    if not bad.any():
        return
    n, n_bad = len(bad), int(bad.sum())
    starts, lengths = gap_runs(bad)
    longest = int(np.argmax(lengths))
    if lengths[longest] > MAX_GAP_SAMPLES:
        t = float(channel.times(n)[starts[longest]])
        raise InputError(
            where, field,
            f"{int(lengths[longest])} samples in a row are not finite numbers (sample {int(starts[longest])}, "
            f"log time {t:.6g} s); at most {MAX_GAP_SAMPLES} in a row are interpolated, a longer hole is data lost",
        )
    if n_bad > MAX_GAP_FRACTION * n:
        raise InputError(
            where, field,
            f"{n_bad} of {n} samples ({100 * n_bad / n:.2g} %) are not finite numbers; at most "
            f"{100 * MAX_GAP_FRACTION:g} % are interpolated",
        )
    channel.values[:] = interpolate_non_finite(channel.values, channel.time_s)
    channel.meta["gaps_interpolated"] = n_bad
    if "gaps_interpolated" not in flags:
        flags.append("gaps_interpolated")


def _remove_baseline(channel: Channel, step_s: float | None, zero: float, flags: list[str]) -> None:
    if step_s is None:
        if "no_baseline" not in flags:
            flags.append("no_baseline")
        return
    end = step_s - zero - BASELINE_GUARD_S
    if channel.time_s is None:  # uniform: the window is a leading slice, no time array needed
        n = int(np.clip(np.ceil((end - channel.t0_s) / channel.dt_s), 0, len(channel.values)))
    else:
        n = int(np.searchsorted(channel.time_s, end))
    if n < MIN_BASELINE_SAMPLES:
        if "short_baseline" not in flags:
            flags.append("short_baseline")
        return
    robust = robust_level(channel.values[:n])
    baseline = robust.level
    channel.values -= baseline
    channel.meta["baseline"] = baseline
    channel.meta["baseline_noise"] = robust.noise
    if robust.outliers:
        channel.meta["baseline_outliers"] = robust.outliers
        if "baseline_outliers" not in flags:
            flags.append("baseline_outliers")
    channel.meta["baseline_window_s"] = [float(channel.t0_s if channel.time_s is None else channel.time_s[0]), float(end)]


def _sensor_meta(sensor: dict[str, Any], log_name: str, gain: float, offset: float) -> dict[str, Any]:
    meta = {k: v for k, v in sensor.items() if k not in ("name", "kind", "log", "channel", "unit")}
    meta.update(
        log=log_name,
        source_channel=sensor["channel"],
        manifest_unit=sensor["unit"],
        gain_si=gain,
        offset_si=offset,
    )
    if sensor["kind"] == "barrier_force":
        meta["derived"] = "pressure = force / area_m2"
    return meta
