"""Rows of a test-log table made into run folders (``pipeline campaign from-table``).

Each row is laid over a deep copy of the template (the row wins), its files are found, and its
run.toml is validated by :func:`pipeline.manifest.load_run_manifest` in a scratch campaign of
empty stand-in files, every row before anything is written. The campaign is then written in a
hidden folder beside CAMPAIGN and renamed into place: a bad row or Ctrl-C leaves nothing.
Rules and reasons: docs/campaign_table.md.
"""
from __future__ import annotations

import copy
import os
import re
import shutil
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import raw_schema
from pipeline.campaign_table import (
    FILE_MODES,
    FORMAT_OPTIONS,
    MISSING,
    NAMED,
    Column,
    Table,
    convert,
    is_empty,
    names_in,
    parse_columns,
    read_table,
    split_path,
)
from pipeline.errors import InputError, ManifestError, UsageError

#: the video cell of a run without video (the template's [video] is left out)
NO_VIDEO = "none"


@dataclass
class RunPlan:
    """One row made into a run: its manifest, its files and which column gave which field."""

    row: int
    run_id: str
    data: dict[str, Any]
    files: dict[str, Path]  # name in the run folder -> source file or folder
    fields: dict[str, str] = field(default_factory=dict)  # manifest field -> column header


# --- rows to runs --------------------------------------------------------------------------------


def load_template(path: Path | None) -> dict[str, Any]:
    """The template run.toml as TOML values ({} without one)."""
    if path is None:
        return {}
    from pipeline.toml_files import load_toml

    if not Path(path).is_file():
        raise UsageError(f"template {path}: no such file")
    data, _ = load_toml(Path(path), str(path))
    if data.get("schema") == "flume-campaign/1":  # a campaign.toml serves as well: its own
        run_fields = raw_schema.load("flume-run-1")["properties"]  # tables are not run fields
        data = {k: v for k, v in data.items() if k in run_fields}
    return data


def plan_runs(table: Table, template: dict[str, Any]) -> list[RunPlan]:
    """Every row as a :class:`RunPlan`; the first bad cell, duplicate or missing file is raised."""
    display = str(table.path)
    columns = parse_columns(table.headers, display)
    plans, ids = [], {}
    for number, cells in table.rows:
        plan = _plan_row(number, cells, columns, template, table.path)
        if plan.run_id in ids:
            raise InputError(display, f"row {number}, column 'run_id'",
                             f"run id {plan.run_id!r} is also in row {ids[plan.run_id]}")
        ids[plan.run_id] = number
        plans.append(plan)
    if not plans:
        raise InputError(display, "", "no rows: nothing to make a campaign of")
    return plans


def _plan_row(number, cells, columns, template, table_path: Path) -> RunPlan:
    display = str(table_path)
    values: dict[str, tuple[Column, Any]] = {}
    for column in columns:
        try:
            value = convert(cells[column.index], column) if column.kind == "field" else (
                MISSING if is_empty(cells[column.index]) else cells[column.index])
        except ValueError as exc:
            raise InputError(display, f"row {number}, column {column.header!r}", str(exc)) from None
        if value is not MISSING:
            values[".".join(column.path) if column.kind == "field" else column.kind] = (column, value)
    if "run_id" not in values:
        raise InputError(display, f"row {number}, column 'run_id'", "empty: every row needs its run id")
    run_id = values["run_id"][1]
    pattern = raw_schema.load("flume-run-1")["properties"]["run_id"]["pattern"]
    if not re.match(pattern, run_id) or len(run_id) > 200:
        raise InputError(display, f"row {number}, column 'run_id'", f"{run_id!r} is not a run id: "
                         "letters, digits, '_', '.' and '-', starting with a letter or digit")
    where = f"row {number} (run {run_id})"

    data = copy.deepcopy(template)
    data["schema"] = "flume-run/1"
    row_fields = {key: v for key, (c, v) in values.items() if c.kind == "field"}
    for name in NAMED:
        _row_entries(data, name, values, row_fields, display, number)
    if "logs" in values and "sensors" not in values and "sensors" in data:
        # a log the row leaves out takes the template's sensors on it along
        kept = {log.get("name") for log in data.get("logs", [])}
        data["sensors"] = [s for s in data["sensors"] if s.get("log") in kept]
    if str(row_fields.get("video.file", "")).lower() == NO_VIDEO:  # a test filmed by no camera
        others = [values[k][0].header for k in row_fields if k.startswith("video.") and k != "video.file"]
        if others:
            raise InputError(display, f"row {number}, column {others[0]!r}",
                             f"gives a video field, but column {values['video.file'][0].header!r} "
                             f"says {NO_VIDEO!r}")
        del row_fields["video.file"]
        data.pop("video", None)
    for key, value in row_fields.items():
        path = split_path(key)
        if path[0] in NAMED:
            entry = next(e for e in data[path[0]] if e.get("name") == path[1])
            given = {split_path(k)[2] for k in row_fields if split_path(k)[:2] == path[:2]}
            _set_option(entry, path[2], value, given)
            continue
        target = data
        for part in path[:-1]:
            target = target.setdefault(part, {})
            if not isinstance(target, dict):
                raise InputError(display, where, f"the template's {part} is not a table")
        target[path[-1]] = value
    barrier = data.get("barrier", {})
    if row_fields.get("barrier.type") == "check":  # a check dam has no slit, whatever the template's
        for key in ("slit_width_m", "n_slits"):
            if f"barrier.{key}" not in row_fields:
                barrier.pop(key, None)

    files = _row_files(data, values, table_path, number, where)
    fields = {}
    for column, _ in values.values():
        if column.kind == "field":
            fields[_manifest_field(data, column.path)] = column.header
        elif column.kind in NAMED:
            fields[column.kind] = column.header
    return RunPlan(number, run_id, data, files, fields)


def _row_entries(data, name: str, values, row_fields, display: str, number: int) -> None:
    """The row's logs or sensors: the template's, or those its list column names, plus any
    entry its ``<name>.<entry>.*`` columns give that the template lacks."""
    entries = [dict(e) for e in data.get(name, []) if isinstance(e, dict)]
    by_name = {e.get("name"): e for e in entries}
    given = list(dict.fromkeys(split_path(k)[1] for k in row_fields if split_path(k)[0] == name))
    if name in values:
        listed = names_in(values[name][1])
        for entry_name in listed:
            if entry_name not in by_name and entry_name not in given:
                raise InputError(display, f"row {number}, column {values[name][0].header!r}",
                                 f"{entry_name!r} is neither in the template's {name} nor given "
                                 f"by a {name}.{entry_name}.* column")
        for entry_name in given:
            if entry_name not in listed:
                header = next(c.header for k, (c, _) in values.items()
                              if c.kind == "field" and split_path(k)[:2] == (name, entry_name))
                raise InputError(display, f"row {number}, column {header!r}",
                                 f"gives {name} entry {entry_name!r}, which this row's "
                                 f"{values[name][0].header} column leaves out")
        entries = [by_name.get(n) or {"name": n} for n in listed]
    else:
        entries += [{"name": n} for n in given if n not in by_name]
    if entries or name in data:  # no empty list the template did not have: "missing" reads better
        data[name] = entries


def _set_option(entry: dict, key: str, value: Any, given: set[str]) -> None:
    if key == "file" and "file" in entry and Path(str(entry["file"])).suffix.lower() != Path(value).suffix.lower():
        # the template's reader options are for its file's format, not this one's
        for option in FORMAT_OPTIONS:
            if option not in given:
                entry.pop(option, None)
    if key in ("time_column", "sample_rate_hz"):  # a log has one or the other
        other = "sample_rate_hz" if key == "time_column" else "time_column"
        if other not in given:
            entry.pop(other, None)
    entry[key] = value


def _row_files(data, values, table_path: Path, number: int, where: str) -> dict[str, Path]:
    """Every log's and the video's source, renamed in the manifest to its name in the run folder."""
    display = str(table_path)
    base = table_path.resolve().parent
    folder = values.get("folder")
    if folder is not None:
        base = base / str(folder[1]).strip()
        if not base.is_dir():
            raise InputError(display, f"row {number}, column 'folder'",
                             f"{folder[1]!r} is not a folder (relative to {table_path.resolve().parent})")
    targets = [(f"logs.{log.get('name')}.file", log) for log in data.get("logs", [])]
    if isinstance(data.get("video"), dict):
        targets.append(("video.file", data["video"]))
    files: dict[str, Path] = {}
    for key, table in targets:
        given = values.get(key)
        column = given[0].header if given else "folder"
        if given is None and (folder is None or "file" not in table):
            what = "the video" if key == "video.file" else f"log {key.split('.')[1]!r}"
            hint = "video" if key == "video.file" else f"log_{key.split('.')[1]}"
            raise InputError(display, where, f"no file for {what}: give it in a {hint} column "
                             "(or the row's folder holding the template's file name)")
        name = str(given[1] if given else table["file"])
        source = Path(os.path.normpath(base / name))  # "frames/." is the folder "frames"
        if not source.exists():
            raise InputError(display, f"row {number}, column {column!r}",
                             f"file {name!r} not found (looked for {source})")
        if source.name in files or source.name == "run.toml":
            raise InputError(display, f"row {number}, column {column!r}",
                             f"{source.name!r} is the name of another file of the run; rename one")
        files[source.name] = source
        table["file"] = source.name
    return files


def _manifest_field(data, path: tuple[str, ...]) -> str:
    """A column's field as the manifest loader names it (``sensors[3].gain``)."""
    if path[0] in NAMED:
        names = [e.get("name") for e in data.get(path[0], [])]
        if path[1] in names:
            return f"{path[0]}[{names.index(path[1])}].{path[2]}"
        return f"{path[0]}.{path[1]}.{path[2]}"
    return ".".join(path)


# --- writing the campaign ------------------------------------------------------------------------


def write_campaign(plans: list[RunPlan], out: Path, table_path: Path, *, files: str = "link",
                   template: Path | None = None, campaign_files: list[Path] = ()) -> None:
    """Validate every run, then write CAMPAIGN in a hidden folder beside it and rename it in.

    ``campaign_files`` (a campaign.toml, a calibrations.toml) are copied to CAMPAIGN's top and
    take part in the validation, as they will in every later command.
    """
    import tomli_w

    from pipeline.manifest import CAMPAIGN_FILE, load_campaign_defaults, load_run_manifest

    out = Path(out)
    if files not in FILE_MODES:
        raise UsageError(f"--files must be one of {', '.join(FILE_MODES)}, not {files!r}")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"{out} exists and is not an empty folder: give a new one (nothing is overwritten)")
    tops = {}
    for path in map(Path, campaign_files):
        if not path.is_file():
            raise UsageError(f"--campaign-file {path}: no such file")
        if path.name in tops or path.name in {plan.run_id for plan in plans}:
            raise UsageError(f"--campaign-file {path}: another file or run of the campaign is named {path.name!r}")
        tops[path.name] = path
    texts = {}
    for plan in plans:
        source = f"row {plan.row} of {table_path.name}" + (f" over {Path(template).name}" if template else "")
        texts[plan.run_id] = f"# written by `pipeline campaign from-table` from {source}\n" + tomli_w.dumps(plan.data)
    with tempfile.TemporaryDirectory(prefix="campaign-check-") as scratch:
        for name, path in tops.items():
            shutil.copy(path, Path(scratch) / name)
        try:
            defaults = load_campaign_defaults(Path(scratch))
        except ManifestError as exc:  # named as the user knows it
            raise InputError(tops.get(CAMPAIGN_FILE, CAMPAIGN_FILE), exc.field, exc.message) from None
        for plan in plans:  # empty stand-ins for the raw files: the loader only looks them up
            run_dir = Path(scratch) / plan.run_id
            run_dir.mkdir()
            for name, source in plan.files.items():
                (run_dir / name).mkdir() if source.is_dir() else (run_dir / name).touch()
            (run_dir / "run.toml").write_text(texts[plan.run_id], encoding="utf-8")
            try:
                manifest = load_run_manifest(run_dir, Path(scratch), defaults=defaults)
            except ManifestError as exc:
                if Path(exc.file).name in tops:  # calibrations.toml, say: not the row's fault
                    raise InputError(tops[Path(exc.file).name], exc.field, exc.message) from None
                raise _row_error(exc, plan, table_path, template) from None
            if manifest.video_error:  # ingest would drop such a [video]; a new campaign must not
                display, _, rest = manifest.video_error.partition(": ")
                field, _, message = rest.partition(": ")
                raise _row_error(ManifestError(display, field, message), plan, table_path, template)
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
        staging = Path(tempfile.mkdtemp(prefix=f".{out.name}.", suffix=".partial", dir=out.parent))
    except OSError as exc:
        raise UsageError(f"{out}: cannot be written ({exc.strerror or exc})") from None
    try:
        for name, path in tops.items():
            shutil.copy(path, staging / name)
        for plan in plans:
            run_dir = staging / plan.run_id
            run_dir.mkdir()
            for name, source in plan.files.items():
                _place(source, run_dir / name, files)
            (run_dir / "run.toml").write_text(texts[plan.run_id], encoding="utf-8")
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(staging, 0o777 & ~umask)  # mkdtemp's folder is private; a campaign is not
        if out.exists():
            out.rmdir()  # empty, checked above
        os.rename(staging, out)
    except BaseException:  # Ctrl-C or a full disk: no half-written campaign stays behind
        shutil.rmtree(staging, ignore_errors=True)
        raise


def _place(source: Path, target: Path, mode: str) -> None:
    def link_or_copy(src, dst):
        if mode == "link":
            try:
                os.link(src, dst)
                return dst
            except OSError:  # another file system, a share without hard links
                pass
        return shutil.copy2(src, dst)

    if source.is_dir():  # a folder of numbered frames
        shutil.copytree(source, target, copy_function=link_or_copy)
    else:
        link_or_copy(source, target)


def _row_error(exc: ManifestError, plan: RunPlan, table_path: Path, template: Path | None) -> InputError:
    """A manifest problem as the row and column that caused it (or the template's field)."""
    for key, header in sorted(plan.fields.items(), key=lambda kv: -len(kv[0])):
        # a logs / sensors list column answers for the list, not for the template's entries in it
        if exc.field == key or (key not in NAMED and exc.field.startswith((key + ".", key + "["))):
            return InputError(table_path, f"row {plan.row}, column {header!r}", f"{exc.field}: {exc.message}")
    origin = f"from the template {template}" if template else "no template was given"
    return InputError(table_path, f"row {plan.row} (run {plan.run_id})",
                      f"{exc.field or '(top level)'}: {exc.message} (not in the table; {origin})")


def campaign_from_table(table: Path, out: Path, *, template: Path | None = None,
                        files: str = "link", campaign_files: list[Path] = ()) -> list[RunPlan]:
    """Read TABLE, build and validate every run over TEMPLATE, write CAMPAIGN OUT (all or nothing)."""
    if files not in FILE_MODES:
        raise UsageError(f"--files must be one of {', '.join(FILE_MODES)}, not {files!r}")
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UsageError(f"{out} exists and is not an empty folder: give a new one (nothing is overwritten)")
    plans = plan_runs(read_table(table), load_template(template))
    write_campaign(plans, out, Path(table), files=files, template=template,
                   campaign_files=campaign_files)
    return plans
