"""Run manifests: load ``run.toml`` (and ``campaign.toml`` defaults), merge, validate.

A manifest is TOML (stdlib :mod:`tomllib`) checked against the versioned JSON Schema files in
``raw_schema/`` (draft 2020-12), then against the rules a schema cannot state: the run id is the
folder name, sensors name existing logs, paths stay inside the campaign, a slit dam's slits fit
in the channel, every number is finite. Every problem is reported with the file and the field
path (``sensors[2].unit``); so is a file that cannot be read (permissions, a name too long).

Merging (README, input contract): ``campaign.toml`` supplies defaults for every run; tables merge key
by key with the run winning; arrays (``[[logs]]``, ``[[sensors]]``, ``markers``) are replaced
whole by the run's own, because merging lists of channels item by item is never what a lab means.
"""
from __future__ import annotations

import copy
import datetime as dt
import os
import re
import zoneinfo
from dataclasses import dataclass
from pathlib import Path, PurePosixPath, PureWindowsPath
from typing import Any

from pipeline.calibrations import resolve_serials
from pipeline.errors import ManifestError
from pipeline.toml_files import (
    Problems,
    exists,
    json_values,
    load_toml,
    os_reason,
    schema_problems,
    value_problems,
)

RUN_SCHEMA = "flume-run-1"
CAMPAIGN_SCHEMA = "flume-campaign-1"
RUN_FILE = "run.toml"
CAMPAIGN_FILE = "campaign.toml"
# keys of campaign.toml that describe the campaign itself and are not run defaults
_CAMPAIGN_ONLY = ("schema", "campaign", "model")



#: a fixed offset from UTC: "+01:00", "-0530", "UTC+02:00"
_OFFSET = re.compile(r"^(?:UTC|GMT)?([+-])(\d{2}):?(\d{2})$(?!\n)")
#: the widest offsets in use (UTC-12:00 to UTC+14:00)
_OFFSET_RANGE_H = (-12, 14)


def parse_time_zone(text: str) -> dt.tzinfo:
    """The zone a manifest's ``time_zone`` names: an IANA name (``"Europe/Zurich"``, read by
    :mod:`zoneinfo`, daylight saving included), ``"UTC"``, or a fixed offset (``"+01:00"``).

    Raises
    ------
    ValueError
        With what was expected.
    """
    if text in ("UTC", "Z"):
        return dt.UTC
    if match := _OFFSET.match(text):
        sign, hours, minutes = match.groups()
        offset = dt.timedelta(hours=int(hours), minutes=int(minutes)) * (-1 if sign == "-" else 1)
        low, high = _OFFSET_RANGE_H
        if int(minutes) >= 60 or not dt.timedelta(hours=low) <= offset <= dt.timedelta(hours=high):
            raise ValueError(f"{text!r} is not an offset from UTC between {low:+03d}:00 and {high:+03d}:00")
        return dt.timezone(offset)
    try:
        return zoneinfo.ZoneInfo(text)
    except (zoneinfo.ZoneInfoNotFoundError, ValueError, OSError):  # OSError: "Europe" is a folder
        raise ValueError(f"{text!r} is neither an IANA time zone (e.g. 'Europe/Zurich') nor an "
                         f"offset from UTC (e.g. '+01:00')") from None


@dataclass(frozen=True)
class LogClock:
    """The zone of the local times a log's file states (an LVM header's Date and Time), as the
    manifest gives it: the log's ``time_zone``, else the run's (or campaign's) ``time_zone``.

    ``field`` is where to set it: the log's own field, so that a message can name it.
    """

    zone: dt.tzinfo | None
    field: str


@dataclass
class Manifest:
    """A run's validated, merged manifest.

    Attributes
    ----------
    data : dict
        The merged manifest; TOML datetimes as ISO 8601 strings.
    text : str
        The TOML text as found: campaign.toml (when present) then run.toml.
    """

    run_id: str
    path: Path  # the run.toml
    campaign_dir: Path
    data: dict[str, Any]
    text: str
    video_error: str = ""  # why a [video] table was set aside (the sensors are still used)

    @property
    def run_dir(self) -> Path:
        return self.path.parent

    @property
    def display_path(self) -> str:
        """The run.toml as a user knows it: relative to the campaign folder."""
        return _display(self.path, self.campaign_dir)

    def resolve(self, relative: str, field: str) -> Path:
        """The file a manifest path names (already checked to stay inside the campaign)."""
        return _safe_path(relative, self.run_dir, self.campaign_dir, self.display_path, field)

    @property
    def logs(self) -> list[dict[str, Any]]:
        return self.data["logs"]

    def log_clocks(self) -> dict[str, LogClock]:
        """Per log name, the zone of its file's local times (None when the manifest gives none)."""
        default = self.data.get("time_zone")
        clocks = {}
        for i, log in enumerate(self.logs):
            text = log.get("time_zone", default)
            clocks[log["name"]] = LogClock(parse_time_zone(text) if text else None, f"logs[{i}].time_zone")
        return clocks

    @property
    def sensors(self) -> list[dict[str, Any]]:
        return self.data["sensors"]


def load_campaign_defaults(campaign_dir: Path) -> tuple[dict[str, Any], str]:
    """Validated defaults from ``campaign.toml`` (empty when the file is absent) and its text."""
    data, text = load_campaign_file(campaign_dir)
    return {k: v for k, v in data.items() if k not in _CAMPAIGN_ONLY}, text


def load_campaign_file(campaign_dir: Path) -> tuple[dict[str, Any], str]:
    """The whole validated ``campaign.toml``, its campaign-only tables (``[campaign]``,
    ``[model]``) too (empty when the file is absent), and its text."""
    path = campaign_dir / CAMPAIGN_FILE
    if not exists(path, CAMPAIGN_FILE):
        return {}, ""
    data, text = load_toml(path, CAMPAIGN_FILE)
    data = json_values(data)
    problems = Problems(CAMPAIGN_FILE)
    value_problems(data, problems)
    schema_problems(data, CAMPAIGN_SCHEMA, problems)
    _check_time_zone(data, "time_zone", problems)
    logs = data.get("logs")
    for i, log in enumerate(logs if isinstance(logs, list) else []):
        if isinstance(log, dict):
            _check_time_zone(log, f"logs[{i}].time_zone", problems)
    if "run_id" in data:
        problems.add("run_id", "a campaign cannot set run_id; each run.toml sets its own")
    problems.raise_if_any()
    return data, text


def load_run_manifest(
    run_dir: Path,
    campaign_dir: Path,
    defaults: tuple[dict[str, Any], str] | None = None,
) -> Manifest:
    """Load, merge and validate ``run_dir/run.toml``.

    Parameters
    ----------
    defaults : (dict, str), optional
        :func:`load_campaign_defaults` of the campaign, when already loaded.

    Raises
    ------
    ManifestError
        Naming ``<run>/run.toml``, the field path and what was expected.
    """
    campaign_dir = campaign_dir.resolve()
    # the run folder as the user gave it, not resolved: it may be a symlink to a share, and its
    # name (the run id) is the one the user sees in the campaign
    run_dir = Path(os.path.abspath(run_dir))
    if run_dir.parent.resolve() == campaign_dir:
        run_dir = campaign_dir / run_dir.name
    path = run_dir / RUN_FILE
    display = _display(path, campaign_dir)
    if not exists(path, display):
        raise ManifestError(display, "", f"run folder {run_dir.name!r} has no {RUN_FILE}")
    own, run_text = load_toml(path, display)
    base, campaign_text = defaults if defaults is not None else load_campaign_defaults(campaign_dir)
    data = merge_defaults(base, json_values(own))

    problems = Problems(display)
    value_problems(data, problems)
    schema_problems(data, RUN_SCHEMA, problems)
    video_error = _split_video_problems(data, problems, display)
    problems.raise_if_any()  # cross-checks below assume the schema holds
    _cross_check(data, run_dir, campaign_dir, display, problems)
    video_error = video_error or _split_video_problems(data, problems, display)
    problems.raise_if_any()
    # sensors that name a serial take their gain from calibrations.toml
    resolve_serials(data, campaign_dir, display)

    text = f"# --- {CAMPAIGN_FILE} ---\n{campaign_text}\n# --- {display} ---\n{run_text}" if campaign_text else run_text
    return Manifest(run_id=data["run_id"], path=path, campaign_dir=campaign_dir, data=data, text=text,
                    video_error=video_error)


def _split_video_problems(data: dict[str, Any], problems: Problems, display: str) -> str:
    """Take the problems of the ``[video]`` table out of ``problems``.

    A bad video table must not cost the run its sensor records: the table is dropped from
    ``data`` and its problems come back as one message for the run's ``video_failed`` flag.
    """
    mine = [(f, m) for f, m in problems.items if f == "video" or f.startswith("video.")]
    if not mine:
        return ""
    problems.items = [item for item in problems.items if item not in mine]
    data.pop("video", None)
    return "; ".join(f"{display}: {f}: {m}" for f, m in mine)


def merge_defaults(defaults: dict[str, Any], run: dict[str, Any]) -> dict[str, Any]:
    """Deep-merge ``run`` over ``defaults``: tables key by key, everything else replaced."""
    merged = copy.deepcopy(defaults)
    for key, value in run.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = merge_defaults(merged[key], value)
        else:
            merged[key] = copy.deepcopy(value)
    return merged


def _cross_check(data, run_dir: Path, campaign_dir: Path, display: str, problems: Problems) -> None:
    if data["run_id"] != run_dir.name:
        problems.add("run_id", f"{data['run_id']!r} differs from the run folder's name {run_dir.name!r}")

    _check_time_zone(data, "time_zone", problems)
    log_names = [log["name"] for log in data["logs"]]
    for i, log in enumerate(data["logs"]):
        _check_time_zone(log, f"logs[{i}].time_zone", problems)
        if log_names.index(log["name"]) != i:
            problems.add(f"logs[{i}].name", f"duplicate log name {log['name']!r}")
        _check_path(log["file"], run_dir, campaign_dir, display, f"logs[{i}].file", problems)
        if "time_column" in log and "sample_rate_hz" in log:
            problems.add(f"logs[{i}].time_column", "give time_column or sample_rate_hz, not both")
        if log.get("delimiter") is not None and log["delimiter"] == log.get("decimal", "."):
            problems.add(f"logs[{i}].delimiter", f"{log['delimiter']!r} is also the decimal separator")

    sensor_names = [s["name"] for s in data["sensors"]]
    triggers_per_log: dict[str, str] = {}
    for i, sensor in enumerate(data["sensors"]):
        if sensor_names.index(sensor["name"]) != i:
            problems.add(f"sensors[{i}].name", f"duplicate sensor name {sensor['name']!r}")
        if sensor["log"] not in log_names:
            problems.add(f"sensors[{i}].log", f"{sensor['log']!r} is not a [[logs]] name (logs: {log_names})")
        if sensor["kind"] == "trigger":
            if sensor["log"] in triggers_per_log:
                problems.add(
                    f"sensors[{i}].kind",
                    f"log {sensor['log']!r} already has trigger {triggers_per_log[sensor['log']]!r}; one per log",
                )
            triggers_per_log.setdefault(sensor["log"], sensor["name"])

    barrier, width = data["barrier"], data["flume"]["width_m"]
    if barrier["type"] == "check" and barrier.get("slit_width_m", 0) not in (0, 0.0):
        problems.add("barrier.slit_width_m", "a check dam has no slit: omit slit_width_m or set 0")
    if barrier["type"] == "slit" and barrier["n_slits"] * barrier["slit_width_m"] >= width:
        problems.add(
            "barrier.slit_width_m",
            f"n_slits * slit_width_m = {barrier['n_slits'] * barrier['slit_width_m']:g} m must be "
            f"less than flume.width_m = {width:g} m (open fraction B < 1)",
        )

    video = data.get("video")
    if video:
        _check_path(video["file"], run_dir, campaign_dir, display, "video.file", problems)
        trig = video.get("sync", {}).get("trigger_sensor")
        kinds = {s["name"]: s["kind"] for s in data["sensors"]}
        if trig is not None and kinds.get(trig) != "trigger":
            problems.add("video.sync.trigger_sensor", f"{trig!r} is not a sensor of kind 'trigger'")


def _check_time_zone(table: dict[str, Any], field: str, problems: Problems) -> None:
    if isinstance(table.get("time_zone"), str):  # another type is the schema's to report
        try:
            parse_time_zone(table["time_zone"])
        except ValueError as exc:
            problems.add(field, str(exc))


def _check_path(relative, run_dir, campaign_dir, display, field, problems: Problems) -> None:
    try:
        _safe_path(relative, run_dir, campaign_dir, display, field)
    except ManifestError as exc:
        problems.add(exc.field, exc.message)


def _safe_path(relative: str, run_dir: Path, campaign_dir: Path, display: str, field: str) -> Path:
    """Resolve a manifest path; absolute paths, '..' and escapes from the campaign are refused.

    A file must resolve inside the campaign folder or inside its run folder: a run folder that
    is itself a symlink (to a share) is the user's own choice of run, but a symlink from inside
    it to anywhere else is not. A path the file system cannot even look up (a name too long,
    a folder without permission, a symlink loop) is refused here, with its reason.
    """
    if PurePosixPath(relative).is_absolute() or PureWindowsPath(relative).is_absolute() or PureWindowsPath(relative).drive:
        raise ManifestError(display, field, f"{relative!r} is absolute; give a path relative to the run folder")
    if ".." in PurePosixPath(relative.replace("\\", "/")).parts:
        raise ManifestError(display, field, f"{relative!r} contains '..'; files must lie inside the campaign")
    try:
        resolved = (run_dir / relative).resolve()
        inside = resolved.is_relative_to(campaign_dir.resolve()) or resolved.is_relative_to(run_dir.resolve())
        exists(resolved, display, field, shown=relative)
    except (OSError, RuntimeError, ValueError) as exc:  # a symlink loop (Python < 3.13), a NUL
        raise ManifestError(display, field, f"{relative!r} cannot be looked up: {os_reason(exc)}") from None
    if not inside:
        raise ManifestError(display, field, f"{relative!r} resolves outside the campaign folder (a symlink?)")
    return resolved


def _display(path: Path, campaign_dir: Path) -> str:
    """``path`` relative to the campaign folder for messages; its last two parts if outside."""
    try:
        return str(path.relative_to(campaign_dir))
    except ValueError:
        return str(Path(path.parent.name) / path.name)
