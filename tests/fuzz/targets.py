"""Fuzz targets and the invariants a successful read must meet.

A target is a function ``target(data, workdir, options) -> result``: it writes ``data`` (the
bytes of one input) under ``workdir``, reads it the way the pipeline does, and returns what
was read. It may raise :class:`~pipeline.errors.InputError` (a clean refusal) or
:class:`Invalid` (a read that breaks an invariant: a silent misread). Anything else it raises
is a crash. ``options`` come from the seed (a delimited log's manifest options, for example).

Adding a target: write the function, decorate it with ``@target("name")`` and give it seeds in
:mod:`fuzz.seeds`; the harness, the default test and the benchmark then fuzz it. A target for
the manifest loader would write ``data`` as ``run.toml`` in a run folder and call the loader.
"""
from __future__ import annotations

import json
import math
from collections.abc import Callable
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.ingest import delimited, lvm, tdms
from pipeline.ingest.log_spec import MAX_TIME_S, MIN_SAMPLE_INTERVAL_S, LogSpec
from pipeline.run import RawLog

TargetFn = Callable[[bytes, Path, dict], Any]
#: name -> target function; the harness fuzzes every entry.
TARGETS: dict[str, TargetFn] = {}

#: Frames a video target decodes at most (a mutated container may claim millions).
MAX_FRAMES = 64


class Invalid(Exception):
    """A read that returned, but breaks an invariant of its result."""


def target(name: str) -> Callable[[TargetFn], TargetFn]:
    def register(fn: TargetFn) -> TargetFn:
        TARGETS[name] = fn
        return fn
    return register


# --- the DAQ log readers ---------------------------------------------------------------------

def _read_log(module, fmt: str, data: bytes, workdir: Path, options: dict) -> RawLog:
    path = workdir / f"log{options.get('suffix', module.SUFFIXES[0])}"
    path.write_bytes(data)
    spec = LogSpec(file=path.name, **options.get("spec", {}))
    log = module.read(path, spec)
    check_raw_log(log, fmt, equal_lengths=fmt != "tdms")
    return log


@target("tdms")
def read_tdms(data: bytes, workdir: Path, options: dict) -> RawLog:
    return _read_log(tdms, "tdms", data, workdir, options)


@target("lvm")
def read_lvm(data: bytes, workdir: Path, options: dict) -> RawLog:
    return _read_log(lvm, "lvm", data, workdir, options)


@target("delimited")
def read_delimited(data: bytes, workdir: Path, options: dict) -> RawLog:
    return _read_log(delimited, "delimited", data, workdir, options)


def check_raw_log(log: RawLog, fmt: str, *, equal_lengths: bool) -> None:
    """The invariants of a RawLog a reader returns (raise :class:`Invalid`):

    - a RawLog of the reader's format, with at least one channel, each keyed by its name;
    - every channel: 1-D float64 values, at least one sample; exactly one of ``dt_s`` and
      ``time_s``; ``dt_s`` finite and at least ``MIN_SAMPLE_INTERVAL_S``; every sample time
      finite, within ``MAX_TIME_S``, strictly increasing (``time_s`` as long as the values);
    - text formats (one table): every channel as long as the others;
    - header and channel properties JSON-serialisable; flags strings; ``start_time`` None or a
      datetime; ``n_segments`` at least 1.
    """
    if not isinstance(log, RawLog) or log.format != fmt:
        raise Invalid(f"not a RawLog of format {fmt!r}: {log!r:.200}")
    if not log.channels:
        raise Invalid("a log without channels was returned instead of an error")
    lengths = set()
    for name, channel in log.channels.items():
        where = f"channel {name!r}"
        if channel.name != name:
            raise Invalid(f"{where} is keyed under another name ({channel.name!r})")
        values = channel.values
        if not (isinstance(values, np.ndarray) and values.dtype == np.float64
                and values.ndim == 1 and values.size > 0):
            raise Invalid(f"{where}: values {type(values).__name__} "
                          f"{getattr(values, 'dtype', '')} {getattr(values, 'shape', '')}")
        lengths.add(values.size)
        _check_times(channel, where)
        _check_json(channel.properties, f"{where} properties")
    if equal_lengths and len(lengths) > 1:
        raise Invalid(f"channels of one table differ in length: {sorted(lengths)}")
    _check_json(log.header, "header")
    if not all(isinstance(flag, str) for flag in log.flags):
        raise Invalid(f"flags {log.flags!r}")
    if log.start_time is not None and not isinstance(log.start_time, datetime):
        raise Invalid(f"start_time {log.start_time!r}")
    if not (isinstance(log.n_segments, int) and log.n_segments >= 1):
        raise Invalid(f"n_segments {log.n_segments!r}")


def _check_times(channel, where: str) -> None:
    n = channel.values.size
    if (channel.dt_s is None) == (channel.time_s is None):
        raise Invalid(f"{where}: needs exactly one of dt_s and time_s")
    if channel.dt_s is not None:
        dt, t0 = channel.dt_s, channel.t0_s
        if not (isinstance(dt, float) and math.isfinite(dt) and dt >= MIN_SAMPLE_INTERVAL_S):
            raise Invalid(f"{where}: dt_s {dt!r}")
        ends = (t0, t0 + dt * (n - 1))
        if not all(math.isfinite(t) and abs(t) <= MAX_TIME_S for t in ends):
            raise Invalid(f"{where}: time axis {ends}")
        return
    t = channel.time_s
    if not (isinstance(t, np.ndarray) and t.shape == (n,)):
        raise Invalid(f"{where}: time_s of shape {getattr(t, 'shape', None)} for {n} samples")
    if not (np.isfinite(t).all() and np.abs(t).max() <= MAX_TIME_S):
        raise Invalid(f"{where}: time_s not finite or beyond {MAX_TIME_S:g} s")
    if n > 1 and not (np.diff(t) > 0).all():
        raise Invalid(f"{where}: time_s not strictly increasing")


def _check_json(value: Any, what: str) -> None:
    try:
        json.dumps(value)
    except (TypeError, ValueError) as exc:
        raise Invalid(f"{what} not JSON-serialisable: {exc}") from None


def fingerprint(result: Any) -> Any:
    """What two reads must share to be the same read: for a log, per channel its length, the
    bytes of its values and its time base; for frames, their indices, shapes and sums."""
    if isinstance(result, RawLog):
        return sorted(
            (name, c.values.size, c.values.tobytes(), c.dt_s, c.t0_s,
             None if c.time_s is None else c.time_s.tobytes())
            for name, c in result.channels.items())
    return result


# --- frame sources ---------------------------------------------------------------------------

def _stream(source) -> list:
    """Decode up to MAX_FRAMES frames and check them: shape and depth as opened, indices
    strictly increasing and non-negative."""
    from pipeline.video.frames import FrameSource

    if not isinstance(source, FrameSource) or len(source) < 1:
        raise Invalid(f"not a non-empty FrameSource: {source!r:.200}")
    if source.bit_depth not in (8, 16) or len(source.shape) != 2 or min(source.shape) < 1:
        raise Invalid(f"bit depth {source.bit_depth}, shape {source.shape}")
    dtype = np.uint16 if source.bit_depth == 16 else np.uint8
    seen, last = [], -1
    for index, frame in source.frames():
        if frame.shape != source.shape or frame.dtype != dtype:
            raise Invalid(f"frame {index}: {frame.shape} {frame.dtype}, the source opened as "
                          f"{source.shape} {np.dtype(dtype)}")
        if index <= last:
            raise Invalid(f"frame index {index} after {last}")
        last = index
        seen.append((index, int(frame.astype(np.int64).sum())))
        if len(seen) >= MAX_FRAMES:
            break
    if not seen:
        raise Invalid("the source opened but streams no frame")
    return seen


@target("video")
def read_video(data: bytes, workdir: Path, options: dict) -> list:
    from pipeline.video.frames import open_frames

    path = workdir / f"side{options.get('suffix', '.avi')}"
    path.write_bytes(data)
    return _stream(open_frames(path, file=path.name))


@target("frames")
def read_frames(data: bytes, workdir: Path, options: dict) -> list:
    """``data`` is one frame file, written as frame ``options["position"]`` of a folder whose
    other frames are the seed's unmutated ``options["others"]`` (name -> bytes)."""
    from pipeline.video.frames import open_frames

    folder = workdir / "frames"
    folder.mkdir()
    for name, other in options["others"].items():
        (folder / name).write_bytes(other)
    (folder / options["name"]).write_bytes(data)
    return _stream(open_frames(folder, file="frames"))


# --- beyond the readers ----------------------------------------------------------------------

#: Targets run only when asked for (the benchmark's ``--calibrate``): they fuzz code after the
#: readers, so a failure there is a finding for that code, not for the readers.
EXTRA_TARGETS: dict[str, TargetFn] = {}


def _calibrated(reader: TargetFn) -> TargetFn:
    """The log as the reader returns it, then calibrated and aligned as ingest does: every
    channel a pressure sensor (gain 2, offset 1), the last one the trigger."""
    def calibrate(data: bytes, workdir: Path, options: dict):
        from pipeline.ingest.calibrate import calibrate_logs

        log = reader(data, workdir, options)
        names = list(log.channels)
        sensors = [{"name": f"S{k}", "kind": "barrier_pressure", "log": "log", "channel": name,
                    "gain": 2.0, "offset": 1.0, "unit": "Pa", "height_m": 0.01}
                   for k, name in enumerate(names[:-1])]
        sensors.append({"name": "TRIG", "kind": "trigger", "log": "log", "channel": names[-1],
                        "gain": 1.0, "offset": 0.0, "unit": "V"})
        channels, flags, alignment = calibrate_logs(sensors, {"log": log}, "run.toml",
                                                    {"log": log.path.name})
        for name, channel in channels.items():
            if not np.isfinite(channel.t).all():
                raise Invalid(f"calibrated channel {name!r} has non-finite times")
        return sorted(channels)
    return calibrate


for _name in ("tdms", "lvm", "delimited"):
    EXTRA_TARGETS[f"{_name}+calibrate"] = _calibrated(TARGETS[_name])
