"""NI TDMS logs, read with npTDMS: raw channel values and properties, no physics.

Format rules implemented (NI "TDMS File Format Internal Structure",
https://www.ni.com/en/support/documentation/supplemental/07/tdms-file-format-internal-structure.html;
npTDMS documentation, https://nptdms.readthedocs.io):

- The file is read once with :meth:`nptdms.TdmsFile.read`. Channel values are what npTDMS
  returns (DAQmx raw data comes back scaled by the file's own scale properties), as float64;
  channels holding timestamps or strings are not channels here and are listed in
  ``header["non_numeric_channels"]``, channels without a sample (an object a segment names
  with no data) in ``header["empty_channels"]``. A channel npTDMS cannot give values for
  (its scale properties missing or corrupt) is an error naming it; a file whose channels are
  all empty or non-numeric is an error.
- A channel is named ``"group/channel"``; a group name may itself contain ``/``, so the group
  and channel names are also kept in the channel's ``properties``.
- Time base from the waveform properties: ``wf_increment`` (required, > 0) is ``dt_s``;
  ``wf_start_offset`` (default 0 when absent) is added to ``t0_s``. ``wf_start_time`` is UTC;
  the LabVIEW epoch 1904-01-01T00:00:00 means "no absolute time" (relative waveforms). The
  log's ``start_time`` is the earliest absolute ``wf_start_time``; a channel that starts later
  has the difference added to its ``t0_s`` (it is 0 when they all agree, the usual case).
- The waveform properties are checked for type and range, since any writer may set them
  (npTDMS writes a property of whatever type it is given): ``wf_increment`` and
  ``wf_start_offset`` must be numbers (not booleans, strings or timestamps), ``wf_start_time``
  a timestamp after the LabVIEW epoch and before :data:`_LATEST_START`; the resulting time
  axis must pass :func:`pipeline.ingest.log_spec.check_time_base` (finite, an interval of at
  least 1 ns, times within 1e7 s). Anything else is an error naming the channel and property.
- Segments: each starts with a 28-byte lead-in: tag ``TDSm``, ToC mask (little-endian int32),
  version (int32), next-segment offset and raw-data offset (uint64 each, both counted from the
  end of the lead-in; big-endian when the ToC has ``kTocBigEndian``, 1 << 6). The lead-ins are
  walked (not the data) to count segments and to spot truncation: a final segment whose
  declared end lies beyond the end of the file, whose next-segment offset is
  0xFFFFFFFFFFFFFFFF (LabVIEW did not close the file), or whose lead-in is cut short.
- A truncated log keeps what npTDMS reads from the complete part (npTDMS reads whole values of
  a cut final segment and never pads), and is flagged ``"truncated"`` with the declared and
  actual sizes in ``header["truncated"]``. A cut inside the first segment leaves no channel
  and is an error; so is a cut that loses the waveform properties (DAQmx logging writes them
  in a last, metadata-only segment, as in npTDMS' ``raw1.tdms``). npTDMS' own warnings are
  kept in ``header["nptdms_warnings"]``.
- :func:`read_header` reads the metadata only (:meth:`nptdms.TdmsFile.read_metadata`: the
  segments' object lists and properties, no sample) and applies the same property and time
  base checks; a channel's length comes from the segments' metadata.
"""
from __future__ import annotations

import logging
import numbers
import struct
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import nptdms
import nptdms.log
import numpy as np

from pipeline.errors import InputError
from pipeline.ingest.log_spec import ChannelHeader, LogHeader, LogSpec, check_time_base
from pipeline.run import RawChannel, RawLog

SUFFIXES = (".tdms",)

_TAG = b"TDSm"
_LEAD_IN_BYTES = 28
_TOC_BIG_ENDIAN = 1 << 6
_LENGTH_NOT_WRITTEN = 0xFFFFFFFFFFFFFFFF
#: LabVIEW's timestamp zero; a waveform starting there has no absolute start time.
_LABVIEW_EPOCH = np.datetime64("1904-01-01T00:00:00", "us")
#: Latest ``wf_start_time`` taken as a real start: a later one is a corrupt property (and
#: years beyond 9999 do not even fit a Python datetime).
_LATEST_START = np.datetime64("2200-01-01T00:00:00", "us")


def is_tdms(path: Path) -> bool:
    """Whether the file starts with the TDMS segment tag ``TDSm``."""
    with path.open("rb") as f:
        return f.read(len(_TAG)) == _TAG


def read(path: Path, spec: LogSpec) -> RawLog:
    """Read a TDMS file.

    Parameters
    ----------
    path : Path
        The ``.tdms`` file.
    spec : LogSpec
        The manifest's reader options (none apply to TDMS; kept for the reader interface).

    Returns
    -------
    RawLog
        One channel per numeric TDMS channel, keyed ``"group/channel"``.

    Raises
    ------
    InputError
        For a file npTDMS cannot parse, or a channel without a usable ``wf_increment``.
    """
    tdms_file, warnings = _read_with_nptdms(path)
    n_segments, truncated = walk_lead_ins(path)
    channels, skipped, empty = _numeric_channels(path, tdms_file)
    start_time = _log_start_time(path, tdms_file)
    header: dict[str, Any] = {
        "properties": _jsonable_properties(tdms_file.properties),
        "groups": {g.name: _jsonable_properties(g.properties) for g in tdms_file.groups()},
        "n_segments_tdms": n_segments,
        "non_numeric_channels": skipped,
        "empty_channels": empty,
    }
    time_prefs = sorted({str(c.properties["wf_time_pref"]) for c, _ in channels
                         if "wf_time_pref" in c.properties})
    if time_prefs:  # "relative" or "absolute"; a list only if the channels disagree
        header["wf_time_pref"] = time_prefs[0] if len(time_prefs) == 1 else time_prefs
    if warnings:
        header["nptdms_warnings"] = warnings
    flags = []
    if truncated:
        flags.append("truncated")
        header["truncated"] = truncated
    raw_channels = {}
    for channel, data in channels:
        name = f"{channel.group_name}/{channel.name}"
        if name in raw_channels:
            raise InputError(path, name, "two TDMS channels share this group/channel name")
        raw_channels[name] = _raw_channel(path, name, channel, data, start_time, truncated)
    return RawLog(path=path, format="tdms", reader=f"npTDMS {nptdms.__version__}",
                  channels=raw_channels, header=header, start_time=start_time, flags=flags)


def read_header(path: Path, spec: LogSpec) -> LogHeader:
    """The channels of a TDMS file from its metadata only, no sample read (``pipeline check``).

    Channels, time bases and truncation are checked as :func:`read` checks them; a channel's
    values (its DAQmx scaling) are not. Non-numeric and empty channels are left out.

    Raises
    ------
    InputError
        As :func:`read` does for the file's metadata.
    """
    tdms_file, _ = _read_with_nptdms(path, metadata_only=True)
    _, truncated = walk_lead_ins(path)
    start_time = _log_start_time(path, tdms_file)
    channels = {}
    for group in tdms_file.groups():
        for channel in group.channels():
            name = f"{group.name}/{channel.name}"
            try:
                n, kind = len(channel), np.dtype(channel.dtype).kind
            except Exception as exc:  # npTDMS raises KeyError, ValueError, ... for bad scales
                raise InputError(path, name, f"npTDMS cannot give the channel's type: "
                                             f"{type(exc).__name__}: {exc}") from exc
            if n == 0 or kind not in "biuf":
                continue
            if name in channels:
                raise InputError(path, name, "two TDMS channels share this group/channel name")
            dt, _ = _time_base(path, name, channel.properties, start_time, truncated, n)
            channels[name] = ChannelHeader(name, dt, dt * (n - 1),
                                           str(channel.properties.get("unit_string", "")))
    if not channels:
        raise InputError(path, "", "no TDMS channel holds numeric samples")
    return LogHeader(path=path, format="tdms", channels=channels,
                     flags=["truncated"] if truncated else [])


def walk_lead_ins(path: Path) -> tuple[int, dict | None]:
    """Count the segment lead-ins of a TDMS file and detect a truncated final segment.

    Returns
    -------
    n_segments : int
        Number of complete lead-ins found.
    truncated : dict or None
        ``{"declared_bytes", "file_bytes", "segment"}`` for a truncated final segment
        (``declared_bytes`` None when the lead-in does not state its length), else None.
    """
    size = path.stat().st_size
    n_segments, pos = 0, 0
    with path.open("rb") as f:
        while pos < size:
            f.seek(pos)
            lead_in = f.read(_LEAD_IN_BYTES)
            if len(lead_in) < _LEAD_IN_BYTES or lead_in[:4] != _TAG:
                # a cut lead-in (npTDMS has refused a whole one without the tag already)
                return n_segments, _truncation(None, size, n_segments + 1)
            n_segments += 1
            toc_mask = struct.unpack("<i", lead_in[4:8])[0]  # the ToC itself is little-endian
            order = ">" if toc_mask & _TOC_BIG_ENDIAN else "<"
            next_offset = struct.unpack(order + "Q", lead_in[12:20])[0]
            if next_offset == _LENGTH_NOT_WRITTEN:
                return n_segments, _truncation(None, size, n_segments)
            pos += _LEAD_IN_BYTES + next_offset
            if pos > size:
                return n_segments, _truncation(pos, size, n_segments)
    return n_segments, None


def _truncation(declared: int | None, size: int, segment: int) -> dict:
    return {"declared_bytes": declared, "file_bytes": size, "segment": segment}


def _read_with_nptdms(path: Path, metadata_only: bool = False
                      ) -> tuple[nptdms.TdmsFile, list[str]]:
    """The whole file (or its metadata only) read by npTDMS, and the warnings it logged."""
    with path.open("rb") as f:
        lead = f.read(len(_TAG))
    if lead != _TAG:
        what = "the file is empty" if not lead else f"it starts with {lead!r}, not {_TAG!r}"
        raise InputError(path, "", f"not a readable TDMS file: {what}")
    with _captured_warnings("nptdms") as warnings:
        try:
            read = nptdms.TdmsFile.read_metadata if metadata_only else nptdms.TdmsFile.read
            tdms_file = read(path)
        except Exception as exc:  # npTDMS raises many types for corrupt files; report them all
            raise InputError(path, "", f"not a readable TDMS file: {exc}") from exc
    if not any(True for group in tdms_file.groups() for _ in group.channels()):
        raise InputError(path, "", "not a readable TDMS file: no channel in its complete "
                                   "segments (cut inside the first segment?)")
    return tdms_file, warnings


@contextmanager
def _captured_warnings(logger_name: str):
    """Collect the messages of WARNING and above logged under ``logger_name``."""
    messages: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    handler = _Collect(level=logging.WARNING)
    logger = logging.getLogger(logger_name)
    # npTDMS prints its warnings to stderr through its own handler; the reader reports them
    # itself (flags, header), so that handler is muted while reading
    console = nptdms.log.log_manager.console_handler
    console_level = console.level
    console.setLevel(logging.CRITICAL + 1)
    logger.addHandler(handler)
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        console.setLevel(console_level)


def _numeric_channels(path: Path, tdms_file: nptdms.TdmsFile
                      ) -> tuple[list, list[str], list[str]]:
    """The channels with numeric samples (with their values), and the names of the
    non-numeric and empty ones."""
    numeric, skipped, empty = [], [], []
    for group in tdms_file.groups():
        for channel in group.channels():
            name = f"{group.name}/{channel.name}"
            try:
                data = channel.data  # scaled here: DAQmx scales come from the properties
            except Exception as exc:  # npTDMS raises KeyError, ValueError, ... for bad scales
                raise InputError(path, name, f"npTDMS cannot give the channel's values: "
                                             f"{type(exc).__name__}: {exc}") from exc
            if data.dtype.kind not in "biuf":
                skipped.append(name)
            elif data.size == 0:
                empty.append(name)
            else:
                numeric.append((channel, data))
    if not numeric:
        raise InputError(path, "", f"no TDMS channel holds numeric samples (non-numeric: "
                                   f"{skipped[:8]}, empty: {empty[:8]})")
    return numeric, skipped, empty


def _raw_channel(path: Path, name: str, channel: nptdms.TdmsChannel, data: np.ndarray,
                 start_time: datetime | None, truncated: dict | None) -> RawChannel:
    properties = channel.properties
    values = np.asarray(data, dtype=np.float64)
    dt, t0 = _time_base(path, name, properties, start_time, truncated, len(values))
    return RawChannel(
        name=name,
        values=values,
        unit=str(properties.get("unit_string", "")),
        properties={"group": channel.group_name, "channel": channel.name,
                    **_jsonable_properties(properties)},
        dt_s=dt,
        t0_s=t0,
    )


def _time_base(path: Path, name: str, properties: dict, start_time: datetime | None,
               truncated: dict | None, n: int) -> tuple[float, float]:
    """A channel's ``(dt_s, t0_s)`` from its waveform properties, checked (module docstring)."""
    if properties.get("wf_increment") is None:
        # DAQmx logging may write the waveform properties in a last, metadata-only segment
        lost = (f"; the file is truncated at byte {truncated['file_bytes']}, and the property "
                "may have been in the lost part") if truncated else ""
        raise InputError(path, f"{name}.wf_increment",
                         f"missing: the channel has no time base (wf_increment, s){lost}")
    dt = _number_property(path, name, properties, "wf_increment")
    t0 = _number_property(path, name, properties, "wf_start_offset", 0.0)
    channel_start = _absolute_time(path, name, properties.get("wf_start_time"))
    late = 0.0  # how much later than the log this channel starts, s
    if start_time is not None and channel_start is not None:
        late = (channel_start - start_time).total_seconds()
    where = f"the channel starts {late:g} s after the log's wf_start_time" if late else ""
    check_time_base(path, f"{name}.wf_increment", f"{name}.wf_start_offset", dt_s=dt,
                    t0_s=t0 + late, n=n, where=where)
    return dt, t0 + late


def _number_property(path: Path, name: str, properties: dict, key: str,
                     default: float | None = None) -> float:
    """A numeric property as a float: :class:`InputError` for any other type."""
    value = properties.get(key, default)
    if isinstance(value, bool | np.bool_) or not isinstance(value, numbers.Real):
        raise InputError(path, f"{name}.{key}", f"must be a number of seconds, got "
                                                f"{_type_name(value)} {_jsonable(value)!r}")
    return float(value)


def _type_name(value: Any) -> str:
    if isinstance(value, np.datetime64):
        return "a timestamp"
    if isinstance(value, str | bytes):
        return "a string"
    if isinstance(value, bool | np.bool_):
        return "a boolean"
    return f"a {type(value).__name__}"


def _log_start_time(path: Path, tdms_file: nptdms.TdmsFile) -> datetime | None:
    """The earliest absolute ``wf_start_time`` of the channels, or None."""
    starts = [_absolute_time(path, f"{group.name}/{channel.name}",
                             channel.properties.get("wf_start_time"))
              for group in tdms_file.groups() for channel in group.channels()]
    starts = [start for start in starts if start is not None]
    return min(starts) if starts else None


def _absolute_time(path: Path, name: str, value: Any) -> datetime | None:
    """A channel's ``wf_start_time`` as an aware UTC datetime; None when absent or the LabVIEW
    epoch; :class:`InputError` when it is not a timestamp or out of range."""
    if value is None:
        return None
    field = f"{name}.wf_start_time"
    if not isinstance(value, np.datetime64):
        raise InputError(path, field, f"must be a timestamp, got {_type_name(value)} "
                                      f"{_jsonable(value)!r}")
    if np.isnat(value):
        raise InputError(path, field, "the timestamp is not a time (NaT)")
    value = value.astype("datetime64[us]")
    if value == _LABVIEW_EPOCH:
        return None
    if not _LABVIEW_EPOCH < value < _LATEST_START:
        raise InputError(path, field, f"{value} is out of range: a start time lies after "
                                      f"{_LABVIEW_EPOCH} and before {_LATEST_START}")
    return value.item().replace(tzinfo=UTC)


def _jsonable_properties(properties: dict) -> dict[str, Any]:
    return {str(key): _jsonable(value) for key, value in properties.items()}


def _jsonable(value: Any) -> Any:
    """A TDMS property value as a JSON-serialisable Python value."""
    if isinstance(value, np.datetime64):
        return str(value.astype("datetime64[us]"))  # ISO 8601, UTC, as TDMS stores it
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode("latin-1")
    if isinstance(value, np.ndarray):
        return [_jsonable(v) for v in value.tolist()]
    return value
