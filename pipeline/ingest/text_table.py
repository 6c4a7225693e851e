"""The text engine of the text readers (delimited text, LabVIEW LVM): lines and cells of a file
to float columns; the format rules of each reader are in its own module.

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
:mod:`pipeline.ingest.delimited` and :mod:`pipeline.ingest.lvm` both read through it.
"""
from __future__ import annotations

import csv
import io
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
    check_time_base,
)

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
_T = TypeVar("_T")


def last_fields(block: TextBlock, size: int, min_fields: int, max_fields: int,
                names: list[str]) -> list[str] | None:
    """The fields of the file's last data row (read from its end), checked for their number as
    :meth:`TextBlock.check_field_counts` checks every row; None when the end shows no row."""
    last = last_line(block.path, block.start, size, blank_chars(block.sep).encode())
    if last is None:
        return None
    where = "the last data row"
    try:
        fields = split_fields(last.decode(block.encoding, errors="replace"), block.sep, block.path, 0)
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
                yield line_no, split_fields(line, self.sep, self.path, line_no)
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
        values, bad = parse_numbers(self.frame[column], self.block.decimal)
        if bad is not None:
            raise bad_cell(self.block, self.frame, column, name, int(bad[0]))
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


def split_fields(line: str, sep: str, path: Path, line_no: int) -> list[str]:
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


def _read_csv(block: TextBlock, width: int, engine: str) -> pd.DataFrame:
    # C engine: no chunk-wise mixed dtypes, and never a first column taken as the index
    options = {"low_memory": False, "index_col": False} if engine == "c" else {}
    return pd.read_csv(block.buffer(), sep=block.sep, decimal=block.decimal, header=None,
                       names=list(range(width)), encoding=block.encoding, engine=engine,
                       keep_default_na=False, na_values=MISSING_VALUES, **options)


def parse_numbers(series: pd.Series, decimal: str) -> tuple[np.ndarray, np.ndarray | None]:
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


def bad_cell(block: TextBlock, frame: pd.DataFrame, column: int, name: str, row: int,
              also: str = "") -> InputError:
    value = frame[column].iloc[row]
    return InputError(block.path, name, f"non-numeric value {value!r} at data row {row + 1} "
                                        f"(line {block.line_of_row(row)}){also}")
