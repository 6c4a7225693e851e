"""The per-run HDF5 file ``OUT/runs/<run_id>.h5``: written atomically, read back into a Run.

Layout (format ``flume-run-h5/1``; plain h5py, no pickles; JSON text for nested metadata)::

    /                      attrs: format, run_id, package_version, created_utc, flags (JSON list),
                                  manifest_toml (text), manifest_json, input_fingerprint,
                                  time_zero (JSON: per log, the rule and log time of t = 0),
                                  campaign_dir (the campaign folder the run was ingested from)
    /channels/<sensor>     group; attrs: kind, unit, sample_rate_hz (NaN if irregular), dt_s,
                                  t0_s (time of the first sample, s, on the run's time base),
                                  meta (JSON: manifest metadata and calibration; a sensor
                                  that names a serial: the calibrations.toml entry used, under
                                  ``calibration``), plus the scalar metadata (height_m,
                                  area_m2, x_m, gain, offset, log, serial)
                           datasets: values (float64, in ``unit``), time_s (only if irregular)
    /sources/<log>         attrs: file, sha256, size_bytes, mtime_ns, format, reader,
                                  header (JSON), flags (JSON list)
    /tracks                video tracks on the DAQ clock (t_s, front_x_m, depth_station_m,
                           face_height_m, quality, gain, led); attrs: the video measurements
    /reduced, /dem         added by later stages

Writing goes to a hidden temporary file in the same folder, which is then renamed over the
target (:func:`pipeline.atomic.replacing`; :func:`os.replace` is atomic on POSIX): a crash or kill never leaves a half-written
``.h5`` where readers look, and an earlier good file stays until the new one is complete.
There is deliberately no fsync: every output is derived from raw files that are never
written, and a file damaged by a power cut fails to open (HDF5 keeps its metadata at the end),
so the incremental stages treat it as absent and redo it; an fsync would cost as much as the
write itself on a 100 MB log.
"""
from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pipeline import __version__
from pipeline.atomic import TMP_MARK, replacing
from pipeline.errors import UsageError, os_error_text
from pipeline.run import Channel, Run, Source

FORMAT = "flume-run-h5/1"
_TMP_MARK = TMP_MARK  # what pipeline.atomic names its temporaries with
_SCALAR_META = ("height_m", "area_m2", "x_m", "gain", "offset", "log", "source_channel",
                "manifest_unit", "serial")


def run_path(out_dir: Path, run_id: str) -> Path:
    return Path(out_dir) / "runs" / f"{run_id}.h5"


def json_default(value: Any) -> Any:
    """``json.dumps(default=...)`` for numpy values (anything else as text)."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


def attr_value(value: Any) -> Any:
    """How every stage stores one value as an HDF5 attribute: text as text, a bool as 0 or 1,
    an integer as an integer, None as NaN, a number as float64, anything else as JSON text."""
    if isinstance(value, str):
        return value
    if isinstance(value, bool | np.bool_):
        return int(value)
    if isinstance(value, int | np.integer):
        return int(value)
    if value is None:
        return float("nan")
    try:
        return float(value)
    except (TypeError, ValueError):
        return json.dumps(value, sort_keys=True, default=json_default)


@contextmanager
def atomic_h5(target: Path, mode: str = "w") -> Iterator[h5py.File]:
    """An HDF5 file that appears at ``target`` only when the block completes.

    ``mode="w"`` starts empty; ``mode="a"`` starts from a copy of the existing file (for stages
    that add a group to a run's file without risking the rest of it).
    """
    target = Path(target)
    try:
        with replacing(target) as tmp:
            if mode == "a":
                with open(target, "rb") as src, open(tmp, "wb") as dst:
                    while chunk := src.read(1 << 24):
                        dst.write(chunk)
            with h5py.File(tmp, "a" if mode == "a" else "w") as h5:
                yield h5
    except OSError as exc:
        if exc.filename is None:  # HDF5's errors (a full disk, ...) do not name the file in OSError's way
            raise OSError(exc.errno, f"cannot write the run file ({exc})", str(target)) from exc
        raise


def check_writable(out_dir: Path, folders: tuple[str, ...] = ()) -> None:
    """Make sure ``OUT`` (and its sub-``folders``) can be written, creating them if absent.

    A probe file is created and removed, since permission bits do not say it all (a read-only
    mount, another user's folder, root, ACLs); it is a hidden temporary with this process's pid,
    so a kill leaves nothing :func:`remove_stale_temporaries` would not remove.

    Raises
    ------
    UsageError
        OUT (or one of the folders) is not a folder or cannot be written: nothing the command
        does could be kept, so it is one error of the whole command, naming the path.
    """
    for folder in (Path(out_dir), *(Path(out_dir) / name for name in folders)):
        if folder.exists() and not folder.is_dir():
            raise UsageError(f"output folder {folder} is a file, not a folder")
        try:
            folder.mkdir(parents=True, exist_ok=True)
            probe = folder / f".write-check{_TMP_MARK}{os.getpid()}"
            probe.touch()
            probe.unlink()
        except OSError as exc:
            raise UsageError(f"cannot write the output folder {folder} ({os_error_text(exc)}); "
                             "give an OUT this user may write") from None


def remove_stale_temporaries(runs_dir: Path, alive: Callable[[int], bool] | None = None) -> list[Path]:
    """Delete temporary files left by killed writers (their pid no longer runs)."""
    alive = alive or _pid_alive
    removed = []
    for tmp in Path(runs_dir).glob(f".*{_TMP_MARK}*"):
        pid = tmp.name.rsplit(_TMP_MARK, 1)[-1]
        if pid.isdigit() and not alive(int(pid)):
            tmp.unlink(missing_ok=True)
            removed.append(tmp)
    return removed


def _pid_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def write_run(run: Run, out_dir: Path, before_provenance: Callable[[Run], None] | None = None) -> Path:
    """Write ``run`` to ``OUT/runs/<run_id>.h5`` atomically; returns the path.

    ``before_provenance``, when given, is called with the run after the channel data are
    written and before its sources and attributes are: ingest uses it to wait for the sha256
    of the raw files, so hashing a large log overlaps reading and writing it.
    """
    target = run_path(out_dir, run.run_id)
    with atomic_h5(target) as h5:
        h5.attrs["format"] = FORMAT
        h5.attrs["run_id"] = run.run_id
        h5.attrs["package_version"] = __version__
        h5.attrs["created_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
        write_run_group(h5, run, before_provenance)
    return target


#: The attributes of a Run group that are not the run's own ``attrs``.
_RUN_GROUP_ATTRS = ("flags", "manifest_toml", "manifest_json")


def write_run_group(group: h5py.Group, run: Run, before_provenance: Callable[[Run], None] | None = None) -> None:
    """A :class:`Run` under ``group``: the file's root for the experiment, ``/dem`` for its DEM
    replicate (:mod:`pipeline.store.dem`). ``channels/``, ``sources/``, ``tracks/`` (when the run
    has tracks) and the attributes flags (JSON), manifest_toml, manifest_json and each of
    ``run.attrs`` (JSON unless text or a number). ``before_provenance``: see :func:`write_run`."""
    write_channels(group.create_group("channels", track_order=True), run.channels.values())
    if before_provenance is not None:
        before_provenance(run)
    group.attrs["flags"] = json.dumps(run.flags)
    group.attrs["manifest_toml"] = run.manifest_text
    group.attrs["manifest_json"] = json.dumps(run.manifest, sort_keys=True, default=json_default)
    for key, value in run.attrs.items():
        group.attrs[key] = value if isinstance(value, str | int | float) else json.dumps(value, default=json_default)
    sources = group.create_group("sources", track_order=True)
    for source in run.sources.values():
        _write_source(sources, source)
    if run.tracks:
        _write_tracks(group, run)


def read_run_group(group: h5py.Group, run_id: str, exclude: tuple[str, ...] = ()) -> Run:
    """The :class:`Run` :func:`write_run_group` wrote under ``group``; attributes in ``exclude``
    (the file's or the replicate's own) are not taken for the run's ``attrs``."""
    channels = read_channels(group["channels"]) if "channels" in group else {}
    sources = {}
    for name, source in group.get("sources", {}).items():
        sources[name] = Source(
            name=name,
            file=_attr(source.attrs, "file"),
            sha256=_attr(source.attrs, "sha256"),
            size_bytes=int(source.attrs["size_bytes"]),
            mtime_ns=int(source.attrs["mtime_ns"]),
            format=_attr(source.attrs, "format"),
            reader=_attr(source.attrs, "reader"),
            header=json.loads(_attr(source.attrs, "header", "{}")),
            flags=json.loads(_attr(source.attrs, "flags", "[]")),
        )
    skip = set(_RUN_GROUP_ATTRS) | set(exclude)
    attrs = {k: _json_or_text(_attr(group.attrs, k)) for k in group.attrs if k not in skip}
    return Run(
        run_id=run_id,
        channels=channels,
        manifest=json.loads(_attr(group.attrs, "manifest_json", "{}")),
        manifest_text=_attr(group.attrs, "manifest_toml", ""),
        sources=sources,
        flags=json.loads(_attr(group.attrs, "flags", "[]")),
        attrs=attrs,
        tracks={name: ds[()] for name, ds in group.get("tracks", {}).items()},
    )


def _write_tracks(h5: h5py.Group, run: Run) -> None:
    group = h5.create_group("tracks", track_order=True)
    for name, values in run.tracks.items():
        group.create_dataset(name, data=values)
    # the video measurements also as plain attributes (the JSON summary is in the root attrs)
    for key, value in run.attrs.get("video", {}).get("measurements", {}).items():
        if isinstance(value, int | float):
            group.attrs[key] = value


def write_channels(parent: h5py.Group, channels) -> None:
    """One group per channel under ``parent`` (``/channels``, or ``/dem/channels`` of a
    replicate): values, times when irregular, the time base and the metadata."""
    for channel in channels:
        _write_channel(parent, channel)


def read_channels(parent: h5py.Group) -> dict[str, Channel]:
    """The channels :func:`write_channels` wrote under ``parent``, by name."""
    channels = {}
    for name, group in parent.items():
        dt_s = float(group.attrs["dt_s"])
        channels[name] = Channel(
            name=name,
            kind=_attr(group.attrs, "kind"),
            unit=_attr(group.attrs, "unit"),
            values=group["values"][()],
            dt_s=None if np.isnan(dt_s) else dt_s,
            t0_s=float(group.attrs["t0_s"]),
            time_s=group["time_s"][()] if "time_s" in group else None,
            meta=json.loads(_attr(group.attrs, "meta", "{}")),
        )
    return channels


def _write_channel(parent: h5py.Group, channel: Channel) -> None:
    group = parent.create_group(channel.name)
    group.create_dataset("values", data=channel.values)
    if channel.time_s is not None:
        group.create_dataset("time_s", data=channel.time_s)
    group.attrs["kind"] = channel.kind
    group.attrs["unit"] = channel.unit
    group.attrs["sample_rate_hz"] = np.nan if channel.dt_s is None else 1.0 / channel.dt_s
    group.attrs["dt_s"] = np.nan if channel.dt_s is None else channel.dt_s
    group.attrs["t0_s"] = channel.t0_s
    group.attrs["meta"] = json.dumps(channel.meta, sort_keys=True, default=json_default)
    for key in _SCALAR_META:  # also as plain attributes, for h5py users who do not parse JSON
        if key in channel.meta:
            group.attrs[key] = channel.meta[key]


def _write_source(parent: h5py.Group, source: Source) -> None:
    group = parent.create_group(source.name)
    for key in ("file", "sha256", "size_bytes", "mtime_ns", "format", "reader"):
        group.attrs[key] = getattr(source, key)
    group.attrs["header"] = json.dumps(source.header, sort_keys=True, default=str)
    group.attrs["flags"] = json.dumps(source.flags)


def _attr(attrs: h5py.AttributeManager, key: str, default: Any = None) -> Any:
    value = attrs.get(key, default)
    return value.decode() if isinstance(value, bytes) else value


def read_run(path: Path) -> Run:
    """Read a run file written by :func:`write_run` back into a :class:`Run`."""
    with h5py.File(path, "r") as h5:
        return read_run_group(h5, _attr(h5.attrs, "run_id"), exclude=("format", "run_id"))


def read_tracks(path: Path) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
    """The video tracks of a run file and the video measurements stored with them (empty when
    the run has no video)."""
    with h5py.File(path, "r") as h5:
        group = h5.get("tracks")
        if group is None:
            return {}, {}
        return ({name: ds[()] for name, ds in group.items()},
                {k: v.item() if hasattr(v, "item") else v for k, v in group.attrs.items()})


def _json_or_text(value: Any) -> Any:
    """Attributes written as JSON (dicts, lists) come back as such; plain text stays text."""
    if isinstance(value, str) and value[:1] in "{[":
        try:
            return json.loads(value)
        except ValueError:
            return value
    return value


def read_fingerprint(path: Path) -> tuple[str | None, dict[str, Source]]:
    """The input fingerprint and sources of an existing run file, or (None, {}) if unreadable.

    Used by incremental stages; a damaged or foreign file counts as absent (it will be redone).
    """
    try:
        with h5py.File(path, "r") as h5:
            fingerprint = _attr(h5.attrs, "input_fingerprint")
            sources = {
                name: Source(
                    name=name,
                    file=_attr(g.attrs, "file"),
                    sha256=_attr(g.attrs, "sha256"),
                    size_bytes=int(g.attrs["size_bytes"]),
                    mtime_ns=int(g.attrs["mtime_ns"]),
                )
                for name, g in h5.get("sources", {}).items()
            }
            return fingerprint, sources
    except (OSError, KeyError, ValueError):
        return None, {}


def attr_text(value: Any) -> Any:
    """An HDF5 attribute as str when h5py hands back bytes."""
    return value.decode() if isinstance(value, bytes) else value


def read_run_header(path: Path) -> tuple[str | None, dict[str, Any], str, list[str]]:
    """(input_fingerprint, manifest, manifest_toml, flags) of a run file, without its data.

    Raises
    ------
    OSError, ValueError
        The file cannot be read.
    """
    with h5py.File(path, "r") as h5:
        fingerprint = attr_text(h5.attrs.get("input_fingerprint"))
        manifest = json.loads(attr_text(h5.attrs.get("manifest_json", "{}")))
        text = attr_text(h5.attrs.get("manifest_toml", ""))
        flags = json.loads(attr_text(h5.attrs.get("flags", "[]")))
    return fingerprint, manifest, text, flags


def stored_fingerprint(path: Path, group: str, key: str) -> str | None:
    """The fingerprint attribute ``key`` of a stage's ``group`` in a run file (None when the
    group is absent or the file unreadable): how the incremental stages tell they are current."""
    try:
        with h5py.File(path, "r") as h5:
            found = h5.get(group)
            return None if found is None else attr_text(found.attrs.get(key))
    except OSError:
        return None


def group_names(path: Path) -> set[str]:
    """The top-level groups of a run file (which stages have written to it).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    with h5py.File(path, "r") as h5:
        return set(h5.keys())
