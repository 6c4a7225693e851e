"""Campaigns from a lab's test log: one table row per flume test -> one run folder each.

``pipeline campaign from-table`` (docs/campaign_table.md has the column mapping and the rules).
This module maps headers to manifest fields and reads cells; :mod:`pipeline.campaign_table_runs`
makes rows into runs and writes the campaign.
A column is a friendly name (:data:`FRIENDLY`), ``log_<name>`` (the file of that log), ``folder``,
``logs`` / ``sensors`` (which of them a run has), or a dotted manifest path
(``flume.inclination_deg``, ``logs.daq.delimiter``, ``sensors.P1.gain``). Cells are read by the
type the run schema gives the field; an empty cell means "not given": the template's value
stands. Every run is built and validated with :func:`pipeline.manifest.load_run_manifest` before
anything is written, then the campaign appears by one rename, so a bad row leaves nothing.

:mod:`pipeline.campaign_table_out` is the other direction (a campaign back to a table).
"""
from __future__ import annotations

import datetime as dt
import json
import math
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import raw_schema
from pipeline.errors import InputError, UsageError

#: friendly column -> manifest field (dotted); docs/campaign_table.md lists them
FRIENDLY: dict[str, str] = {
    "run_id": "run_id",
    "date": "date",
    "notes": "notes",
    "time_zone": "time_zone",
    "inclination_deg": "flume.inclination_deg",
    "width_m": "flume.width_m",
    "solid_fraction": "material.solid_fraction",
    "solid_density_kg_m3": "material.solid_density_kg_m3",
    "fluid_density_kg_m3": "material.fluid_density_kg_m3",
    "d_max_m": "material.d_max_m",
    "bulk_density_kg_m3": "material.bulk_density_kg_m3",
    "barrier_type": "barrier.type",
    "barrier_x_m": "barrier.x_m",
    "barrier_height_m": "barrier.height_m",
    "slit_width_m": "barrier.slit_width_m",
    "n_slits": "barrier.n_slits",
    "video": "video.file",
    "fps": "video.fps",
    "velocity_m_s": "reduce.velocity_m_s",
    "depth_m": "reduce.depth_m",
}
#: columns that are not manifest fields: where a row's files are, which logs / sensors it has
SPECIAL = ("folder", "logs", "sensors")
FILE_MODES = ("link", "copy")
#: arrays of tables addressed by their entries' names (``sensors.P1.gain``)
NAMED = ("logs", "sensors")
#: a log's reader options that belong to its file's format; dropped with a file of another suffix
FORMAT_OPTIONS = ("delimiter", "decimal", "skip_rows", "units_row", "time_column",
                  "sample_rate_hz", "segment")
MISSING = object()
_TRUE, _FALSE = ("true", "yes", "1"), ("false", "no", "0")


@dataclass(frozen=True)
class Column:
    header: str
    index: int
    kind: str  # "field" or one of SPECIAL
    path: tuple[str, ...] = ()  # ("flume", "width_m"); ("logs", "daq", "file")
    schema: dict = field(default_factory=dict)


@dataclass
class Table:
    path: Path
    headers: list[str]
    rows: list[tuple[int, list[Any]]]  # (row number as a spreadsheet shows it, cells)


def split_path(text: str) -> tuple[str, ...]:
    """``sensors.P1.gain`` -> ("sensors", "P1", "gain"); a log or sensor name may hold dots."""
    for name in NAMED:
        if text.startswith(name + ".") and text.count(".") >= 2:
            middle, _, last = text[len(name) + 1:].rpartition(".")
            return (name, middle, last)
    return tuple(text.split("."))


def field_schema(path: tuple[str, ...]) -> dict | None:
    """The run schema of a manifest field, or None when the schema has no such field."""
    schema = raw_schema.load("flume-run-1")
    if path[0] in NAMED:
        if len(path) != 3:
            return None
        schema, path = schema["properties"][path[0]]["items"], path[2:]
    for part in path:
        schema = schema.get("properties", {}).get(part)
        if schema is None:
            return None
    return schema


def parse_columns(headers: list[str], display: str) -> list[Column]:
    """Map every header to a :class:`Column`; an unknown or repeated one is refused by name."""
    columns, seen = [], {}
    for i, header in enumerate(headers):
        if not header:
            continue  # an unnamed column: read_table has checked it is empty
        if header in SPECIAL:
            columns.append(Column(header, i, header))
            continue
        dotted = FRIENDLY.get(header)
        if dotted is None and header.startswith("log_") and len(header) > 4:
            dotted = f"logs.{header[4:]}.file"
        path = split_path(dotted or header)
        schema = field_schema(path) if path != ("schema",) else None
        if schema is None or schema.get("type") == "object":
            what = "a table: give its fields as columns" if schema else "not a manifest field"
            raise InputError(display, f"column {header!r}", f"unknown column ({what}); columns are "
                             f"the friendly names {', '.join(list(FRIENDLY) + list(SPECIAL))}, "
                             "log_<name>, or dotted manifest paths such as flume.inclination_deg, "
                             "logs.daq.delimiter, sensors.P1.gain (docs/campaign_table.md)")
        key = ".".join(path)
        if header in seen.values():
            raise InputError(display, f"column {header!r}", "appears twice in the header")
        if key in seen:
            raise InputError(display, f"column {header!r}", f"sets {key}, as column {seen[key]!r} does")
        seen[key] = header
        columns.append(Column(header, i, "field", path, schema))
    if "run_id" not in seen:
        raise InputError(display, "", "no run_id column: every row needs its run id")
    return columns


# --- reading a table -----------------------------------------------------------------------------


def read_table(path: Path) -> Table:
    """The header and non-empty rows of a .csv or .xlsx file (the first sheet)."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".csv", ".xlsx"):
        raise UsageError(f"{path}: a table is a .csv or .xlsx file (save an .xls or .ods as .xlsx)")
    if not path.is_file():
        raise UsageError(f"{path}: no such file")
    try:
        raw = _read_csv(path) if suffix == ".csv" else _read_xlsx(path)
    except OSError as exc:
        raise InputError(path, "", f"cannot be read: {exc.strerror or exc}") from None
    first = next((i for i, cells in enumerate(raw) if not all(is_empty(c) for c in cells)), None)
    if first is None:
        raise InputError(path, "", "empty: no header row")
    headers = ["" if h is None else str(h).strip() for h in raw[first]]  # blank rows above it skipped
    rows = []
    for number, cells in enumerate(raw[first + 1:], start=first + 2):
        cells = list(cells) + [None] * (len(headers) - len(cells))
        if all(is_empty(c) for c in cells):
            continue  # blank lines, the formatted but empty rows below a sheet's data
        for i, cell in enumerate(cells):
            if not is_empty(cell) and (i >= len(headers) or not headers[i]):
                raise InputError(path, f"row {number}", f"column {i + 1} has a value but no name in the header")
        rows.append((number, cells))
    return Table(path, headers, rows)


def _read_csv(path: Path) -> list[list[Any]]:
    import csv

    with open(path, encoding="utf-8-sig", newline="") as f:
        try:
            text = f.read()
        except UnicodeDecodeError as exc:
            raise InputError(path, "", f"not UTF-8 text ({exc.reason} at byte {exc.start})") from None
    first = text.split("\n", 1)[0]
    # Excel writes ';' where the decimal separator is a comma: take the header's own delimiter
    delimiter = max((",", ";", "\t"), key=first.count)
    try:
        return list(csv.reader(text.splitlines(keepends=True), delimiter=delimiter))
    except csv.Error as exc:
        raise InputError(path, "", f"not a readable CSV file: {exc}") from None


def _read_xlsx(path: Path) -> list[list[Any]]:
    import zipfile

    import openpyxl

    try:
        book = openpyxl.load_workbook(path, read_only=True, data_only=True)
    except (zipfile.BadZipFile, KeyError, ValueError) as exc:
        raise InputError(path, "", f"not an .xlsx workbook ({exc})") from None
    try:
        return [[_xlsx_value(c) for c in row] for row in book.worksheets[0].iter_rows()]
    finally:
        book.close()


def _xlsx_value(cell) -> Any:
    value = getattr(cell, "value", None)
    # an Excel date cell is a datetime at midnight; its number format tells a date from a time
    if isinstance(value, dt.datetime) and not re.search(r"[hs]", str(getattr(cell, "number_format", "")), re.I):
        return value.date()
    return value


def is_empty(cell: Any) -> bool:
    return cell is None or (isinstance(cell, str) and not cell.strip()) or (
        isinstance(cell, float) and math.isnan(cell))


# --- cells to manifest values --------------------------------------------------------------------


def convert(cell: Any, column: Column) -> Any:
    """A cell as the value its field wants (``MISSING`` when empty); ValueError says why not."""
    if is_empty(cell):
        return MISSING
    if isinstance(cell, str):
        cell = cell.strip()
    if column.path == ("date",):
        return _date(cell)
    schema = column.schema
    types = schema.get("type", "string")
    types = [types] if isinstance(types, str) else list(types)
    if "array" in types:
        value = parse_inline(cell) if isinstance(cell, str) else cell
        if not isinstance(value, list):
            raise ValueError(f"{cell!r} is not an array such as [1, 2]")
        return value
    if "boolean" in types:
        text = str(cell).lower() if not isinstance(cell, bool) else ("true" if cell else "false")
        if text in _TRUE or text in _FALSE:
            return text in _TRUE
        raise ValueError(f"{cell!r} is not true or false")
    if "integer" in types:
        number = _number(cell, "a whole number", strict="string" not in types)
        if number is not None:
            if number != int(number):
                raise ValueError(f"{cell!r} is not a whole number")
            return int(number)
    if "number" in types:
        return _number(cell, "a number", strict=True)
    if isinstance(cell, float) and cell.is_integer():
        return str(int(cell))  # a sheet's numeric run id or channel name
    if isinstance(cell, dt.date | dt.time):
        raise ValueError(f"{cell!r} is a date; a text is expected")
    return str(cell)


def _number(cell: Any, what: str, strict: bool) -> float | None:
    if isinstance(cell, bool) or isinstance(cell, dt.date | dt.time):
        raise ValueError(f"{cell!r} is not {what}")
    try:
        value = float(cell)
    except ValueError:
        if strict:
            raise ValueError(f"{cell!r} is not {what} (decimal point, no unit)") from None
        return None  # a text where text is allowed too (time_column)
    if not math.isfinite(value):
        raise ValueError(f"{cell!r} is not a finite number")
    return value


def _date(cell: Any) -> dt.date | dt.datetime:
    if isinstance(cell, dt.date):  # datetimes too
        return cell
    text = str(cell)
    try:
        return dt.date.fromisoformat(text) if len(text) == 10 else dt.datetime.fromisoformat(text)
    except ValueError:
        raise ValueError(f"{cell!r} is not an ISO date or date and time "
                         "(2026-03-14, 2026-03-14T10:22:00, 2026-03-14T10:22:00+01:00)") from None


def parse_inline(text: str) -> Any:
    """An array cell: inline TOML (``[{ px = [1, 2], xz_m = [0, 0] }]``) or JSON."""
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        try:
            return json.loads(text)
        except ValueError:
            raise ValueError(f"{text!r} is neither an inline TOML nor a JSON value") from None


def names_in(cell: Any) -> list[str]:
    return [n for n in re.split(r"[\s,;]+", str(cell).strip()) if n]
