"""Delimited text logs (CSV, TSV, ...): raw columns and a header, no physics.

Format rules implemented (options come from the run manifest's ``[[logs]]`` entry, README
input contract, as a :class:`~pipeline.ingest.log_spec.LogSpec`):

- ``skip_rows`` physical lines come first and are kept in the header; the next line holds the
  column names, and with ``units_row = true`` the line after it holds one unit per column.
- ``delimiter`` is used as given; when absent it is sniffed with :class:`csv.Sniffer` on the
  names line and the first data lines (not the preamble or the units line), among
  ``, ; TAB | SPACE`` (``,`` is not a candidate when ``decimal = ","``). A given delimiter
  must be one character every parser takes (:func:`check_delimiter`): tab, space or ASCII
  punctuation other than the quote, the decimal separator and the characters of a number
  (``. + -``); anything else (``"é"``, a newline, NUL, a letter) is an error naming
  ``logs[i].delimiter``. ``decimal`` is ``.`` or ``,``; ``skip_rows`` a count.
- Lines end with LF or CRLF. A carriage return alone (inside a line, or as the line end of a
  classic Mac OS file) is an error naming its line: pandas and pyarrow would end a row there
  and the line-by-line reading of this module would not, so rows and line numbers would part.
- A field may be quoted (``"1.5"``, ``"time (s)"``), and the quotes must close on their line
  and enclose the whole field: an unclosed quote, or text after a closing quote, is an error
  naming its line (a quoted field spanning lines is not data a logger writes, and pandas would
  swallow the following lines into it).
- Empty lines are skipped. Every other line must have as many fields as the names line; a
  line of a form feed or vertical tab is not empty (pandas reads it as a row).
- Cells are numbers in the ``decimal`` notation (``inf`` included), or empty or ``nan`` for a
  missing value, read as NaN. Any other text (``n/a``, ``NA``, ``-``) is not a number: pandas'
  wider default list of NA markers is not used, so no text turns into NaN unnoticed. A column
  with no number at all (a date, a label) is a *text column*: it is not a channel and is
  listed in ``header["text_columns"]``. A non-numeric cell in a column that also holds numbers
  is an error naming the column and the line.
- Time comes from exactly one of ``time_column`` (a name, or a 0-based index; seconds; finite
  and strictly increasing) and ``sample_rate_hz`` (``dt = 1/rate``, ``t0 = 0``). A time column
  whose steps agree to 1e-6 of the median step gives a uniform time base
  (``dt = (t[-1] - t[0]) / (n - 1)``, ``t0 = t[0]``), otherwise explicit times.

:func:`read_header` (``pipeline check``) parses the lines before the data as the reader does
(:func:`_layout`), from the head of the file, and times the log from the first two and the
last data rows' time cells, or from ``sample_rate_hz`` and the number of lines; no value is
parsed.

The values themselves are parsed by the text engine :mod:`pipeline.ingest.text_table` (the fast
pyarrow path and the pandas path), which :mod:`pipeline.ingest.lvm` shares.
"""
from __future__ import annotations

import csv
import itertools
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.errors import InputError
from pipeline.ingest.log_spec import (
    ChannelHeader,
    LogHeader,
    LogSpec,
    check_time_base,
)
from pipeline.ingest.text_table import (
    Head,
    HeadTooShort,
    TextBlock,
    bad_cell,
    blank_chars,
    check_line_ends,
    count_lines,
    data_end,
    from_head,
    last_fields,
    parse_block,
    parse_head,
    parse_numbers,
    read_bytes,
    read_floats,
    reader_version,
    split_fields,
    text_encoding,
    time_base,
)
from pipeline.run import RawChannel, RawLog

SUFFIXES = (".csv", ".txt", ".tsv", ".dat")
_SNIFF_DELIMITERS = ",;\t| "
_SNIFF_LINES = 20
_SNIFF_BYTES = 4096
#: Characters a delimiter cannot be: they occur in numbers, quote, or end lines.
_NOT_DELIMITERS = set('.+-"\r\n')


def is_delimited(path: Path) -> bool:
    """Whether ``path`` looks like a text file (non-empty, no NUL byte in its first 4 KiB)."""
    with path.open("rb") as f:
        head = f.read(_SNIFF_BYTES)
    return bool(head) and b"\x00" not in head


def read(path: Path, spec: LogSpec) -> RawLog:
    """Read a delimited text log.

    Parameters
    ----------
    path : Path
        The text file.
    spec : LogSpec
        The manifest's reader options (``delimiter``, ``decimal``, ``skip_rows``, ``units_row``,
        ``time_column`` or ``sample_rate_hz``).

    Returns
    -------
    RawLog
        One channel per numeric column other than the time column, keyed by column name.

    Raises
    ------
    InputError
        For a bad option, a malformed line or a non-numeric cell, naming the field at fault.
    """
    _check_options(path, spec)
    log = _read_fast(path, spec)
    return log if log is not None else _read_pandas(path, spec)


def read_header(path: Path, spec: LogSpec) -> LogHeader:
    """The channels of a delimited text log from its head and tail (module docstring); the
    options, delimiter, names, units and time column checked as :func:`read` checks them.

    Raises
    ------
    InputError
        As :func:`read` does for the lines before the data and for the time cells read.
    """
    _check_options(path, spec)
    if path.stat().st_size == 0:
        raise InputError(path, "", "file is empty (0 bytes)")

    def parse(head: Head) -> tuple[Head, _Layout]:
        return head, _layout(path, head.raw, spec, text_encoding(head.raw), whole=head.whole)

    head, layout = parse_head(path, parse)
    names, lines = layout.names, layout.lines
    time_index = _time_index(path, spec, names)
    block = TextBlock(path, lines.data_start, len(head.raw), lines.data_line, layout.sep,
                      spec.decimal, text_encoding(head.raw), raw=head.raw)
    first = list(itertools.islice(block.rows(), 2))
    if not first:
        raise InputError(path, "", f"no data rows after line {lines.data_line - 1}")
    last = last_fields(block, head.size, len(names), len(names), names)
    if time_index is None:
        dt = 1.0 / float(spec.sample_rate_hz)
        rows = count_lines(path, lines.data_start, blank_chars(layout.sep).encode())
        duration = dt * (rows - 1)
    else:
        field = f"{spec.field}.time_column"
        t = [_time_cell(block, field, line_no, fields, time_index) for line_no, fields in first]
        t_last = t[-1] if last is None else _time_cell(block, field, "the last data row", last,
                                                       time_index)
        dt = t[1] - t[0] if len(t) > 1 else float("nan")
        if not dt > 0:
            where = f"line {first[1][0]}" if len(t) > 1 else f"line {first[0][0]}, the only row"
            raise InputError(path, field, f"time does not increase from the first data row to "
                                          f"the next ({where})")
        duration = t_last - t[0]
    channels = {name: ChannelHeader(name, dt, duration, layout.units[i])
                for i, name in enumerate(names) if i != time_index}
    return LogHeader(path=path, format="delimited", channels=channels, flags=[])


def _time_cell(block: TextBlock, field: str, line_no, fields: list[str], index: int) -> float:
    """A time cell of a data row as a number, or an :class:`InputError` naming its line."""
    text = fields[index].strip() if index < len(fields) else ""
    try:
        value = float(text.replace(block.decimal, ".")) if text.isascii() else float("nan")
    except ValueError:
        value = float("nan")
    if not np.isfinite(value):
        where = f"line {line_no}" if isinstance(line_no, int) else line_no
        raise InputError(block.path, field, f"time {text[:40]!r} is not a finite number ({where})")
    return value


def _read_fast(path: Path, spec: LogSpec) -> RawLog | None:
    """The fast path (module docstring); None when it does not apply or the file is bad, and
    the pandas path must read it."""
    found = from_head(path, lambda head: _fast_block(path, spec, head))
    if found is None:
        return None
    layout, block = found
    values = read_floats(block, len(layout.names))
    if values is None:
        return None
    time_index = _time_index(path, spec, layout.names)
    return _raw_log(path, spec, layout, block, dict(enumerate(values)), [], time_index,
                    n_rows=values.shape[1], engine="pyarrow")


def _fast_block(path: Path, spec: LogSpec, head: Head) -> tuple[_Layout, TextBlock] | None:
    """The layout from the head of the file and the block of data rows after it (its bytes not
    read).

    The head's encoding is the file's whenever the fast path succeeds: the head could pass for
    UTF-8 in a Latin-1 file only with a non-UTF-8 byte in the data, which fails the parse.
    """
    encoding = text_encoding(head.raw)
    layout = _layout(path, head.raw, spec, encoding, whole=head.whole)
    start = layout.lines.data_start
    end = data_end(path, start, head.size, blank_chars(layout.sep).encode())
    if end is None:
        return None
    return layout, TextBlock(path, start, end, layout.lines.data_line, layout.sep,
                             spec.decimal, encoding)


def _read_pandas(path: Path, spec: LogSpec) -> RawLog:
    """The pandas path: the whole file read and parsed by :func:`parse_block`."""
    raw = read_bytes(path)
    encoding = text_encoding(raw)
    layout = _layout(path, raw, spec, encoding)
    lines, names = layout.lines, layout.names
    block = TextBlock(path, lines.data_start, len(raw), lines.data_line, layout.sep,
                      spec.decimal, encoding, raw=raw)
    columns = parse_block(block, names, min_fields=len(names), max_fields=len(names))
    if columns.n_rows == 0:
        raise InputError(path, "", f"no data rows after line {lines.data_line - 1}")
    time_index = _time_index(path, spec, names)
    numeric, text_columns = _numeric_columns(block, columns.frame, names, keep=time_index)
    return _raw_log(path, spec, layout, block, numeric, text_columns, time_index,
                    n_rows=columns.n_rows, engine=columns.engine)


def _raw_log(path: Path, spec: LogSpec, layout: _Layout, block: TextBlock,
             numeric: dict[int, np.ndarray], text_columns: list[int], time_index: int | None,
             *, n_rows: int, engine: str) -> RawLog:
    """The log from the float64 values of its numeric columns, by column index."""
    names, units = layout.names, layout.units
    if not any(i != time_index for i in numeric):
        raise InputError(path, "", f"no column holds numbers (columns {names[:8]}"
                         f"{' ...' if len(names) > 8 else ''}; text columns are not channels)")
    timebase = _shared_time_base(block, spec, numeric, time_index)
    channels = {
        names[i]: RawChannel(name=names[i], values=values, unit=units[i],
                             properties={"column": i}, **timebase)
        for i, values in numeric.items() if i != time_index
    }
    header = {
        "preamble": layout.lines.preamble,
        "names": names,
        "units": units,
        "delimiter": layout.sep,
        "decimal": spec.decimal,
        "encoding": block.encoding,
        "engine": engine,
        "n_rows": n_rows,
        "text_columns": [names[i] for i in text_columns],
        "time": _time_header(spec, names, units, time_index),
    }
    return RawLog(path=path, format="delimited", reader=reader_version("delimited", engine),
                  channels=channels, header=header)


@dataclass(frozen=True)
class _LeadingLines:
    """The lines before the data: preamble, names, units; ``data_line`` is 1-based."""

    preamble: list[str]
    names: str
    names_line: int
    units: str | None
    data_start: int
    data_line: int
    sample: str


@dataclass(frozen=True)
class _Layout:
    """What the lines before the data say: delimiter, column names and units."""

    lines: _LeadingLines
    sep: str
    names: list[str]
    units: list[str]


def _layout(path: Path, raw: bytes, spec: LogSpec, encoding: str, *,
            whole: bool = True) -> _Layout:
    """The layout from the file's bytes, or from its head (``whole`` False)."""
    lines = _leading_lines(path, raw, spec, encoding)
    if spec.delimiter is None and not whole and len(raw) < lines.data_start + _SNIFF_BYTES:
        raise HeadTooShort  # the sniff sample would be cut short
    sep = spec.delimiter or _sniff_delimiter(path, lines.sample, spec)
    names = _strip(split_fields(lines.names, sep, path, lines.names_line))
    _check_unique(path, names, lines.names_line)
    units = _units(path, spec, lines, sep, len(names))
    return _Layout(lines, sep, names, units)


def _leading_lines(path: Path, raw: bytes, spec: LogSpec, encoding: str) -> _LeadingLines:
    """Split off the ``skip_rows`` preamble, the names line and the optional units line."""
    n_lead = spec.skip_rows + 1 + int(spec.units_row)
    lines: list[str] = []
    pos = 0
    while len(lines) < n_lead:
        if pos >= len(raw):
            field = f"{spec.field}.units_row" if len(lines) > spec.skip_rows else (
                f"{spec.field}.skip_rows")
            raise InputError(path, field, f"file has only {len(lines)} lines; expected "
                             f"{spec.skip_rows} to skip, a names line"
                             + (" and a units line" if spec.units_row else ""))
        end = raw.find(b"\n", pos)
        end = len(raw) if end == -1 else end + 1
        lines.append(raw[pos:end].decode(encoding, errors="replace").rstrip("\r\n"))
        pos = end
    check_line_ends(path, raw, 0, pos, 1)
    names = lines[spec.skip_rows].lstrip("\ufeff")  # a UTF-8 byte-order mark on line 1
    if not names.strip():
        raise InputError(path, f"{spec.field}.skip_rows",
                         f"line {spec.skip_rows + 1}, the names line, is empty")
    tail = raw[pos:pos + _SNIFF_BYTES].decode(encoding, errors="replace").splitlines()
    sample = "\n".join([names, *tail[:_SNIFF_LINES]])  # units may hold spaces: left out
    return _LeadingLines(preamble=lines[:spec.skip_rows], names=names,
                         names_line=spec.skip_rows + 1,
                         units=lines[-1] if spec.units_row else None,
                         data_start=pos, data_line=n_lead + 1, sample=sample)


def _sniff_delimiter(path: Path, sample: str, spec: LogSpec) -> str:
    """The delimiter :class:`csv.Sniffer` finds in ``sample``, among the allowed ones."""
    candidates = _SNIFF_DELIMITERS.replace(",", "") if spec.decimal == "," else _SNIFF_DELIMITERS
    try:
        return csv.Sniffer().sniff(sample, delimiters=candidates).delimiter
    except csv.Error:
        raise InputError(path, f"{spec.field}.delimiter",
                         f"could not sniff the delimiter among {candidates!r}; set delimiter"
                         ) from None


def _strip(fields: list[str]) -> list[str]:
    return [field.strip() for field in fields]


def _check_unique(path: Path, names: list[str], line_no: int) -> None:
    seen: set[str] = set()
    for name in names:
        if name in seen:
            raise InputError(path, name, f"column name appears twice in the names line "
                                         f"(line {line_no})")
        seen.add(name)


def _units(path: Path, spec: LogSpec, lines: _LeadingLines, sep: str, n: int) -> list[str]:
    """One unit label per column from the units line, or ``""`` each without one."""
    if lines.units is None:
        return [""] * n
    units = _strip(split_fields(lines.units, sep, path, lines.names_line + 1))
    if len(units) != n:
        raise InputError(path, f"{spec.field}.units_row",
                         f"units line (line {lines.names_line + 1}) has {len(units)} fields, "
                         f"the names line has {n}")
    return units


def _check_options(path: Path, spec: LogSpec) -> None:
    """The reader options of ``spec`` checked here too (the schema checks them in a manifest,
    but a reader may be called with a LogSpec of any origin)."""
    if spec.decimal not in (".", ","):
        raise InputError(path, f"{spec.field}.decimal",
                         f"{spec.decimal!r} is not a decimal separator; expected '.' or ','")
    if spec.delimiter is not None:
        check_delimiter(path, f"{spec.field}.delimiter", spec.delimiter, spec.decimal)
    if isinstance(spec.skip_rows, bool) or not isinstance(spec.skip_rows, int) or (
            spec.skip_rows < 0):
        raise InputError(path, f"{spec.field}.skip_rows",
                         f"must be a count of lines (0 or more), got {spec.skip_rows!r}")
    if not isinstance(spec.units_row, bool):
        raise InputError(path, f"{spec.field}.units_row",
                         f"must be true or false, got {spec.units_row!r}")
    if (spec.time_column is None) == (spec.sample_rate_hz is None):
        raise InputError(path, f"{spec.field}.time_column",
                         "give exactly one of time_column (seconds) and sample_rate_hz")
    rate = spec.sample_rate_hz
    if rate is not None and not (isinstance(rate, int | float) and not isinstance(rate, bool)
                                 and np.isfinite(rate) and rate > 0):
        raise InputError(path, f"{spec.field}.sample_rate_hz",
                         f"sampling rate must be positive, got {rate!r}")


def _time_index(path: Path, spec: LogSpec, names: list[str]) -> int | None:
    """0-based index of the time column, or None with ``sample_rate_hz``."""
    column = spec.time_column
    if column is None:
        return None
    if isinstance(column, int) and not isinstance(column, bool):
        if 0 <= column < len(names):
            return column
        raise InputError(path, f"{spec.field}.time_column",
                         f"column index {column} is out of range: the file has {len(names)} "
                         f"columns (0..{len(names) - 1})")
    if isinstance(column, str) and column in names:
        return names.index(column)
    raise InputError(path, f"{spec.field}.time_column",
                     f"no column named {column!r}; columns: {names}")


def _numeric_columns(block: TextBlock, frame: pd.DataFrame, names: list[str],
                     keep: int | None) -> tuple[dict[int, np.ndarray], list[int]]:
    """float64 values of the numeric columns, and the indices of the text columns.

    Column ``keep`` (the time column) must be numeric. Of the columns mixing numbers and
    non-numeric cells, the one whose first bad cell comes first in the file is reported.
    """
    numeric: dict[int, np.ndarray] = {}
    text: list[int] = []
    broken: list[tuple[int, int]] = []  # (first bad row, column) of columns mixing in text
    for i in frame.columns:
        values, bad = parse_numbers(frame[i], block.decimal)
        if bad is None:
            numeric[i] = values
        elif np.isfinite(values).any() or i == keep:
            broken.append((int(bad[0]), i))
        else:
            text.append(i)
    if broken:
        row, i = min(broken)
        others = [names[j] for _, j in sorted(broken)[1:]]
        also = f"; non-numeric cells also in {others}" if others else ""
        raise bad_cell(block, frame, i, names[i], row, also)
    return numeric, text


def _shared_time_base(block: TextBlock, spec: LogSpec, numeric: dict[int, np.ndarray],
              time_index: int | None) -> dict:
    """Time-base keyword arguments shared by every channel."""
    if time_index is None:
        dt = 1.0 / float(spec.sample_rate_hz)
        n = len(next(iter(numeric.values()))) if numeric else 0
        check_time_base(block.path, f"{spec.field}.sample_rate_hz", f"{spec.field}.sample_rate_hz",
                        dt_s=dt, t0_s=0.0, n=n)
        return {"dt_s": dt, "t0_s": 0.0}
    return time_base(block, f"{spec.field}.time_column", numeric[time_index])


def _time_header(spec: LogSpec, names: list[str], units: list[str],
                 time_index: int | None) -> dict:
    if time_index is None:
        return {"sample_rate_hz": float(spec.sample_rate_hz)}
    return {"column": names[time_index], "index": time_index, "unit": units[time_index]}


def check_delimiter(path: Path, field: str, delimiter: str, decimal: str) -> None:
    """:class:`InputError` unless ``delimiter`` is one character every parser takes: tab,
    space or ASCII punctuation, not a quote, the decimal separator or part of a number."""
    usable = (isinstance(delimiter, str) and len(delimiter) == 1
              and (delimiter in "\t " or (delimiter.isascii() and delimiter.isprintable()
                                           and not delimiter.isalnum()))
              and delimiter not in _NOT_DELIMITERS and delimiter != decimal)
    if not usable:
        raise InputError(path, field, f"{delimiter!r} is not a usable delimiter with decimal "
                         f"{decimal!r}: one character, tab, space or ASCII punctuation other "
                         "than the decimal separator, '\"', '.', '+' and '-'")
