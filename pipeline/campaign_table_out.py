"""A campaign back as a table (``pipeline campaign table``): one row per run folder.

The columns are those of :mod:`pipeline.campaign_table`, so the table (with a template made from
a run, :func:`template_text`) makes the campaign again with ``pipeline campaign from-table``:
``run_id``, every friendly column some run has a value for, each log's and the video's file
(``log_<name>``, ``video``: paths relative to the table's folder), ``logs`` / ``sensors`` when
runs have different ones, and a dotted column for every other field that differs between runs.
Values are the merged manifests' (campaign.toml under run.toml). Arrays are inline TOML.
"""
from __future__ import annotations

import copy
import csv
import io
import json
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from pipeline.atomic import replacing
from pipeline.campaign_table import FRIENDLY, NAMED, split_path
from pipeline.campaign_table_runs import NO_VIDEO
from pipeline.errors import InputError, UsageError

_BY_PATH = {dotted: name for name, dotted in FRIENDLY.items()}
#: per-run fields a template made from one run leaves out (the rows give them)
PER_RUN = ("run_id", "date", "notes")
_ABSENT = object()


@dataclass
class CampaignTable:
    headers: list[str]
    rows: list[list[Any]]  # None where a run has no value
    template: dict[str, Any]  # the first run's merged manifest without its per-run fields
    #: what from-table would not give back from this table and template (fields, by run)
    not_carried: list[str] = field(default_factory=list)


def flatten(data: dict[str, Any]) -> dict[str, Any]:
    """A manifest as ``{dotted path: value}``: logs and sensors by name, arrays whole."""
    out: dict[str, Any] = {}

    def walk(table: dict[str, Any], prefix: str) -> None:
        for key, item in table.items():
            path = f"{prefix}.{key}" if prefix else key
            if isinstance(item, dict):
                walk(item, path)
            elif not prefix and key in NAMED and isinstance(item, list):
                out[key] = " ".join(entry["name"] for entry in item)
                for entry in item:
                    out.update({f"{key}.{entry['name']}.{k}": v for k, v in entry.items() if k != "name"})
            else:
                out[path] = item

    walk(data, "")
    out.pop("schema", None)
    return out


def header_of(path: str) -> str:
    parts = split_path(path)
    if parts[0] == "logs" and len(parts) == 3 and parts[2] == "file":
        return f"log_{parts[1]}"
    return _BY_PATH.get(path, path)


def campaign_table(campaign_dir: Path, table_dir: Path) -> CampaignTable:
    """The table of a campaign's runs; file paths relative to ``table_dir``."""
    from pipeline.manifest import load_campaign_defaults, load_run_manifest, merge_defaults
    from pipeline.stages import campaign_runs
    from pipeline.toml_files import json_values, load_toml

    campaign_dir = Path(campaign_dir)
    defaults = load_campaign_defaults(campaign_dir)
    manifests = [load_run_manifest(d, campaign_dir, defaults) for d in campaign_runs(campaign_dir)]
    # the lab's inputs, merged but not resolved: a sensor's serial stays a serial, not the gain
    # the campaign's calibrations give it on the run's date
    inputs = [merge_defaults(defaults[0], json_values(load_toml(m.path, m.display_path)[0])) for m in manifests]
    flats = []
    for manifest, data in zip(manifests, inputs, strict=True):
        flat = flatten(data)
        for key in flat:
            if key == "video.file" or (key.startswith("logs.") and key.endswith(".file")):
                flat[key] = _relative(manifest.path.parent / flat[key], Path(table_dir))
        flats.append(flat)
    order = list(dict.fromkeys(k for flat in flats for k in flat))

    def differs(key: str) -> bool:
        return len({json.dumps(f.get(key, _ABSENT), default=repr) for f in flats}) > 1

    friendly = [FRIENDLY[n] for n in FRIENDLY if FRIENDLY[n] in order and n not in ("video",)]
    files = [k for k in order if k.startswith("logs.") and k.endswith(".file")]
    files += ["video.file"] if "video.file" in order else []
    if "video.file" in order:  # a run without video says so, else the template's would stand
        for flat in flats:
            flat.setdefault("video.file", NO_VIDEO)
    lists = [k for k in NAMED if k in order and differs(k)]
    chosen = list(dict.fromkeys(friendly + files + lists))
    chosen += [k for k in order if k not in chosen and k not in NAMED and differs(k)]
    rows = [[flat.get(k) for k in chosen] for flat in flats]
    template = {k: v for k, v in inputs[0].items() if k not in PER_RUN}
    table = CampaignTable([header_of(k) for k in chosen], rows, template)
    table.not_carried = _not_carried(table, inputs, Path(table_dir))
    return table


def _not_carried(table: CampaignTable, inputs: list[dict[str, Any]], table_dir: Path) -> list[str]:
    """Make the runs again from the table, in memory, and say where they differ: a field absent
    from a run but present in the template, outside the rules that drop one, comes back."""
    from pipeline.campaign_table import Table
    from pipeline.campaign_table_runs import plan_runs
    from pipeline.toml_files import json_values

    rows = [(number, row) for number, row in enumerate(table.rows, start=2)]
    try:
        plans = plan_runs(Table(table_dir / "table.csv", table.headers, rows), copy.deepcopy(table.template))
    except InputError as exc:
        return [f"from-table would refuse this table: {exc}"]
    notes = []
    for plan, data in zip(plans, inputs, strict=True):
        before, after = flatten(data), flatten(json_values(plan.data))
        for key in list(dict.fromkeys([*before, *after])):
            old, new = before.get(key, _ABSENT), after.get(key, _ABSENT)
            if key.endswith(".file") and isinstance(old, str) and isinstance(new, str):
                old = Path(old).name  # a file comes into the run folder under its own name
            if old != new:
                shown = ["absent" if v is _ABSENT else repr(v) for v in (old, new)]
                notes.append(f"{plan.run_id}: {key} {shown[0]} would come back as {shown[1]}")
    return notes


def _relative(path: Path, base: Path) -> str:
    try:
        return Path(os.path.relpath(path, base.resolve())).as_posix()
    except ValueError:  # another drive (Windows)
        return str(path.resolve())


def inline_toml(value: Any) -> str:
    """A value as inline TOML (what an array cell holds)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int | float):
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value)  # a TOML basic string
    if isinstance(value, list):
        return "[" + ", ".join(inline_toml(v) for v in value) + "]"
    if isinstance(value, dict):
        items = (f"{k if re.fullmatch(r'[A-Za-z0-9_-]+', k) else json.dumps(k)} = {inline_toml(v)}"
                 for k, v in value.items())
        return "{ " + ", ".join(items) + " }"
    raise TypeError(f"no inline TOML for {value!r}")


def _csv_cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, str):
        return value
    return inline_toml(value)


def table_csv(table: CampaignTable) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(table.headers)
    writer.writerows([_csv_cell(v) for v in row] for row in table.rows)
    return buffer.getvalue()


def write_table(table: CampaignTable, path: Path) -> None:
    """TABLE.csv or TABLE.xlsx, through a temporary file renamed into place."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".xlsx"):
        raise UsageError(f"{path}: a table is written as .csv or .xlsx")
    if not path.parent.is_dir():
        raise UsageError(f"{path}: cannot be written (no folder {path.parent})")
    try:
        with replacing(path) as tmp:
            if suffix == ".csv":
                tmp.write_text(table_csv(table), encoding="utf-8")
            else:
                _write_xlsx(table, tmp)
    except OSError as exc:
        raise UsageError(f"{path}: cannot be written ({exc.strerror or exc})") from None


def _write_xlsx(table: CampaignTable, path: Path) -> None:
    import openpyxl

    book = openpyxl.Workbook()
    sheet = book.active
    sheet.title = "runs"
    for i, header in enumerate(table.headers, start=1):
        sheet.cell(row=1, column=i, value=header)
    for r, row in enumerate(table.rows, start=2):
        for c, value in enumerate(row, start=1):
            if value is None:
                continue
            cell = sheet.cell(row=r, column=c, value=value if isinstance(value, str | int | float) else inline_toml(value))
            if isinstance(value, str):
                cell.data_type = "s"  # a text that starts with '=' is not a formula
    sheet.freeze_panes = "B2"
    book.save(path)


def template_text(table: CampaignTable, campaign_dir: Path) -> str:
    """The template run.toml: the first run's merged manifest without run_id, date and notes."""
    import tomli_w

    return (f"# template for `pipeline campaign from-table`, made from the first run of {campaign_dir}\n"
            "# (campaign.toml merged in); each table row overrides what it gives\n"
            + tomli_w.dumps(table.template))
