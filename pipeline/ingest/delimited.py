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

Values are never parsed row by row in Python. Two paths give the same channels:

- The *fast path*, for the common large log: every cell a number or missing, every row as wide
  as the names line. It exists for memory and speed on 100 MB logs: the pandas path holds the
  file's bytes, pyarrow's table, pandas' copy of it and read-only column views that calibration
  must copy again (a peak of 5x the file's size, and much of the time spent copying). Here
  only the *head* of the file is read in Python (:func:`from_head`: the lines up to the data
  and the sniff sample), :mod:`pyarrow.csv` parses the data bytes straight from the file with
  every column typed float64, and the record batches are copied, each freed as it goes, into
  one C-contiguous float64 array of shape (columns, rows) that the reader owns
  (:func:`read_floats`). Channels are its rows: writeable views, so calibration works in
  place. The file's bytes are read whole only if a message needs a line number
  (:attr:`TextBlock.data`).
- The *pandas path* (:func:`parse_block`), for everything else and whenever pyarrow declines (a
  text cell, a ragged row, a whitespace-only line, a bad header): the whole file is read and
  parsed by :func:`pandas.read_csv` ("pyarrow" engine when pyarrow is installed and the options
  allow it, else "c"); lines are walked in Python only to explain an error. A bad file thus gets
  the same precise message as ever, after a second parse.

The fast path takes no file the pandas path refuses: with a decimal comma (the "c" engine), a
NaN cell spelled other than in :data:`MISSING_VALUES` (``nAn``, ``+nan``) sends the file to the
pandas path. ``FAST_PATH = False`` turns the fast path off (tests compare the two).
:class:`TextBlock`, :func:`from_head`, :func:`read_floats` and :func:`parse_block` are shared
with :mod:`pipeline.ingest.lvm`.
"""
from __future__ import annotations

import csv
import io
import itertools
import mmap
import os
import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from functools import cached_property
from importlib.metadata import version
from importlib.util import find_spec
from pathlib import Path
from typing import TypeVar

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.csv as pa_csv
from pandas.errors import EmptyDataError, ParserError

from pipeline import __version__
from pipeline.errors import InputError
from pipeline.ingest.log_spec import (
    MAX_TIME_S,
    ChannelHeader,
    LogHeader,
    LogSpec,
    check_time_base,
)
from pipeline.run import RawChannel, RawLog

SUFFIXES = (".csv", ".txt", ".tsv", ".dat")

_SNIFF_DELIMITERS = ",;\t| "
_SNIFF_LINES = 20
_SNIFF_BYTES = 4096
#: The only cells read as a missing value (NaN); see the module docstring.
MISSING_VALUES = ["", "nan", "NaN", "NAN", "-nan", "-NaN"]
#: Relative spread of time steps below which a time column counts as uniformly sampled.
_UNIFORM_RTOL = 1e-6
#: Whitespace; a line of only these (the delimiter aside) is blank and skipped. Not form feed
#: or vertical tab: pandas' C parser reads a line of those as a row (padded with NaN), so they
#: are a row here too, and an error for having too few fields.
_WHITESPACE = " \t\r\n"

#: Take the fast path (module docstring) where it applies; False: always the pandas path.
FAST_PATH = True
#: Growing sizes of the head read to find the lines before the data, bytes.
_HEAD_BYTES = (1 << 16, 1 << 20, 1 << 24)
#: Bytes read from the end of a file to find where its data rows end.
_TAIL_BYTES = 1 << 16
#: Record batches (about 1 MB of text each) copied between two returns of pyarrow's freed memory.
_RELEASE_EVERY = 8
#: A carriage return that does not end a CRLF line end (see the module docstring).
_BARE_CR = re.compile(rb"\r(?:[^\n]|\Z)")  # (faster than a lookahead; blocks end after LF)
#: Characters a delimiter cannot be: they occur in numbers, quote, or end lines.
_NOT_DELIMITERS = set('.+-"\r\n')

_T = TypeVar("_T")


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


def last_fields(block: TextBlock, size: int, min_fields: int, max_fields: int,
                names: list[str]) -> list[str] | None:
    """The fields of the file's last data row (read from its end), checked for their number as
    :meth:`TextBlock.check_field_counts` checks every row; None when the end shows no row."""
    last = last_line(block.path, block.start, size, blank_chars(block.sep).encode())
    if last is None:
        return None
    where = "the last data row"
    try:
        fields = _fields(last.decode(block.encoding, errors="replace"), block.sep, block.path, 0)
    except InputError as exc:
        raise InputError(block.path, where, exc.message) from None
    n = len(fields)
    if n < min_fields:
        missing = names[n] if n < len(names) else f"field {n + 1}"
        raise InputError(block.path, missing, f"{where} has {n} fields, expected {min_fields} "
                         f"(missing: {', '.join(map(repr, names[n:min_fields]))}): file cut short?")
    if n > max_fields:
        raise InputError(block.path, where, f"{where} has {n} fields, expected {max_fields}")
    return fields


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


# --- shared with lvm.py ----------------------------------------------------------------------

def read_bytes(path: Path) -> bytes:
    """The file's bytes in one read; an empty file is an :class:`InputError`."""
    raw = path.read_bytes()
    if not raw:
        raise InputError(path, "", "file is empty (0 bytes)")
    return raw


def text_encoding(raw: bytes) -> str:
    """``"utf-8"`` when ``raw`` decodes as UTF-8, else ``"latin-1"`` (which always decodes)."""
    if raw.isascii():  # the common case, checked without building a string
        return "utf-8"
    try:
        raw.decode("utf-8")
    except UnicodeDecodeError:
        return "latin-1"
    return "utf-8"


def csv_engine(decimal: str) -> str:
    """The :func:`pandas.read_csv` engine for these options: "pyarrow" if installed, except for
    a decimal comma (not supported by every pandas version's pyarrow engine), else "c"."""
    return "pyarrow" if decimal == "." and find_spec("pyarrow") is not None else "c"


def reader_version(fmt: str, engine: str) -> str:
    """Reader string for provenance, e.g.
    ``"flume-pipeline 0.1.0 lvm reader (pandas 3.1.2, engine pyarrow 26.0.1)"``."""
    if engine == "pyarrow":
        engine = f"pyarrow {version('pyarrow')}"
    return f"flume-pipeline {__version__} {fmt} reader (pandas {pd.__version__}, engine {engine})"


def blank_chars(sep: str) -> str:
    """The characters a blank (skipped) line holds with delimiter ``sep``: whitespace but it."""
    return _WHITESPACE.replace(sep, "")


@dataclass(frozen=True)
class TextBlock:
    """Lines ``[start, end)`` (byte offsets) of a text file holding only data rows (no names
    line).

    ``first_line`` is the 1-based line number of the line at ``start``, for messages. ``raw``,
    the file's bytes, may be left out (the fast path keeps none): :attr:`data` then reads them
    when first asked, i.e. only when a message needs a line number.
    """

    path: Path
    start: int
    end: int
    first_line: int
    sep: str
    decimal: str
    encoding: str
    raw: bytes | None = field(default=None, repr=False, compare=False)

    @cached_property
    def data(self) -> bytes:
        """The file's bytes (read now if not given)."""
        return self.path.read_bytes() if self.raw is None else self.raw

    def buffer(self) -> io.BytesIO:
        """The block as a binary stream (no copy when it runs to the end of the file)."""
        if self.end == len(self.data):
            stream = io.BytesIO(self.data)  # shares the bytes object's buffer
            stream.seek(self.start)
            return stream
        return io.BytesIO(self.data[self.start:self.end])

    def rows(self) -> Iterator[tuple[int, list[str]]]:
        """``(line number, fields)`` of the lines the parsers keep, lazily (slow; for
        messages and checks, not for the values).

        A line is skipped, as pandas skips it, when it is empty or holds only whitespace other
        than the delimiter.
        """
        blank, raw = blank_chars(self.sep), self.data
        pos, line_no = self.start, self.first_line
        while pos < self.end:
            stop = raw.find(b"\n", pos, self.end)
            stop = self.end if stop == -1 else stop
            line = raw[pos:stop].decode(self.encoding, errors="replace").rstrip("\r")
            if line.strip(blank):
                yield line_no, _fields(line, self.sep, self.path, line_no)
            pos, line_no = stop + 1, line_no + 1

    def width(self) -> int:
        """Number of fields of the first row (0 without rows)."""
        return next((len(fields) for _, fields in self.rows()), 0)

    def line_of_row(self, row: int) -> int:
        """File line number of data row ``row`` (0-based) of the parsed frame."""
        for index, (line_no, _) in enumerate(self.rows()):
            if index == row:
                return line_no
        raise IndexError(row)

    def check_field_counts(self, names: list[str], min_fields: int, max_fields: int | None) -> int:
        """Raise :class:`InputError` at the first row with too few or too many fields; return
        the largest field count found."""
        widest = 0
        for row, (line_no, fields) in enumerate(self.rows(), start=1):
            n = len(fields)
            where = f"data row {row} (line {line_no}) has {n} fields"
            if n < min_fields:
                missing = names[n] if n < len(names) else f"field {n + 1}"
                raise InputError(self.path, missing, f"{where}, expected {min_fields} (missing: "
                                 f"{', '.join(map(repr, names[n:min_fields]))})")
            if max_fields is not None and n > max_fields:
                raise InputError(self.path, f"line {line_no}", f"{where}, expected {max_fields}")
            widest = max(widest, n)
        return widest


def trim_blank_tail(raw: bytes, start: int, end: int, blank: bytes | None = None) -> int:
    """``end`` moved back past the lines of ``raw[start:end]`` that hold only ``blank`` bytes
    (ASCII whitespace when None), so the block ends with a line holding more."""
    while end > start:
        line_start = max(raw.rfind(b"\n", start, end - 1) + 1, start)
        if raw[line_start:end].strip(blank):
            return end
        end = line_start
    return start


def time_base(block: TextBlock, field: str, t: np.ndarray) -> dict:
    """Time-base keyword arguments (``dt_s``/``t0_s`` or ``time_s``) from sample times.

    Parameters
    ----------
    block : TextBlock
        Where the times were read, for messages.
    field : str
        The field to blame when the times are not finite or do not strictly increase.
    t : ndarray, s
        Sample times.

    Returns
    -------
    dict
        Uniform (``dt_s = (t[-1] - t[0]) / (n - 1)``, ``t0_s = t[0]``) when every step is
        within 1e-6 of the median step, else ``time_s = t``.
    """
    finite = np.isfinite(t)
    if not finite.all():
        row = int(np.flatnonzero(~finite)[0])
        raise InputError(block.path, field, f"time is not a finite number at data row "
                                            f"{row + 1} (line {block.line_of_row(row)})")
    steps = np.diff(t)
    bad = np.flatnonzero(steps <= 0)
    if bad.size:
        row = int(bad[0]) + 1
        verb = "decreases" if steps[row - 1] < 0 else "does not increase"
        raise InputError(block.path, field,
                         f"time {verb} at data row {row + 1} (line {block.line_of_row(row)}: "
                         f"t = {float(t[row]):g} s after {float(t[row - 1]):g} s)")
    if max(abs(float(t[0])), abs(float(t[-1]))) > MAX_TIME_S:
        raise InputError(block.path, field, f"times run from {float(t[0]):g} s to "
                         f"{float(t[-1]):g} s, beyond +-{MAX_TIME_S:g} s")
    if steps.size == 0:
        return {"time_s": t}
    median = float(np.median(steps))
    if np.max(np.abs(steps - median)) <= _UNIFORM_RTOL * median + 1e-12:
        # the end-to-end mean, not the median: rounding in the text scatters single steps
        dt, t0 = float(t[-1] - t[0]) / (t.size - 1), float(t[0])
        check_time_base(block.path, field, field, dt_s=dt, t0_s=t0, n=t.size)
        return {"dt_s": dt, "t0_s": t0}
    return {"time_s": t}


# --- the fast path ---------------------------------------------------------------------------

class HeadTooShort(Exception):
    """The head read so far ends before the lines a parser needs: read a longer one."""


@dataclass(frozen=True)
class Head:
    """The first complete lines of a file of ``size`` bytes (all of it when :attr:`whole`)."""

    raw: bytes
    size: int

    @property
    def whole(self) -> bool:
        return len(self.raw) >= self.size


def read_head(path: Path, nbytes: int) -> Head:
    """The complete lines among the first ``nbytes`` bytes of the file (cut after a newline,
    which no UTF-8 sequence holds: no character is split)."""
    with path.open("rb") as f:
        size = os.fstat(f.fileno()).st_size
        raw = f.read(nbytes)
    if len(raw) < size:
        raw = raw[:raw.rfind(b"\n") + 1]
    return Head(raw, size)


def from_head(path: Path, parse: Callable[[Head], _T | None]) -> _T | None:
    """``parse(head)`` on ever longer heads of the file until it succeeds.

    ``parse`` raises :class:`HeadTooShort` (or :class:`InputError`, which a head cut short may
    cause) to ask for more. None when ``parse`` returns None, or fails on the whole file or the
    longest head: the caller then takes the pandas path, which explains any error.
    """
    for nbytes in _HEAD_BYTES:
        head = read_head(path, nbytes)
        try:
            return parse(head)
        except (HeadTooShort, InputError):
            if head.whole:
                return None
    return None


def parse_head(path: Path, parse: Callable[[Head], _T]) -> _T:
    """``parse(head)`` on ever longer heads of the file until it succeeds; unlike
    :func:`from_head`, the error of the whole file or of the longest head is raised (a header
    check has no second path to explain it)."""
    for nbytes in _HEAD_BYTES:
        head = read_head(path, nbytes)
        try:
            return parse(head)
        except (HeadTooShort, InputError) as exc:
            if head.whole or nbytes == _HEAD_BYTES[-1]:
                if isinstance(exc, InputError):
                    raise
                raise InputError(path, "", f"no data row within the first {nbytes} bytes"
                                 ) from None
    raise AssertionError("unreachable")


def last_line(path: Path, start: int, size: int, blank: bytes | None = None) -> bytes | None:
    """The last line after ``start`` holding more than ``blank`` bytes (without its line end),
    read from the file's end; None when the file's last bytes hold none."""
    end = data_end(path, start, size, blank)
    if end is None or end <= start:
        return None
    offset = max(start, end - _TAIL_BYTES)
    with path.open("rb") as f:
        f.seek(offset)
        tail = f.read(end - offset)
    cut = tail.rfind(b"\n", 0, len(tail) - 1)
    if cut == -1 and offset > start:
        return None  # a line longer than the tail read
    return tail[cut + 1:].rstrip(b"\r\n")


def count_lines(path: Path, start: int, blank: bytes | None = None) -> int:
    """Lines from byte ``start`` to the end of the file, trailing blank lines left out: an upper
    bound on its data rows (blank lines within count), counted in C, nothing parsed."""
    size = path.stat().st_size
    end = data_end(path, start, size, blank)
    if end is None or end <= start:
        return 0
    count, pos = 0, start
    with path.open("rb") as f:
        f.seek(start)
        while pos < end:
            chunk = f.read(min(1 << 22, end - pos))
            if not chunk:
                break
            count += chunk.count(b"\n")
            pos += len(chunk)
            last = chunk[-1:]
    return count + (last != b"\n")


def count_rows(path: Path, start: int, blank: bytes | None = None) -> int:
    """Lines from byte ``start`` to the end of the file holding more than ``blank`` bytes (the
    rows a parser keeps): :func:`count_lines` less the blank lines, found by a regular
    expression in C over the mapped file (slower than counting line ends; for when it matters)."""
    lines = count_lines(path, start, blank)
    end = data_end(path, start, path.stat().st_size, blank)
    if not lines or end is None:
        return lines
    chars = (blank if blank is not None else _WHITESPACE.encode()).replace(b"\n", b"")
    blank_line = re.compile(b"\n(?=[" + re.escape(chars) + b"]*\n)")
    with path.open("rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        return lines - sum(1 for _ in blank_line.finditer(mm, start, end))


def data_end(path: Path, start: int, size: int, blank: bytes | None = None) -> int | None:
    """Where the data rows from ``start`` end: the file's end moved back past trailing lines of
    ``blank`` bytes (:func:`trim_blank_tail`), read from its last bytes only; None when those
    are all blank."""
    offset = max(start, size - _TAIL_BYTES)
    with path.open("rb") as f:
        f.seek(offset)
        tail = f.read(size - offset)
    end = trim_blank_tail(tail, 0, len(tail), blank)
    return None if end == 0 and offset > start else offset + end


def read_floats(block: TextBlock, width: int) -> np.ndarray | None:
    """The fast path's parse: every data row of ``block`` as ``width`` float64 values.

    The bytes go to :mod:`pyarrow.csv` undecoded: a cell that is a number is ASCII whatever the
    file's encoding, and any other byte fails the parse.

    Returns
    -------
    ndarray or None
        Shape ``(width, n_rows)``, C-contiguous, owned and writeable; row ``j`` holds field
        ``j``, NaN for a missing cell. None, for the caller to take the pandas path, when the
        fast path is off, when pyarrow cannot read every row as ``width`` numbers (a text cell,
        a ragged row, ...), when there is no row, or with a decimal comma when a NaN is spelled
        other than in :data:`MISSING_VALUES` (the "c" engine refuses it).
    """
    if not FAST_PATH or not _arrow_can_parse(block.sep, block.decimal):
        return None
    if not _plain_block(block):
        return None
    try:
        batches = _arrow_batches(block, width)
    except pa.ArrowException:
        pa.default_memory_pool().release_unused()  # what the parse held, before pandas' turn
        return None
    values, nulls = _copy_rows(batches, width)
    if values.shape[1] == 0:
        return None
    if block.decimal != "." and np.count_nonzero(np.isnan(values)) != nulls:
        return None
    return values


def _plain_block(block: TextBlock) -> bool:
    """Whether the block holds no lone carriage return, which pyarrow would take for a line end
    and the pandas path refuses (quotes need no check: a quoted field that does not close on
    its line swallows a newline, and that is no float64 to pyarrow). Searched in the mapped
    file at the speed of a regular expression in C: nothing is read into Python."""
    if block.end <= block.start:
        return True
    with block.path.open("rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        return _BARE_CR.search(mm, block.start, min(block.end, len(mm))) is None


def _arrow_can_parse(sep: str, decimal: str) -> bool:
    return (len(sep) == 1 and sep.isascii() and sep not in '"\r\n' and decimal in ".,"
            and sep != decimal)


def _arrow_batches(block: TextBlock, width: int) -> list[pa.RecordBatch]:
    """The block parsed by pyarrow (threads, straight from the file), as record batches."""
    names = [str(j) for j in range(width)]
    options = {
        "read_options": pa_csv.ReadOptions(column_names=names),
        "parse_options": pa_csv.ParseOptions(delimiter=block.sep, ignore_empty_lines=True),
        "convert_options": pa_csv.ConvertOptions(
            column_types=dict.fromkeys(names, pa.float64()), decimal_point=block.decimal,
            null_values=MISSING_VALUES, quoted_strings_can_be_null=True),
    }
    with pa.OSFile(str(block.path)) as file:
        stream = file.get_stream(block.start, block.end - block.start)
        return pa_csv.read_csv(stream, **options).to_batches()


def _copy_rows(batches: list[pa.RecordBatch], width: int) -> tuple[np.ndarray, int]:
    """The batches copied into one ``(width, n_rows)`` float64 array, each batch dropped from
    the list (so freed) once copied; also the number of missing (null) cells.

    pyarrow's pool keeps freed memory for reuse: it is handed back every few batches, so that
    the table and the array are not both held whole.
    """
    values = np.empty((width, sum(batch.num_rows for batch in batches)))
    pool = pa.default_memory_pool()
    pos = nulls = 0
    for k in range(len(batches)):
        batch, batches[k] = batches[k], None
        nulls += _copy_batch(batch, values, pos)
        pos += batch.num_rows
        del batch
        if k % _RELEASE_EVERY == _RELEASE_EVERY - 1:
            pool.release_unused()
    pool.release_unused()
    return values, nulls


def _copy_batch(batch: pa.RecordBatch, values: np.ndarray, pos: int) -> int:
    """Copy ``batch`` into ``values[:, pos:]``; the number of its null cells."""
    stop = pos + batch.num_rows
    for j, column in enumerate(batch.columns):
        values[j, pos:stop] = column.to_numpy(zero_copy_only=False)  # null -> NaN
    return sum(column.null_count for column in batch.columns)


@dataclass
class FloatColumns:
    """Data rows read by the fast path: row ``j`` of ``values`` holds field ``j`` of every row."""

    values: np.ndarray
    engine: str = "pyarrow"

    @property
    def n_rows(self) -> int:
        return self.values.shape[1]

    def floats(self, column: int, name: str) -> np.ndarray:
        """Column ``column`` (a writeable view); ``name`` is for the pandas path's messages."""
        return self.values[column]

    def is_missing(self, column: int) -> bool:
        """Whether the rows have no such field or every cell of it is missing."""
        return column >= len(self.values) or bool(np.isnan(self.values[column]).all())

    def texts(self, column: int, rows: range) -> list[str]:
        """Texts of a column: none, as the fast path only reads columns of numbers (a caller
        needing texts takes it only when the column is all missing)."""
        if not self.is_missing(column):
            raise ValueError(f"column {column} holds numbers, not texts")
        return []


# --- the pandas path -------------------------------------------------------------------------

@dataclass
class FrameColumns:
    """Data rows as :func:`pandas.read_csv` parsed them: column ``j`` of ``frame`` holds field
    ``j`` of every row."""

    block: TextBlock
    frame: pd.DataFrame
    engine: str

    @property
    def n_rows(self) -> int:
        return len(self.frame)

    def floats(self, column: int, name: str) -> np.ndarray:
        """Column ``column`` as float64; :class:`InputError` naming ``name`` and the line at the
        first cell that is neither a number nor empty/NA."""
        values, bad = _numbers(self.frame[column], self.block.decimal)
        if bad is not None:
            raise _bad_cell(self.block, self.frame, column, name, int(bad[0]))
        return values

    def is_missing(self, column: int) -> bool:
        """Whether the rows have no such field or every cell of it is missing."""
        return column not in self.frame.columns or bool(self.frame[column].isna().all())

    def texts(self, column: int, rows: range) -> list[str]:
        """The texts of ``rows`` of a column (``""`` where empty), or [] if all are empty."""
        if column not in self.frame.columns:
            return []
        texts = self.frame[column].iloc[rows.start:rows.stop]
        if texts.isna().all():
            return []
        return [str(text).strip() for text in texts.fillna("")]


def parse_block(block: TextBlock, names: list[str], *, min_fields: int,
                max_fields: int | None) -> FrameColumns:
    """Parse a block of data rows with :func:`pandas.read_csv`.

    Parameters
    ----------
    block : TextBlock
        The rows.
    names : list of str
        Column names, for messages; the frame's columns are the 0-based positions.
    min_fields, max_fields : int
        Allowed number of fields per row (``max_fields`` None: no upper bound; the extra
        fields become further columns).

    Returns
    -------
    FrameColumns
        Columns ``0..k-1`` with the dtypes pandas infers (none when the block has no rows), and
        the engine that parsed them.
    """
    engine = csv_engine(block.decimal)
    check_line_ends(block.path, block.data, block.start, block.end, block.first_line)
    if block.data.find(b'"', block.start, block.end) != -1:
        for _ in block.rows():  # raises at an unclosed quote, before pandas joins lines
            pass
    width = block.width()
    if width == 0:
        return FrameColumns(block, pd.DataFrame(), engine)
    if width < min_fields or (max_fields is not None and width > max_fields):
        block.check_field_counts(names, min_fields, max_fields)  # raises at the first row
    try:
        frame = _read_csv(block, width, engine)
        # The C engine pads short rows with NaN silently: all rows have `width` fields only if
        # the delimiters add up (a quoted delimiter fails this too, and is sorted out below).
        if engine == "c" and block.data.count(block.sep.encode(), block.start, block.end) != (
            len(frame) * (width - 1)
        ):
            raise ParserError("field counts differ between rows")
    except (ParserError, EmptyDataError):
        # EmptyDataError: pandas' pyarrow engine finds no columns in a single row without a
        # final newline; the C engine reads it
        width = block.check_field_counts(names, min_fields, max_fields)
        engine = "c"  # it takes rows of different widths, pyarrow does not
        try:
            frame = _read_csv(block, width, engine)
        except (ParserError, ValueError) as exc:
            # the checks above leave pandas nothing to refuse; should it still, its own words
            raise InputError(block.path, f"line {block.first_line}", "the data rows from this "
                             f"line do not parse: {str(exc)[:200]}") from exc
    return FrameColumns(block, frame, engine)


# --- delimited-only helpers ------------------------------------------------------------------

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
    names = _strip(_fields(lines.names, sep, path, lines.names_line))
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
    units = _strip(_fields(lines.units, sep, path, lines.names_line + 1))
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
        values, bad = _numbers(frame[i], block.decimal)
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
        raise _bad_cell(block, frame, i, names[i], row, also)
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


def _fields(line: str, sep: str, path: Path, line_no: int) -> list[str]:
    """Fields of one line; the csv module only when quotes make it necessary (it is slower).
    An unclosed quote is an :class:`InputError` (module docstring)."""
    if '"' in line:
        if line.count('"') % 2:  # a doubled quote inside a quoted field counts two
            raise InputError(path, f"line {line_no}", "a quote (\") that does not close on its "
                             "line; quoted fields must end on the line they start")
        try:  # strict: text after a closing quote (`"1"2`) is an error, as it is to pandas
            return next(csv.reader([line], delimiter=sep, strict=True))
        except csv.Error as exc:
            raise InputError(path, f"line {line_no}", f"malformed quoting ({exc}); a quoted "
                             "field is a whole field, its quotes doubled inside") from None
    return line.split(sep)


def check_line_ends(path: Path, data: bytes | mmap.mmap, start: int, end: int,
                    first_line: int) -> None:
    """:class:`InputError` at the first carriage return of ``data[start:end]`` that is not part
    of a CRLF line end (module docstring); ``first_line`` is the line number at ``start``."""
    bare = _BARE_CR.search(data, start, end)
    if bare is not None:
        line_no = first_line + data.count(b"\n", start, bare.start())
        raise InputError(path, f"line {line_no}", "a carriage return (CR) that does not end "
                         "the line with a line feed; lines must end with LF or CRLF (a file "
                         "with CR line ends must be converted)")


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


def _read_csv(block: TextBlock, width: int, engine: str) -> pd.DataFrame:
    # C engine: no chunk-wise mixed dtypes, and never a first column taken as the index
    options = {"low_memory": False, "index_col": False} if engine == "c" else {}
    return pd.read_csv(block.buffer(), sep=block.sep, decimal=block.decimal, header=None,
                       names=list(range(width)), encoding=block.encoding, engine=engine,
                       keep_default_na=False, na_values=MISSING_VALUES, **options)


def _numbers(series: pd.Series, decimal: str) -> tuple[np.ndarray, np.ndarray | None]:
    """float64 values of a column and the rows of its non-numeric cells (None if none).

    Missing cells (:data:`MISSING_VALUES`) are NaN already; any other cell pandas left as text
    and that does not read as a number is bad.
    """
    if series.dtype.kind in "iuf":
        return series.to_numpy(dtype=np.float64), None
    text = series.astype("string").str.strip()
    if decimal != ".":
        text = text.str.replace(decimal, ".", regex=False)
    numbers = pd.to_numeric(text, errors="coerce")
    bad = np.flatnonzero((numbers.isna() & series.notna()).to_numpy())
    return numbers.to_numpy(dtype=np.float64, na_value=np.nan), (bad if bad.size else None)


def _bad_cell(block: TextBlock, frame: pd.DataFrame, column: int, name: str, row: int,
              also: str = "") -> InputError:
    value = frame[column].iloc[row]
    return InputError(block.path, name, f"non-numeric value {value!r} at data row {row + 1} "
                                        f"(line {block.line_of_row(row)}){also}")
