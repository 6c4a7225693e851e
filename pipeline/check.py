"""A dry run of ingest: what every run of a campaign needs, checked without writing anything.

``pipeline check CAMPAIGN`` (docs/check.md) reads each run's manifest as ingest does
(:func:`~pipeline.manifest.load_run_manifest`: schema, paths, cross-references), then, from
the headers only (``read_header`` of each reader: no sample is parsed):

* every log named in ``[[logs]]`` is present, readable and its header parses; a truncated
  TDMS file needs ``allow_truncated``;
* every sensor's channel is in its log (a trigger sensor's too), and that channel's sampling
  interval and duration are known and positive;
* barrier sensors (pressure and force) sit on the face, ``0 <= height_m < barrier.height_m``
  (reduce drops a sensor at or above the crest), at distinct heights listed from the lowest
  up (a reversed or repeated height is a typo more often than a layout);
* the video opens and its first frame is read (:func:`~pipeline.video.frames.open_frames`,
  nothing decoded beyond it), a folder holds enough frames for the background model, the
  markers give a well conditioned homography
  (:meth:`~pipeline.video.geometry.BedGeometry.from_markers`, the check ingest runs) and the
  depth station lies in view upstream of the barrier.

Every problem of a run is collected, each as ``file: field: message`` (a manifest's schema
problems stay on one line, as ingest reports them). A defect is ``internal error: ...`` for
its run alone; nothing is written (no OUT, no traceback file).
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeVar

from pipeline.errors import InputError, internal_error, isolated
from pipeline.ingest.log_spec import LogHeader, LogSpec
from pipeline.ingest.registry import read_log_header
from pipeline.manifest import Manifest, load_campaign_defaults, load_run_manifest
from pipeline.stages import campaign_runs

#: sensors on the barrier face, whose heights make the pressure profile (as reduce takes them)
BARRIER_KINDS = ("barrier_pressure", "barrier_force")
#: what check calls its stage (messages of defects)
STAGE = "check"

T = TypeVar("T")


@dataclass(frozen=True)
class Problem:
    """One thing a run cannot be ingested with, as ingest would name it."""

    file: str
    field: str
    message: str

    def __str__(self) -> str:
        return str(InputError(self.file, self.field, self.message)) if self.file else self.message


@dataclass
class RunCheck:
    """A run's check: its problems (none: ingest has what it needs)."""

    run_id: str
    problems: list[Problem] = field(default_factory=list)
    seconds: float = 0.0

    @property
    def ok(self) -> bool:
        return not self.problems

    def attempt(self, func: Callable[[], T], file: str = "", field: str = "") -> T | None:
        """``func()``, or None with its failure added as a problem: an :class:`InputError` as
        it reads, an OS error as its reason on ``file``/``field``, a defect as an internal
        error (no traceback written: check writes nothing)."""
        try:
            return func()
        except InputError as exc:
            self.problems.append(Problem(exc.file, exc.field, exc.message))
        except OSError as exc:
            self.problems.append(Problem(file or str(exc.filename or ""), field,
                                         exc.strerror or str(exc)))
        except Exception as exc:  # noqa: BLE001 - a defect fails this run's check alone
            self.problems.append(Problem("", "", internal_error(exc, stage=STAGE,
                                                                run_id=self.run_id, out_dir=None)))
        return None

    def add(self, file: str, field: str, message: str) -> None:
        self.problems.append(Problem(file, field, message))


def check_campaign(campaign_dir: Path, *, only: list[str] | None = None,
                   report: Callable[[RunCheck], None] | None = None) -> list[RunCheck]:
    """Check every run of a campaign (or those in ``only``); nothing is written.

    Raises
    ------
    UsageError
        The folder is no campaign (:func:`~pipeline.ingest.campaign.campaign_runs`).
    """
    campaign_dir = Path(campaign_dir)
    folders = campaign_runs(campaign_dir)
    # a broken campaign.toml fails every run, each with the message (as in ingest)
    defaults, broken = isolated(lambda: load_campaign_defaults(campaign_dir), stage=STAGE,
                                run_id="campaign", out_dir=None)
    results: list[RunCheck] = []
    if only is not None:
        unknown = sorted(set(only) - {p.name for p in folders})
        folders = [p for p in folders if p.name in only]
        for run_id in unknown:
            missing = Problem("", "", f"no run folder {run_id!r} in {campaign_dir}")
            results.append(RunCheck(run_id, [missing]))
            if report:
                report(results[-1])
    for folder in folders:
        start = time.perf_counter()
        if broken:
            result = RunCheck(folder.name, [Problem("", "", broken)])
        else:
            result, error = isolated(
                lambda folder=folder: check_run(folder, campaign_dir, defaults),
                stage=STAGE, run_id=folder.name, out_dir=None)
            result = result or RunCheck(folder.name, [Problem("", "", error)])
        result.seconds = time.perf_counter() - start
        results.append(result)
        if report:
            report(result)
    return results


def check_run(run_dir: Path, campaign_dir: Path,
              defaults: tuple[dict[str, Any], str] | None = None) -> RunCheck:
    """Check one run folder (module docstring); every problem found is in the result."""
    result = RunCheck(Path(run_dir).name)
    manifest = result.attempt(
        lambda: load_run_manifest(Path(run_dir), Path(campaign_dir), defaults))
    if manifest is None:
        return result
    if manifest.video_error:  # the [video] table's own schema problems, set aside by the manifest
        for part in manifest.video_error.split(f"; {manifest.display_path}: "):
            where, _, message = part.removeprefix(f"{manifest.display_path}: ").partition(": ")
            result.add(manifest.display_path, where, message)
    headers = {}
    for i, entry in enumerate(manifest.logs):
        spec = LogSpec.from_manifest(entry, i)
        headers[spec.name] = result.attempt(lambda spec=spec: _log_header(manifest, spec),
                                            f"{manifest.run_dir.name}/{spec.file}")
    result.attempt(lambda: _check_sensors(manifest, headers, result))
    result.attempt(lambda: _check_heights(manifest, result))
    if "video" in manifest.data:
        result.attempt(lambda: _check_video(manifest, result))
    return result


def _log_header(manifest: Manifest, spec: LogSpec) -> LogHeader:
    """A log's header, its errors naming the file as ingest names it (``R1/daq.csv``)."""
    path = manifest.resolve(spec.file, f"{spec.field}.file")
    if not path.is_file():
        raise InputError(manifest.display_path, f"{spec.field}.file",
                         f"{spec.file!r} not found in the run folder")
    shown = f"{manifest.run_dir.name}/{spec.file}"
    with path.open("rb") as f:  # readable at all (permissions): an OS error names it
        f.read(1)
    try:
        header = read_log_header(path, spec)
    except InputError as exc:
        raise InputError(shown, exc.field, exc.message) from None
    if "truncated" in header.flags and not spec.allow_truncated:
        raise InputError(shown, "", f"file is truncated (incomplete final segment); set "
                                    f"{spec.field}.allow_truncated = true to keep its "
                                    "complete part")
    return header


def _check_sensors(manifest: Manifest, headers: dict[str, LogHeader | None],
                   result: RunCheck) -> None:
    """Each sensor's channel in its log, with a known, positive sampling interval and duration."""
    files = {log["name"]: log["file"] for log in manifest.logs}
    for i, sensor in enumerate(manifest.sensors):
        header = headers.get(sensor["log"])
        if header is None:  # the log itself failed, and is reported
            continue
        channel = header.channels.get(sensor["channel"])
        if channel is None:
            have = list(header.channels)
            names = ", ".join(map(repr, have[:12])) + (", ..." if len(have) > 12 else "")
            result.add(manifest.display_path, f"sensors[{i}].channel",
                       f"{sensor['channel']!r} is not a channel of {files[sensor['log']]} "
                       f"(it has: {names})")
            continue
        shown = f"{manifest.run_dir.name}/{files[sensor['log']]}"
        if not channel.dt_s > 0:
            result.add(shown, channel.name, f"sampling interval {channel.dt_s!r} s is not positive")
        elif channel.duration_s is None:
            result.add(shown, channel.name, "its header does not tell how long the record lasts")
        elif not channel.duration_s > 0:
            result.add(shown, channel.name, f"the record lasts {channel.duration_s:g} s: "
                                            "it needs two samples or more")


def _check_heights(manifest: Manifest, result: RunCheck) -> None:
    """Barrier sensors on the face, at distinct heights listed from the lowest up."""
    top = float(manifest.data["barrier"]["height_m"])
    below: tuple[int, str, float] | None = None  # the last barrier sensor listed
    for i, sensor in enumerate(manifest.sensors):
        if sensor["kind"] not in BARRIER_KINDS:
            continue
        field_ = f"sensors[{i}].height_m"
        if "height_m" not in sensor:
            result.add(manifest.display_path, field_, "a barrier sensor needs its centre height "
                                                      "on the face")
            continue
        height = float(sensor["height_m"])
        if not 0.0 <= height < top:
            result.add(manifest.display_path, field_, f"{height:g} m is not on the barrier face: "
                       f"0 <= height_m < barrier.height_m = {top:g} m")
        if below is not None and height <= below[2]:
            j, name, other = below
            if height == other:
                message = (f"{height:g} m is also the height of sensors[{j}] ({name!r}); each "
                           "barrier sensor needs its own height")
            else:
                message = (f"{height:g} m is below sensors[{j}] ({name!r}, {other:g} m), listed "
                           "before it: barrier sensors are listed from the lowest up (a reversed "
                           "or mistyped height?)")
            result.add(manifest.display_path, field_, message)
        below = (i, sensor["name"], height)


def _check_video(manifest: Manifest, result: RunCheck) -> None:
    """The video opens (one frame read) with enough frames, its markers fit a well conditioned
    homography in its frame, the depth station lies in view and a mask's polygons are valid."""
    from pipeline.video.analysis import view_of
    from pipeline.video.frames import open_frames
    from pipeline.video.geometry import BedGeometry
    from pipeline.video.segment import mask_cells
    from pipeline.video.track import BACKGROUND_FRAMES, analysis_grid

    video = manifest.data["video"]
    shown = f"{manifest.run_dir.name}/{video['file']}"
    # with the manifest's fps, as the analysis opens it (a stack's times, an MRAW's rate)
    source = result.attempt(lambda: open_frames(manifest.resolve(video["file"], "video.file"),
                                                file=shown, fps=float(video["fps"])),
                            shown, "video.file")
    if source is not None:
        # a video container's count is an estimate (1 when implausible); the others' are exact
        if len(source) < BACKGROUND_FRAMES and (source.kind != "video" or len(source) > 1):
            result.add(shown, "video.file", f"only {len(source)} frames; at least "
                                            f"{BACKGROUND_FRAMES} are needed for the background")
        geometry = result.attempt(lambda: BedGeometry.from_markers(
            video["markers"], source.shape, file=manifest.display_path,
            camera_matrix=video.get("camera_matrix"), distortion=video.get("distortion")))
    view = result.attempt(lambda: view_of(manifest))  # the analysis's own rule for the station
    if source is not None and geometry is not None and view is not None and video.get("mask"):
        # the mask's polygons on the grid the tracker uses, checked as the analysis checks them
        x_view, z_top, x_barrier, x_station = view
        result.attempt(lambda: mask_cells(analysis_grid(geometry, x_view, z_top, x_barrier, x_station),
                                          video["mask"], geometry.frame_shape,
                                          file=manifest.display_path))
