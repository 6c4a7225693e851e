"""What a reader is given and what it states of a log: the reader contract of every format.

:class:`LogSpec` is how to read one ``[[logs]]`` entry of a run manifest; :class:`LogHeader` and
:class:`ChannelHeader` are what a log's header states of its channels without its samples
(``pipeline check``); :func:`check_time_base` holds the limits every reader applies to the time
base a file states, so that the formats agree on what a usable time axis is. The readers
(:mod:`.tdms`, :mod:`.lvm`, :mod:`.delimited`) import this module; :mod:`.registry` picks the
reader of a file.
"""
from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import InputError

#: Shortest sampling interval a log may state, s: 1 ns, a thousand times faster than any DAQ
#: of a flume test; a smaller value is a corrupt header, and would make later stages allocate
#: windows of astronomically many samples.
MIN_SAMPLE_INTERVAL_S = 1e-9
#: Largest sample time (absolute value) a log may state, s. At 1e7 s (116 days) float64 still
#: resolves 2 ns; beyond it a fast log's sample times lose their resolution, and no flume test
#: is recorded for that long: such a time is a corrupt header or property.
MAX_TIME_S = 1e7


@dataclass(frozen=True)
class LogSpec:
    """How to read one ``[[logs]]`` entry of a run manifest (README, input contract).

    ``field`` is the entry's path in the manifest (``"logs[0]"``) so readers can name the
    manifest field at fault. Options other than ``name`` and ``file`` apply to delimited text,
    except ``segment`` (LVM files with several acquisitions) and ``allow_truncated`` (ingest).
    """

    name: str = "log"
    file: str = ""
    field: str = "logs[0]"
    delimiter: str | None = None  # None: sniffed
    decimal: str = "."
    skip_rows: int = 0  # lines before the line of column names
    units_row: bool = False  # the line after the names holds units
    time_column: str | int | None = None  # name, or 0-based index
    sample_rate_hz: float | None = None
    segment: int | None = None  # 1-based acquisition to use in a multi-segment file
    allow_truncated: bool = False  # keep the complete part of a truncated log, flagged

    @classmethod
    def from_manifest(cls, entry: dict[str, Any], index: int) -> LogSpec:
        known = {f.name for f in fields(cls)} - {"field"}
        return cls(field=f"logs[{index}]", **{k: v for k, v in entry.items() if k in known})


@dataclass(frozen=True)
class ChannelHeader:
    """One channel as a log's header states it, its samples unread.

    ``dt_s`` is the sampling interval (the first step of a time column for text logs), and
    ``duration_s`` the time from the first to the last sample (None when the header cannot
    tell it).
    """

    name: str
    dt_s: float
    duration_s: float | None
    unit: str = ""


@dataclass
class LogHeader:
    """A log's channels and flags as its header states them (:func:`read_log_header`)."""

    path: Path
    format: str
    channels: dict[str, ChannelHeader]
    flags: list[str]


def check_time_base(path: Path, dt_field: str, t0_field: str, *, dt_s: float, t0_s: float,
                    n: int, where: str = "") -> None:
    """Raise :class:`InputError` unless ``t = t0_s + dt_s * k`` (k < n) is a usable time axis:
    ``dt_s`` finite and at least :data:`MIN_SAMPLE_INTERVAL_S`, every time finite and within
    :data:`MAX_TIME_S`. The fields name the header key or property each value came from;
    ``where`` adds context (a channel, a header line) to the message."""
    where = f" ({where})" if where else ""
    if not (np.isfinite(dt_s) and dt_s > 0):
        raise InputError(path, dt_field, f"sampling interval must be a positive number, got "
                                         f"{dt_s!r} s{where}")
    if dt_s < MIN_SAMPLE_INTERVAL_S:
        raise InputError(path, dt_field, f"sampling interval {dt_s!r} s is below "
                                         f"{MIN_SAMPLE_INTERVAL_S:g} s, faster than any DAQ{where}")
    if not (np.isfinite(t0_s) and abs(t0_s) <= MAX_TIME_S):
        raise InputError(path, t0_field, f"start time {t0_s!r} s is not a finite number within "
                                         f"+-{MAX_TIME_S:g} s{where}")
    end = t0_s + dt_s * max(n - 1, 0)
    if abs(end) > MAX_TIME_S:
        raise InputError(path, dt_field, f"{n} samples of {dt_s!r} s from {t0_s!r} s end at "
                                         f"{end:g} s, beyond +-{MAX_TIME_S:g} s{where}")
