"""Ingest a campaign: each run folder -> ``OUT/runs/<run_id>.h5``, one run at a time, isolated.

A run that fails (bad manifest, unreadable log, missing channel) is reported with its message and
leaves its earlier output, and every other run, untouched. Ingest is incremental: a run whose
input fingerprint (merged manifest, with the calibrations its sensors take from
calibrations.toml; sha256 of every raw file, package version, ingest options) matches the one
stored in its ``.h5`` is skipped. Hashing a large log costs about as much as reading it, so, as
git's index does, a file whose size and mtime match those recorded in the ``.h5`` keeps its
recorded sha256; any other file is hashed (in a thread, alongside the read).
"""
from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from concurrent.futures import Future, ThreadPoolExecutor
from pathlib import Path

from pipeline import __version__
from pipeline.calibrations import fingerprint_view
from pipeline.errors import InputError, isolated
from pipeline.ingest.calibrate import calibrate_logs
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log
from pipeline.manifest import Manifest, load_campaign_defaults, load_run_manifest
from pipeline.run import RawLog, Run, Source
from pipeline.stages import RunOutcome, campaign_runs
from pipeline.store import (
    check_writable,
    read_fingerprint,
    remove_stale_temporaries,
    run_path,
    write_run,
)
from pipeline.video.native import reader_of, video_files

#: bumped when what ingest writes changes (its options, or a rule such as the video's depth
#: rule); part of the fingerprint
INGEST_OPTIONS_VERSION = 3
#: the name of a run's video among its sources
VIDEO_SOURCE = "video"


def sha256_file(path: Path, block: int = 1 << 22) -> str:
    """sha256 of a file; of a folder (numbered frames): of its files' relative names and bytes;
    of a video held in two files (an MRAW and its header): of both, names and bytes."""
    digest = hashlib.sha256()
    for member in _members(path):
        if member is not path:
            name = member.relative_to(path) if path.is_dir() else member.name
            digest.update(str(name).encode() + b"\0")
        with open(member, "rb") as f:
            while chunk := f.read(block):
                digest.update(chunk)  # hashlib releases the GIL for large blocks
    return digest.hexdigest()


def _members(path: Path) -> list[Path]:
    """The files whose bytes a raw input is: a folder's files, a video's files, or the file."""
    if path.is_dir():
        return sorted(p for p in path.rglob("*") if p.is_file())
    return video_files(path)


def ingest_campaign(
    campaign_dir: Path,
    out_dir: Path,
    *,
    only: list[str] | None = None,
    force: bool = False,
    report: Callable[[RunOutcome], None] | None = None,
) -> list[RunOutcome]:
    """Ingest every run of a campaign (or those in ``only``).

    Parameters
    ----------
    report : callable, optional
        Called with each run's outcome as soon as it is known (progress output).
    """
    campaign_dir, out_dir = Path(campaign_dir), Path(out_dir)
    folders = campaign_runs(campaign_dir, exclude=out_dir)
    check_writable(out_dir, ("runs",))
    remove_stale_temporaries(out_dir / "runs")
    outcomes: list[RunOutcome] = []
    # a broken campaign.toml fails every run, each with the message
    defaults, broken = isolated(lambda: load_campaign_defaults(campaign_dir), stage="ingest", run_id="campaign",
                                out_dir=out_dir)
    if only is not None:
        unknown = sorted(set(only) - {p.name for p in folders})
        folders = [p for p in folders if p.name in only]
        outcomes += [RunOutcome(r, "failed", f"no run folder {r!r} in {campaign_dir}") for r in unknown]
    for folder in folders:
        start = time.perf_counter()
        outcome, error = (None, broken) if broken else isolated(
            lambda folder=folder: ingest_run(load_run_manifest(folder, campaign_dir, defaults), out_dir, force=force),
            stage="ingest", run_id=folder.name, out_dir=out_dir)
        outcome = outcome or RunOutcome(folder.name, "failed", error)
        outcome.seconds = time.perf_counter() - start
        outcomes.append(outcome)
        if report:
            report(outcome)
    return outcomes


def ingest_run(manifest: Manifest, out_dir: Path, *, force: bool = False) -> RunOutcome:
    """Ingest one run whose manifest is loaded; skip it when its inputs are unchanged."""
    target = run_path(out_dir, manifest.run_id)
    old_fingerprint, old_sources = read_fingerprint(target) if target.exists() else (None, {})
    specs = [LogSpec.from_manifest(entry, i) for i, entry in enumerate(manifest.logs)]
    paths = {spec.name: manifest.resolve(spec.file, f"{spec.field}.file") for spec in specs}
    for spec in specs:
        if not paths[spec.name].is_file():
            raise InputError(manifest.display_path, f"{spec.field}.file", f"{spec.file!r} not found in the run folder")

    video = manifest.data.get("video")
    video_path = manifest.resolve(video["file"], "video.file") if video else None
    with ThreadPoolExecutor(max_workers=2) as pool:  # sha256 of the raw files, in the background
        pending = {spec.name: _source_of(spec.name, spec.file, paths[spec.name], old_sources.get(spec.name), pool) for spec in specs}
        if video_path is not None and video_path.exists():
            pending[VIDEO_SOURCE] = _source_of(VIDEO_SOURCE, video["file"], video_path, old_sources.get(VIDEO_SOURCE), pool)
        if old_fingerprint is not None and not force:
            fingerprint = _fingerprint(manifest, {n: s.result().sha256 for n, s in pending.items()})
            if fingerprint == old_fingerprint:
                return RunOutcome(manifest.run_id, "skipped", "unchanged inputs")
        logs, channels, flags, alignment = read_and_calibrate(manifest, specs, paths)
        video_result, video_error = _video(manifest, channels, flags, out_dir)
        run = Run(
            run_id=manifest.run_id,
            channels=channels,
            manifest=manifest.data,
            manifest_text=manifest.text,
            flags=flags,
            # where the run came from (read-only): the report finds the videos through it
            attrs={"time_zero": alignment, "campaign_dir": str(manifest.campaign_dir)},
        )
        if video_result is not None:
            run.tracks = video_result.tracks
            run.attrs["video"] = video_result.attrs()
        elif video_error:
            run.attrs["video_error"] = video_error

        def add_provenance(run: Run) -> None:  # called once the channel data are written
            for name, future in pending.items():
                source = future.result()
                if name in logs:
                    log = logs[name]
                    source.format, source.reader, source.header, source.flags = log.format, log.reader, log.header, list(log.flags)
                else:
                    source.format, source.reader = "video", reader_of(video_path)
                run.sources[name] = source
            run.attrs["input_fingerprint"] = _fingerprint(manifest, {n: s.sha256 for n, s in run.sources.items()})

        write_run(run, out_dir, before_provenance=add_provenance)
    summary = f"{len(logs)} logs, {len(channels)} channels" + (", video" if video_result else "")
    summary += f", flags: {', '.join(flags)}" if flags else ""
    if video_error:  # the sensors are ingested; the run still needs attention
        return RunOutcome(manifest.run_id, "partial", f"{summary}; video not analysed: {video_error}")
    return RunOutcome(manifest.run_id, "done", summary)


def _video(manifest: Manifest, channels, flags: list[str], out_dir: Path | None = None):
    """The run's video analysis, or why there is none (flags ``no_video``, ``video_failed``).

    Whatever fails in the analysis (a bad video, an OS error, a defect) loses the video only,
    never the sensor records."""
    if manifest.video_error:  # a [video] table the manifest check set aside
        flags.append("video_failed")
        return None, manifest.video_error
    if "video" not in manifest.data:
        flags.append("no_video")
        return None, ""
    from pipeline.video.analysis import analyse_run_video

    result, error = isolated(lambda: analyse_run_video(manifest, channels), stage="video",
                             run_id=manifest.run_id, out_dir=out_dir)
    if error:
        flags.append("video_failed")
        return None, error
    flags += [f for f in result.flags if f not in flags]
    return result, ""


def read_and_calibrate(manifest: Manifest, specs: list[LogSpec] | None = None, paths: dict[str, Path] | None = None):
    """Read a run's logs and calibrate and align its sensors.

    Returns
    -------
    logs : dict of str to RawLog
        As read (their channel values are consumed by calibration).
    channels : dict of str to Channel
    flags : list of str
        Calibration's flags and the logs' own.
    alignment : dict
        Per log, the time-zero rule (see :func:`calibrate_logs`).
    """
    specs = specs or [LogSpec.from_manifest(entry, i) for i, entry in enumerate(manifest.logs)]
    paths = paths or {spec.name: manifest.resolve(spec.file, f"{spec.field}.file") for spec in specs}
    logs = _read_logs(manifest, specs, paths)
    channels, flags, alignment = calibrate_logs(
        manifest.sensors, logs, manifest.display_path, {s.name: s.file for s in specs}, manifest.log_clocks()
    )
    for log in logs.values():
        flags += [f for f in log.flags if f not in flags]
    return logs, channels, flags, alignment


def _read_logs(manifest: Manifest, specs: list[LogSpec], paths: dict[str, Path]) -> dict[str, RawLog]:
    """Every log of a run, read; errors name the file relative to the campaign."""
    logs = {}
    for spec in specs:
        shown = f"{manifest.run_dir.name}/{spec.file}"
        try:
            log = read_log(paths[spec.name], spec)
        except InputError as exc:
            raise InputError(shown, exc.field, exc.message) from None
        if "truncated" in log.flags and not spec.allow_truncated:
            raise InputError(
                shown,
                "",
                f"file is truncated ({_truncation_text(log.header)}); "
                f"set {spec.field}.allow_truncated = true to keep its complete part",
            )
        logs[spec.name] = log
    return logs


def _truncation_text(header: dict) -> str:
    info = header.get("truncated")
    if isinstance(info, dict) and "declared_bytes" in info:
        return f"its last segment declares {info['declared_bytes']} bytes, the file has {info['file_bytes']}"
    return "incomplete final segment"


class _Done(Future):
    """A future already holding its result (a source whose recorded hash is still valid)."""

    def __init__(self, value):
        super().__init__()
        self.set_result(value)


def _source_of(name: str, file: str, path: Path, old: Source | None, pool: ThreadPoolExecutor) -> Future:
    size, mtime = _size_and_mtime(path)

    def make(sha: str) -> Source:
        return Source(name=name, file=file, sha256=sha, size_bytes=size, mtime_ns=mtime)

    if old is not None and old.size_bytes == size and old.mtime_ns == mtime and old.file == file:
        return _Done(make(old.sha256))
    return pool.submit(lambda: make(sha256_file(path)))


def _size_and_mtime(path: Path) -> tuple[int, int]:
    """Size and newest mtime of a file, or of every file in a folder of frames."""
    stats = [p.stat() for p in _members(path)]
    return sum(s.st_size for s in stats), max((s.st_mtime_ns for s in stats), default=0)


def _fingerprint(manifest: Manifest, hashes: dict[str, str]) -> str:
    text = json.dumps(
        {
            "manifest": fingerprint_view(manifest.data),
            "sources": hashes,
            "package_version": __version__,
            "ingest_options": INGEST_OPTIONS_VERSION,
        },
        sort_keys=True,
    )
    return hashlib.sha256(text.encode()).hexdigest()
