"""The data model: raw logs as readers return them, and a run as the pipeline keeps it.

One model per thing: readers build :class:`RawLog`; calibration turns its
:class:`RawChannel` objects into :class:`Channel` objects of a :class:`Run`; the store writes and
reads a :class:`Run`; tests and the DEM replicate build one with :meth:`Run.from_arrays`.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

#: Sensor kinds a manifest may name (README, input contract), with the units each may be given in
#: and the SI unit it is stored in. ``barrier_force`` is stored as pressure (force / area).
SENSOR_UNITS: dict[str, dict[str, float]] = {
    "barrier_pressure": {"Pa": 1.0, "kPa": 1e3},
    "barrier_force": {"N": 1.0, "kN": 1e3},
    "basal_normal": {"Pa": 1.0, "kPa": 1e3},
    "pore_pressure": {"Pa": 1.0, "kPa": 1e3},
    "trigger": {"V": 1.0},
}
STORED_UNIT = {
    "barrier_pressure": "Pa",
    "barrier_force": "Pa",
    "basal_normal": "Pa",
    "pore_pressure": "Pa",
    "trigger": "V",
}


@dataclass
class TimeBase:
    """Sample times: uniform (``dt_s`` and ``t0_s``) or explicit (``time_s``).

    ``t0_s`` is the time of the first sample in the owner's time base, s. Exactly one of
    ``dt_s`` and ``time_s`` is set.
    """

    dt_s: float | None = None
    t0_s: float = 0.0
    time_s: np.ndarray | None = None

    def _check_timebase(self, n: int, what: str) -> None:
        if (self.dt_s is None) == (self.time_s is None):
            raise ValueError(f"{what}: give exactly one of dt_s and time_s")
        if self.dt_s is not None and not (np.isfinite(self.dt_s) and self.dt_s > 0):
            raise ValueError(f"{what}: sampling interval must be positive, got {self.dt_s!r}")
        if self.time_s is not None and len(self.time_s) != n:
            raise ValueError(f"{what}: {len(self.time_s)} times for {n} samples")

    @property
    def sample_rate_hz(self) -> float | None:
        """Sampling rate, Hz; ``None`` for irregular samples."""
        return None if self.dt_s is None else 1.0 / self.dt_s

    def times(self, n: int) -> np.ndarray:
        """Sample times, s (built on demand; not stored for uniform sampling)."""
        if self.time_s is not None:
            return self.time_s
        return self.t0_s + self.dt_s * np.arange(n)


@dataclass
class RawChannel(TimeBase):
    """One channel as a reader found it: numbers as stored (or as the file's own scaling gives
    them, e.g. DAQmx raw counts scaled to volts), the file's unit label and metadata. No physics.

    Parameters
    ----------
    name : str
        The name a manifest uses to select it: ``"group/channel"`` for TDMS, the column name
        for LVM and delimited text.
    values : ndarray
        Samples, in the file's dtype or float64.
    unit : str
        Unit label found in the file (``""`` when the file gives none).
    properties : dict
        The file's per-channel metadata, JSON-serialisable.
    """

    name: str = ""
    values: np.ndarray = field(default_factory=lambda: np.empty(0))
    unit: str = ""
    properties: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_timebase(len(self.values), f"channel {self.name!r}")

    def calibrated(self, gain: float, offset: float, *, consume: bool = False) -> np.ndarray:
        """Engineering values ``gain * raw + offset`` as float64.

        This is the one place in the pipeline where a gain is applied. With
        ``consume=True`` a float64 raw array is overwritten in place to spare a copy of a large
        log; the channel must not be used afterwards.
        """
        values = self.values
        if consume and values.dtype == np.float64 and values.flags.writeable:
            out = values
        else:
            out = np.asarray(values, dtype=np.float64).copy()
        if gain != 1.0:
            np.multiply(out, gain, out=out)
        if offset != 0.0:
            np.add(out, offset, out=out)
        if consume:
            self.values = np.empty(0)
        return out


@dataclass
class RawLog:
    """A DAQ file as read: its channels, header and what the reader noticed.

    Parameters
    ----------
    path : Path
        The file read.
    format : str
        ``"tdms"``, ``"lvm"`` or ``"delimited"``.
    reader : str
        Reader and library version, e.g. ``"npTDMS 1.13.0"``; goes into provenance.
    channels : dict of str to RawChannel
        Keyed by the channel's manifest name.
    header : dict
        File-level metadata, JSON-serialisable.
    start_time : datetime or None
        Absolute time of the log's t = 0, when the file states one.
    flags : list of str
        Short codes, e.g. ``"truncated"``.
    n_segments : int
        Number of acquisitions (segments) in the file; ``channels`` holds the selected one.
    """

    path: Path
    format: str
    reader: str
    channels: dict[str, RawChannel]
    header: dict[str, Any] = field(default_factory=dict)
    start_time: datetime | None = None
    flags: list[str] = field(default_factory=list)
    n_segments: int = 1


@dataclass
class Channel(TimeBase):
    """A calibrated sensor record of a run, in SI units, on the run's time base (t = 0 at the
    trigger when one is present).

    ``meta`` holds the sensor's manifest metadata (``height_m``, ``area_m2``, ``x_m``, ``gain``,
    ``offset``, ``manifest_unit``, ``log``, ``source_channel``) and what calibration did
    (``baseline``, ``baseline_window_s``).
    """

    name: str = ""
    kind: str = ""
    unit: str = ""
    values: np.ndarray = field(default_factory=lambda: np.empty(0))
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self._check_timebase(len(self.values), f"channel {self.name!r}")

    @property
    def t(self) -> np.ndarray:
        """Sample times, s."""
        return self.times(len(self.values))


@dataclass
class Source:
    """Provenance of one raw file of a run."""

    name: str  # the log's name in the manifest, or "video"
    file: str  # path relative to the run folder, as in the manifest
    sha256: str
    size_bytes: int
    mtime_ns: int
    format: str = ""
    reader: str = ""
    header: dict[str, Any] = field(default_factory=dict)
    flags: list[str] = field(default_factory=list)


@dataclass
class Run:
    """Everything the pipeline knows about one flume test (or one DEM replicate of it).

    ``manifest`` is the merged, validated run.toml as a dict; ``manifest_text`` the TOML text
    as found (campaign.toml defaults first, when present). ``attrs`` carries provenance that is
    not per source (package version, input fingerprint, time-zero rule).
    """

    run_id: str
    channels: dict[str, Channel] = field(default_factory=dict)
    manifest: dict[str, Any] = field(default_factory=dict)
    manifest_text: str = ""
    sources: dict[str, Source] = field(default_factory=dict)
    flags: list[str] = field(default_factory=list)
    attrs: dict[str, Any] = field(default_factory=dict)
    tracks: dict[str, np.ndarray] = field(default_factory=dict)

    def channels_of_kind(self, kind: str) -> list[Channel]:
        """Channels of one sensor kind, in manifest order."""
        return [c for c in self.channels.values() if c.kind == kind]

    @classmethod
    def from_arrays(
        cls,
        run_id: str,
        channels: dict[str, dict[str, Any]],
        *,
        manifest: dict[str, Any] | None = None,
        flags: list[str] | None = None,
    ) -> Run:
        """Build a run from plain arrays (tests, synthetic data, DEM replicates).

        Parameters
        ----------
        channels : dict
            ``{name: {"values": array, "kind": str, "sample_rate_hz": float (or "time_s":
            array), "t0_s": float, "unit": str, "meta": dict}}``; ``unit`` defaults to the
            kind's stored SI unit.
        """
        built: dict[str, Channel] = {}
        for name, spec in channels.items():
            kind = spec["kind"]
            rate = spec.get("sample_rate_hz")
            built[name] = Channel(
                name=name,
                kind=kind,
                unit=spec.get("unit", STORED_UNIT.get(kind, "")),
                values=np.asarray(spec["values"], dtype=np.float64),
                dt_s=None if rate is None else 1.0 / float(rate),
                t0_s=float(spec.get("t0_s", 0.0)),
                time_s=None if spec.get("time_s") is None else np.asarray(spec["time_s"], float),
                meta=dict(spec.get("meta", {})),
            )
        return cls(run_id=run_id, channels=built, manifest=manifest or {}, flags=list(flags or []))
