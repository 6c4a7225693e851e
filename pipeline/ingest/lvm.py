"""LabVIEW Measurement (``.lvm``) text logs: raw columns and headers, no physics.

Format rules implemented, after NI's "Specification for the LabVIEW Measurement File (.lvm)"
(https://www.ni.com/en/support/documentation/supplemental/06/specification-for-the-labview-measurement-file---lvm-.html)
and the files written by LabVIEW (see the lvm_read test files):

- Text, UTF-8 or else Latin-1. The *file header* runs from the ``LabVIEW Measurement`` line to
  the first ``***End_of_Header***`` line; each of its lines is a tag and a value. ``Separator``
  (``Tab``, ``Comma``, ``Semicolon``, ``Space`` or the character itself, which cannot be a
  letter, digit, sign, point or quote) splits every line; ``Decimal_Separator`` is ``.`` (the
  default, absent before LVM 2.0) or ``,``.
- Header values are parsed strictly: a tag the reader acts on (``Decimal_Separator``,
  ``X_Columns``, ``Time_Pref``) has one of its specified values (a value repeated in the
  following fields, ``Time_Pref<TAB>Absolute<TAB>Absolute``, counts once; differing values are
  an error); ``Channels`` and ``Samples`` are counts of at most 18 ASCII digits (not digits
  that Python's ``str.isdigit`` also accepts, such as ``²``); ``X0`` and ``Delta_X`` are plain
  decimal numbers (``inf``, ``nan``, ``1_000`` or other scripts' digits are not), and the time
  axis they give must pass :func:`pipeline.ingest.log_spec.check_time_base`.
- Then come *segments*, each a *segment header* (tags such as ``Channels``, ``Samples``,
  ``Date``, ``Time``, ``Y_Unit_Label``, ``X0``, ``Delta_X``, ending with
  ``***End_of_Header***``), a column-name line starting with ``X_Value`` and the data rows.
  Blank (whitespace-only) lines separate the file header and the segments. A per-channel tag
  value stands in the column of its channel, so tag line and name line align field by field.
- Columns named ``X_Value`` hold the X (time) of the channels to their right; a trailing
  ``Comment`` column holds optional text (rows may omit it, or the X value when
  ``X_Columns No``). Every other named column is a channel; their number must match
  ``Channels``, and each data row must reach the last channel column.
- Time: a channel whose X column holds numbers (``X_Columns One`` or ``Multi``) takes its
  times from it (finite, strictly increasing; uniform to 1e-6 gives ``dt_s``/``t0_s``, else
  explicit ``time_s``); otherwise ``t = X0 + k * Delta_X`` with ``Delta_X > 0``.
- Segments: each segment header starts one. With "one header only" LabVIEW writes every later
  acquisition under the first header, so a block of ``k * Samples`` rows (k > 1) under one
  header is split into k segments of ``Samples`` rows, each starting at X0 -- but only when no
  channel takes its time from an X column: X values say where each row lies, and a header's
  ``Samples`` then counts the rows of one write, not of an acquisition. Fewer rows than
  ``Samples`` flags the log ``"truncated"``. A file with more than one segment needs
  ``segment`` (1-based) in its ``[[logs]]`` entry.
- More rows than ``Samples`` (and not a multiple of it) are kept, timed as written
  (``X0 + k * Delta_X``), and the log is flagged ``"rows_beyond_declared"`` with the counts in
  ``header["rows_beyond_declared"]``: the file holds more than its writer declared (rows
  appended, or duplicated), so the times of the rows after the unexpected ones may be off by
  the extra rows' duration. Nothing is dropped or re-timed silently; the flag goes into the
  run's flags. With X columns the X values time every row (and ``Samples`` counts the rows of
  one write), and a duplicated row is an error (times must increase).
- A data row has at most one field more than the column-name line (a trailing separator);
  a longer row is an error, found before any parser allocates its columns.
- ``start_time`` is the segment header's ``Date`` and ``Time`` of the first channel (a naive
  :class:`~datetime.datetime`, the writer's local clock) unless ``Time_Pref`` is
  ``Relative``; a segment split off a header after the first one has none.

The data rows are parsed as :mod:`pipeline.ingest.delimited` parses them, with its two paths
(see its docstring for why the fast one exists: memory and speed on 100 MB logs):

- the *fast path* for a file with one segment header whose rows are all numbers (X columns are
  float columns like the others) and as wide as the first data row (which may stop short of
  the ``Comment`` column, or hold it empty): only the head of the file is read in Python, up to
  the first data row; pyarrow parses the rest of the file straight from disk into one float64
  array whose rows are the channels. Were there another segment, its header would not parse
  as numbers: the fast path declines, as it does for any text cell, comment or ragged row;
- the *pandas path* otherwise: the whole file is read, its segments found and each block
  parsed by :func:`pipeline.ingest.text_table.parse_block`, which explains any error.

Nothing is written next to the raw file (unlike lvm_read, which caches a pickle there).

:func:`read_header` (``pipeline check``) parses the file header and the first segment header
as the reader does, from the head of the file; a channel timed by ``Delta_X`` lasts
``Samples`` of them (the lines, without ``Samples``), one timed by an X column from its first
to its last row's X value; fewer rows than ``Samples`` flag it ``"truncated"``, and a multiple
of them needs ``segment`` as above (rows are counted, not parsed). More segment headers
without ``segment`` are the reader's error; a later segment is taken to name the channels the
first one names.
"""
from __future__ import annotations

import itertools
import mmap
import re
from dataclasses import dataclass
from datetime import datetime
from pathlib import Path

from pipeline.errors import InputError
from pipeline.ingest.log_spec import ChannelHeader, LogHeader, LogSpec, check_time_base
from pipeline.ingest.text_table import (
    FloatColumns,
    FrameColumns,
    Head,
    HeadTooShort,
    TextBlock,
    blank_chars,
    count_lines,
    count_rows,
    data_end,
    from_head,
    last_fields,
    parse_block,
    parse_head,
    read_bytes,
    read_floats,
    reader_version,
    text_encoding,
    time_base,
    trim_blank_tail,
)
from pipeline.run import RawChannel, RawLog

SUFFIXES = (".lvm",)

_MAGIC = "LabVIEW Measurement"
_END_OF_HEADER = "***End_of_Header***"
_SEPARATORS = {"Tab": "\t", "Comma": ",", "Semicolon": ";", "Space": " "}
#: How many lines above a segment header's end its blank separator line may lie.
_MAX_SEGMENT_HEADER_LINES = 64
#: File-header tags the reader acts on, and the values NI's specification gives them.
_FILE_TAG_VALUES = {"X_Columns": ("No", "One", "Multi"), "Time_Pref": ("Absolute", "Relative")}
#: A count (``Channels``, ``Samples``): ASCII digits, at most 18 (below 2**63).
_COUNT = re.compile(r"[0-9]{1,18}")
#: A header number (``X0``, ``Delta_X``) once its decimal separator is a point.
_NUMBER = re.compile(r"[-+]?([0-9]+\.?[0-9]*|\.[0-9]+)([eE][-+]?[0-9]+)?")
#: Characters a ``Separator`` cannot be: they occur inside numbers, or quote.
_NOT_SEPARATORS = set("0123456789.+-eE\"'\r\n")


def is_lvm(path: Path) -> bool:
    """Whether the file's first line starts with ``LabVIEW Measurement``."""
    with path.open("rb") as f:
        head = f.read(64)
    return head.lstrip(b"\xef\xbb\xbf").startswith(_MAGIC.encode())


def read(path: Path, spec: LogSpec) -> RawLog:
    """Read one segment of a LabVIEW Measurement file.

    Parameters
    ----------
    path : Path
        The ``.lvm`` file.
    spec : LogSpec
        The manifest's reader options; ``segment`` (1-based) selects the segment of a file
        that holds several.

    Returns
    -------
    RawLog
        The selected segment's channels keyed by column name; ``n_segments`` counts them all.

    Raises
    ------
    InputError
        For a malformed header, a missing column, a non-numeric cell, a bad time base, or
        ``segment`` missing or out of range.
    """
    log = _read_fast(path, spec)
    return log if log is not None else _read_pandas(path, spec)


def read_header(path: Path, spec: LogSpec) -> LogHeader:
    """The channels of an LVM file from its file header and first segment header (module
    docstring), checked as :func:`read` checks them; no data row is parsed.

    Raises
    ------
    InputError
        As :func:`read` does for the headers, the time base and ``segment``.
    """
    if path.stat().st_size == 0:
        raise InputError(path, "", "file is empty (0 bytes)")

    def parse(head: Head):
        cursor = _Cursor(path, head.raw, text_encoding(head.raw))
        fmt = _read_format(cursor)
        cursor.skip_blank()
        header, header_line, names, names_line = _segment_head(cursor, fmt.sep)
        block = TextBlock(path, cursor.pos, len(head.raw), cursor.line_no, fmt.sep, fmt.decimal,
                          fmt.encoding, raw=head.raw)
        first = list(itertools.islice(block.rows(), 2))
        if not first and not head.whole:
            raise HeadTooShort
        return head, fmt, _Segment(header, header_line, names, names_line, block), first

    head, fmt, segment, first = parse_head(path, parse)
    columns = _channel_columns(segment)
    n_segments = _count_segment_headers(path)
    if n_segments > 1 and spec.segment is None:
        _select(path, spec, n_segments)  # raises: which segment?
    if not first:
        raise InputError(path, "", f"segment 1 has no data rows (column names at line "
                                   f"{segment.names_line})")
    block, blank = segment.block, blank_chars(fmt.sep).encode()
    last = last_fields(block, head.size, columns[-1] + 1, _max_fields(segment), segment.names)
    times: dict[int, tuple[float, float]] = {}  # X column -> (dt, duration)
    channels = {}
    for j in columns:
        name = segment.names[j]
        if name in channels:
            raise InputError(path, name, f"two channels share this name (line "
                             f"{segment.names_line})")
        x = max((x for x in segment.x_columns() if x < j), default=None)
        if fmt.x_columns == "No" or x is None or not _cell(first[0][1], x):
            dt = segment.number("Delta_X", j)
            where = f"channel {name!r}, segment header at line {segment.header_line}"
            if dt is None:
                raise InputError(path, "Delta_X", f"missing, and no X column ({where})")
            n = segment.count("Samples", j) or count_lines(path, block.start, blank)
            check_time_base(path, "Delta_X", "X0", dt_s=dt, t0_s=segment.number("X0", j) or 0.0,
                            n=n, where=where)
            dt_duration = (dt, dt * (n - 1))
        else:
            if x not in times:
                times[x] = _x_time(block, first, last, x)
            dt_duration = times[x]
        channels[name] = ChannelHeader(name, *dt_duration, unit=segment.value("Y_Unit_Label", j))
    flags = []
    samples = {segment.count("Samples", j) for j in columns}
    if n_segments == 1 and len(samples) == 1 and (declared := samples.pop()):
        # the rows against Samples, as _Parsed.parts() and truncation() take them; line ends
        # are counted first (fast, blank lines included), the rows only if they may differ
        rows = count_lines(path, block.start, blank)
        if rows > declared:
            rows = count_rows(path, block.start, blank)
        if rows < declared:
            flags.append("truncated")  # a cut file
        elif rows > declared and rows % declared == 0 and not times:
            _select(path, spec, rows // declared)  # "one header only": which acquisition?
    return LogHeader(path=path, format="lvm", channels=channels, flags=flags)


def _cell(fields: list[str], column: int) -> str:
    return fields[column].strip() if column < len(fields) else ""


def _x_time(block: TextBlock, first: list[tuple[int, list[str]]], last: list[str] | None,
            x: int) -> tuple[float, float]:
    """``(dt, duration)`` of an X column from its first two and its last data rows."""
    rows = [(f"line {line_no}", fields) for line_no, fields in first]
    if last is not None:
        rows.append(("the last data row", last))
    t = []
    for where, fields in rows:
        text = _cell(fields, x).replace(block.decimal, ".")
        if not _NUMBER.fullmatch(text):
            raise InputError(block.path, "X_Value", f"{text[:40]!r} is not a number ({where})")
        t.append(float(text))
    if len(t) < 2 or not t[1] > t[0]:
        raise InputError(block.path, "X_Value", f"time does not increase from the first data "
                                                f"row ({rows[0][0]}) to the next")
    return t[1] - t[0], t[-1] - t[0]


def _count_segment_headers(path: Path) -> int:
    """Segment headers of the file: its ``***End_of_Header***`` lines but the file header's,
    found in the mapped file (nothing is read into Python)."""
    tag = _END_OF_HEADER.encode()
    with path.open("rb") as f, mmap.mmap(f.fileno(), 0, access=mmap.ACCESS_READ) as mm:
        count, pos = 0, mm.find(tag)
        while pos != -1:
            count, pos = count + 1, mm.find(tag, pos + len(tag))
    return max(count - 1, 0)


def _read_fast(path: Path, spec: LogSpec) -> RawLog | None:
    """The fast path (module docstring); None when it does not apply or the file is bad, and
    the pandas path must read it."""
    found = from_head(path, lambda head: _single_segment(path, head))
    if found is None:
        return None
    fmt, segment, width = found
    parsed = _parse_fast(segment, fmt.x_columns, width)
    return None if parsed is None else _raw_log(path, spec, fmt, [parsed])


def _read_pandas(path: Path, spec: LogSpec) -> RawLog:
    """The pandas path: the whole file read, every segment parsed by ``parse_block``."""
    raw = read_bytes(path)
    cursor = _Cursor(path, raw, text_encoding(raw))
    fmt = _read_format(cursor)
    parsed = [_parse_segment(seg, fmt.x_columns) for seg in _read_segments(cursor, fmt)]
    return _raw_log(path, spec, fmt, parsed)


def _raw_log(path: Path, spec: LogSpec, fmt: _Format, parsed: list[_Parsed]) -> RawLog:
    """The log of the selected segment, from every parsed block of the file."""
    parts = [(i, rows) for i, seg in enumerate(parsed) for rows in seg.parts()]
    index = _select(path, spec, len(parts))
    seg, rows = parsed[parts[index][0]], parts[index][1]
    if not rows:
        raise InputError(path, "", f"segment {index + 1} has no data rows (column names at "
                                   f"line {seg.segment.names_line})")
    channels = seg.channels(rows)
    header = {
        "file_header": fmt.tags,
        "segment_headers": [s.segment.header_json() for s in parsed],
        "segments": [{"segment_header": i + 1, "rows": len(r),
                      "first_line": parsed[i].segment.block.first_line + r.start}
                     for i, r in parts],
        "segment": index + 1,
        "columns": seg.segment.names,
        "separator": fmt.sep,
        "decimal_separator": fmt.decimal,
        "encoding": fmt.encoding,
        "engine": seg.columns.engine,
    }
    comments = seg.comments(rows)
    if comments:
        header["comments"] = comments
    flags = []
    truncated = [t for t in (s.truncation() for s in parsed) if t]
    if truncated:
        flags.append("truncated")
        header["truncated"] = truncated
    beyond = [b for b in (s.beyond_declared() for s in parsed) if b]
    if beyond:
        flags.append("rows_beyond_declared")
        header["rows_beyond_declared"] = beyond
    first_part = rows.start == 0
    return RawLog(path=path, format="lvm", reader=reader_version("lvm", seg.columns.engine),
                  channels=channels, header=header,
                  start_time=seg.segment.start_time(fmt) if first_part else None,
                  flags=flags, n_segments=len(parts))


# --- the text structure ----------------------------------------------------------------------

class _Cursor:
    """Walks the lines of the header parts of ``raw`` (data blocks are skipped, not walked)."""

    def __init__(self, path: Path, raw: bytes, encoding: str):
        self.path, self.raw, self.encoding = path, raw, encoding
        self.pos = 0
        self.line_no = 1  # of the line at self.pos

    @property
    def at_end(self) -> bool:
        return self.pos >= len(self.raw)

    def next_line(self) -> str | None:
        """The next line without its line ending, or None at the end of the file."""
        if self.at_end:
            return None
        stop = self.raw.find(b"\n", self.pos)
        stop = len(self.raw) if stop == -1 else stop
        line = self.raw[self.pos:stop].decode(self.encoding).rstrip("\r")
        self.pos, self.line_no = stop + 1, self.line_no + 1
        return line

    def skip_blank(self) -> None:
        """Move past whitespace-only lines."""
        while not self.at_end:
            pos, line_no = self.pos, self.line_no
            if (self.next_line() or "").strip():
                self.pos, self.line_no = pos, line_no
                return

    def jump(self, pos: int) -> None:
        """Move to ``pos`` (a line start after the current position), counting lines."""
        if pos < len(self.raw):  # no need to count the lines of the last block
            self.line_no += self.raw.count(b"\n", self.pos, pos)
        self.pos = pos


@dataclass
class _Segment:
    """A segment header, its column names and its block of data rows."""

    header: dict[str, list[str]]  # tag -> values; values[j - 1] belongs to column j
    header_line: int
    names: list[str]
    names_line: int
    block: TextBlock

    def header_json(self) -> dict[str, list[str]]:
        return {tag: _strip_trailing(values) for tag, values in self.header.items()}

    def value(self, tag: str, column: int) -> str:
        """The tag's value in the column of a channel (``""`` when absent)."""
        values = self.header.get(tag, [])
        return values[column - 1].strip() if 0 < column <= len(values) else ""

    def number(self, tag: str, column: int) -> float | None:
        """The tag's value for a column as a number (None when empty)."""
        text = self.value(tag, column)
        if not text:
            return None
        number = text.replace(self.block.decimal, ".")
        if not _NUMBER.fullmatch(number):
            raise InputError(self.block.path, tag, f"{text[:40]!r} is not a number (segment "
                             f"header at line {self.header_line}, column "
                             f"{self.names[column]!r})")
        return float(number)

    def count(self, tag: str, column: int) -> int | None:
        """The tag's value for a column as a count (None when empty)."""
        text = self.value(tag, column)
        if not text:
            return None
        if not _COUNT.fullmatch(text):
            raise InputError(self.block.path, tag, f"{text[:40]!r} is not a count of at most "
                             f"18 digits (segment header at line {self.header_line}, column "
                             f"{self.names[column] if column < len(self.names) else column!r})")
        return int(text)

    def start_time(self, fmt: _Format) -> datetime | None:
        if fmt.time_pref == "Relative":
            return None
        column = self.channel_columns()[0]
        return _timestamp(self.value("Date", column), self.value("Time", column))

    def x_columns(self) -> list[int]:
        return [j for j, name in enumerate(self.names) if name == "X_Value"]

    def comment_column(self) -> int | None:
        return len(self.names) - 1 if self.names[-1] == "Comment" else None

    def channel_columns(self) -> list[int]:
        skip = {*self.x_columns(), self.comment_column()}
        return [j for j in range(len(self.names)) if j not in skip]


@dataclass(frozen=True)
class _Format:
    """What the file header says of the whole file: its tags, separator and decimal
    separator; and the file's text encoding."""

    tags: dict
    sep: str
    decimal: str
    encoding: str
    x_columns: str | None  # None when the file header does not say
    time_pref: str | None


def _read_format(cursor: _Cursor) -> _Format:
    tags, sep = _read_file_header(cursor)
    path = cursor.path
    return _Format(tags, sep, _decimal_separator(path, tags, sep), cursor.encoding,
                   _file_tag(path, tags, "X_Columns"), _file_tag(path, tags, "Time_Pref"))


def _one_value(path: Path, tags: dict, tag: str) -> str | None:
    """A file-header tag's value; a value repeated in the following fields counts once."""
    value = tags.get(tag)
    if isinstance(value, list):
        if len(set(value)) != 1:
            raise InputError(path, tag, f"the file header gives several values {value[:4]!r}; "
                                        "expected one")
        value = value[0]
    return value


def _file_tag(path: Path, tags: dict, tag: str) -> str | None:
    """A file-header tag the reader acts on, as its specified spelling (None when absent)."""
    value = _one_value(path, tags, tag)
    if value is None or value == "":
        return None
    allowed = _FILE_TAG_VALUES[tag]
    for spelling in allowed:
        if value.strip().lower() == spelling.lower():
            return spelling
    raise InputError(path, tag, f"{value[:40]!r} is not one of {list(allowed)}")


def _read_file_header(cursor: _Cursor) -> tuple[dict, str]:
    """The file header's tags and the field separator."""
    lines = []
    while True:
        line = cursor.next_line()
        if line is None:
            raise InputError(cursor.path, "", f"not a LabVIEW Measurement file: no "
                             f"{_END_OF_HEADER} line ends the file header")
        if not lines and not line.lstrip("\ufeff").startswith(_MAGIC):
            raise InputError(cursor.path, "", f"not a LabVIEW Measurement file: line 1 does not "
                             f"start with {_MAGIC!r}")
        if line.startswith(_END_OF_HEADER):
            break
        lines.append(line)
    sep = _separator(cursor.path, lines)
    header = {}
    for line in lines[1:]:
        tag, *values = line.split(sep)
        values = _strip_trailing(values)
        header[tag.strip()] = values[0] if len(values) == 1 else (values or "")
    return header, sep


def _separator(path: Path, lines: list[str]) -> str:
    """The separator the ``Separator`` tag names (tab when the tag is absent)."""
    for line in lines:
        if line.startswith("Separator") and len(line) > len("Separator"):
            # the tag's own line is split by the character that follows the tag
            value = line[len("Separator") + 1:].strip() or line[len("Separator")]
            sep = _SEPARATORS.get(value, value)
            if len(sep) != 1 or sep in _NOT_SEPARATORS:
                raise InputError(path, "Separator", f"unknown separator {value[:40]!r}; "
                                 f"expected one of {sorted(_SEPARATORS)} or a single character "
                                 "that is not part of a number or a quote")
            return sep
    return "\t"


def _decimal_separator(path: Path, file_header: dict, sep: str) -> str:
    decimal = _one_value(path, file_header, "Decimal_Separator") or "."
    if decimal not in (".", ",") or decimal == sep:
        raise InputError(path, "Decimal_Separator", f"{decimal[:40]!r} is not a usable decimal "
                         f"separator with separator {sep!r}; expected '.' or ','")
    return decimal


def _read_segments(cursor: _Cursor, fmt: _Format) -> list[_Segment]:
    segments = []
    while True:
        cursor.skip_blank()
        if cursor.at_end:
            return segments
        segments.append(_read_segment(cursor, fmt))


def _read_segment(cursor: _Cursor, fmt: _Format) -> _Segment:
    path, raw = cursor.path, cursor.raw
    header, header_line, names, names_line = _segment_head(cursor, fmt.sep)
    start, first_line = cursor.pos, cursor.line_no
    next_header = raw.find(_END_OF_HEADER.encode(), start)
    stop = len(raw) if next_header == -1 else _header_start(path, raw, start, next_header)
    block = TextBlock(path, start, trim_blank_tail(raw, start, stop), first_line, fmt.sep,
                      fmt.decimal, fmt.encoding, raw=raw)
    cursor.jump(stop)
    return _Segment(header, header_line, names, names_line, block)


def _single_segment(path: Path, head: Head) -> tuple[_Format, _Segment, int] | None:
    """From the head of the file: its format, its first segment (the block running to the end
    of the file, its bytes not read) and the number of fields of the first data row; None when
    the head shows a second segment header. The head's encoding is the file's if the fast parse
    succeeds (as in :mod:`pipeline.ingest.delimited`: the rest is ASCII numbers)."""
    cursor = _Cursor(path, head.raw, text_encoding(head.raw))
    fmt = _read_format(cursor)
    cursor.skip_blank()
    header, header_line, names, names_line = _segment_head(cursor, fmt.sep)
    start, first_line = cursor.pos, cursor.line_no
    if head.raw.find(_END_OF_HEADER.encode(), start) != -1:
        return None
    width = TextBlock(path, start, len(head.raw), first_line, fmt.sep, fmt.decimal,
                      fmt.encoding, raw=head.raw).width()
    if width == 0:
        raise HeadTooShort  # no data row in the head
    end = data_end(path, start, head.size)
    if end is None:
        return None
    block = TextBlock(path, start, end, first_line, fmt.sep, fmt.decimal, fmt.encoding)
    segment = _Segment(header, header_line, names, names_line, block)
    _channel_columns(segment)  # raises for a bad header
    return fmt, segment, width


def _segment_head(cursor: _Cursor, sep: str) -> tuple[dict[str, list[str]], int, list[str], int]:
    """The segment header at the cursor and the column-name line after it: ``(header, line of
    the header, names, line of the names)``; the cursor is left at the first data row."""
    path = cursor.path
    header_line = cursor.line_no
    header: dict[str, list[str]] = {}
    while True:
        line = cursor.next_line()
        if line is None:
            raise InputError(path, f"line {header_line}", f"the segment header starting here "
                             f"has no {_END_OF_HEADER} line (file cut short?)")
        tag, *values = line.split(sep)
        if tag == _END_OF_HEADER:
            break
        header[tag.strip()] = values
    cursor.skip_blank()
    names_line = cursor.line_no
    names = _strip_trailing([name.strip() for name in (cursor.next_line() or "").split(sep)])
    if not names or names[0] != "X_Value":
        raise InputError(path, f"line {names_line}", "expected the column-name line (X_Value "
                         "...) after the segment header")
    return header, header_line, names, names_line


def _header_start(path: Path, raw: bytes, start: int, end_of_header: int) -> int:
    """Start of the segment header whose end tag is at ``end_of_header``: the line after the
    blank line that separates it from the data above."""
    pos = raw.rfind(b"\n", start, end_of_header)  # end of the line above the end tag
    for _ in range(_MAX_SEGMENT_HEADER_LINES):
        if pos == -1:
            break
        above = raw.rfind(b"\n", start, pos)
        if not raw[(start if above == -1 else above + 1):pos].strip():
            return pos + 1
        pos = above
    line_no = raw.count(b"\n", 0, end_of_header) + 1
    raise InputError(path, f"line {line_no}", f"{_END_OF_HEADER} without a segment header "
                     "after a blank line")


# --- values ----------------------------------------------------------------------------------

@dataclass
class _Parsed:
    """A segment with its data rows parsed."""

    segment: _Segment
    columns: FloatColumns | FrameColumns
    x_columns_tag: str | None  # the file header's X_Columns

    def n_rows(self) -> int:
        return self.columns.n_rows

    def time_column(self, column: int) -> int | None:
        """The X column that gives the channel in ``column`` its times, if it holds any."""
        if self.x_columns_tag == "No":
            return None
        x = max((x for x in self.segment.x_columns() if x < column), default=None)
        if x is None or self.columns.is_missing(x):
            return None
        return x

    def uses_x(self) -> bool:
        return any(self.time_column(j) is not None for j in self.segment.channel_columns())

    def samples(self) -> int | None:
        """The header's ``Samples`` when every channel states the same positive count."""
        counts = {self.segment.count("Samples", j) for j in self.segment.channel_columns()}
        if len(counts) != 1:
            return None
        count = counts.pop()
        return count if count else None

    def parts(self) -> list[range]:
        """The row ranges of the segments this block holds (several only for "one header only"
        files without X columns, see the module docstring)."""
        n, samples = self.n_rows(), self.samples()
        if samples and n > samples and n % samples == 0 and not self.uses_x():
            return [range(k, k + samples) for k in range(0, n, samples)]
        return [range(n)]

    def truncation(self) -> dict | None:
        samples = self.samples()
        if samples and self.n_rows() < samples:
            return {"segment_header_line": self.segment.header_line,
                    "declared_samples": samples, "rows": self.n_rows()}
        return None

    def beyond_declared(self) -> dict | None:
        """The counts when the block holds more rows than ``Samples`` and is not split into
        acquisitions of ``Samples`` rows (module docstring). With X columns ``Samples``
        counts the rows of one write, and more rows are the rule."""
        samples = self.samples()
        if samples and self.n_rows() > samples and not self.uses_x() and len(self.parts()) == 1:
            return {"segment_header_line": self.segment.header_line,
                    "declared_samples": samples, "rows": self.n_rows()}
        return None

    def channels(self, rows: range) -> dict[str, RawChannel]:
        """The channels of the segment made of ``rows``."""
        seg = self.segment
        times = {}  # X column -> time-base keywords, shared by the channels it serves
        channels = {}
        for j in seg.channel_columns():
            name = seg.names[j]
            if name in channels:
                raise InputError(seg.block.path, name, f"two channels share this name (line "
                                 f"{seg.names_line})")
            values = self.columns.floats(j, name)[rows.start:rows.stop]
            x = self.time_column(j)
            if x is not None:  # X columns only exist in blocks that are not split
                if x not in times:
                    t = self.columns.floats(x, "X_Value")
                    times[x] = time_base(seg.block, "X_Value", t)
                timebase = times[x]
            else:
                timebase = self._delta_x(j)
            channels[name] = RawChannel(name=name, values=values,
                                        unit=seg.value("Y_Unit_Label", j),
                                        properties=self._properties(j, x), **timebase)
        return channels

    def _delta_x(self, column: int) -> dict:
        seg = self.segment
        dt = seg.number("Delta_X", column)
        where = f"channel {seg.names[column]!r}, segment header at line {seg.header_line}"
        if dt is None:
            raise InputError(seg.block.path, "Delta_X", f"missing, and no X column ({where})")
        t0 = seg.number("X0", column) or 0.0
        check_time_base(seg.block.path, "Delta_X", "X0", dt_s=dt, t0_s=t0, n=self.n_rows(),
                        where=where)
        return {"dt_s": dt, "t0_s": t0}

    def _properties(self, column: int, x_column: int | None) -> dict:
        seg = self.segment
        properties = {"column": column, "x_column": x_column}
        for tag in seg.header:
            if tag != "Channels" and seg.value(tag, column):
                properties[tag] = seg.value(tag, column)
        return properties

    def comments(self, rows: range) -> list[str]:
        """The Comment column's texts for ``rows`` (``""`` where empty), or [] if all empty."""
        column = self.segment.comment_column()
        return [] if column is None else self.columns.texts(column, rows)


def _parse_segment(segment: _Segment, x_columns_tag: str | None) -> _Parsed:
    """The pandas path's parse of a segment's block."""
    min_fields = _channel_columns(segment)[-1] + 1
    columns = parse_block(segment.block, segment.names, min_fields=min_fields,
                          max_fields=_max_fields(segment))
    return _Parsed(segment, columns, x_columns_tag)


def _parse_fast(segment: _Segment, x_columns_tag: str | None, width: int) -> _Parsed | None:
    """The fast path's parse of a segment's block, ``width`` fields a row; None when it does
    not apply: a row short of the last channel, a comment, anything but numbers."""
    if width <= _channel_columns(segment)[-1] or width > _max_fields(segment):
        return None
    values = read_floats(segment.block, width)
    if values is None:
        return None
    columns = FloatColumns(values)
    comment = segment.comment_column()
    if comment is not None and not columns.is_missing(comment):
        return None  # numbers in the Comment column: the pandas path keeps their text
    return _Parsed(segment, columns, x_columns_tag)


def _max_fields(segment: _Segment) -> int:
    """The most fields a data row may have: the named columns and a trailing separator."""
    return len(segment.names) + 1


def _channel_columns(segment: _Segment) -> list[int]:
    """The segment's channel columns, checked against its ``Channels`` tag."""
    channel_columns = segment.channel_columns()
    declared = segment.count("Channels", 1)
    if not channel_columns or declared != len(channel_columns):
        raise InputError(segment.block.path, "Channels", f"the segment header (line "
                         f"{segment.header_line}) says {segment.value('Channels', 1)!r} "
                         f"channels, the column-name line (line {segment.names_line}) names "
                         f"{len(channel_columns)}")
    return channel_columns


def _select(path: Path, spec: LogSpec, n: int) -> int:
    """0-based index of the segment to read."""
    field = f"{spec.field}.segment"
    if n == 0:
        raise InputError(path, "", "the file holds no segment")
    if spec.segment is None:
        if n > 1:
            raise InputError(path, field, f"file holds {n} segments; set segment = 1..{n} to "
                                          "choose one")
        return 0
    if not 1 <= spec.segment <= n:
        raise InputError(path, field, f"segment {spec.segment} does not exist: the file holds "
                                      f"{n} segment(s), 1..{n}")
    return spec.segment - 1


def _timestamp(date: str, time: str) -> datetime | None:
    """``2013/02/19`` and ``09:51:40,72718906`` (comma or point, any number of fractional
    digits, kept to the microsecond) as a naive datetime; None if they do not parse."""
    hms, _, fraction = time.replace(",", ".").partition(".")
    try:
        stamp = datetime.strptime(f"{date} {hms}", "%Y/%m/%d %H:%M:%S")
    except ValueError:
        return None
    micro = int(fraction[:6].ljust(6, "0")) if fraction.isascii() and fraction.isdigit() else 0
    return stamp.replace(microsecond=micro)


def _strip_trailing(values: list[str]) -> list[str]:
    """``values`` without the empty fields that trailing separators leave (one pass: a line
    may end in 100,000 separators)."""
    end = len(values)
    while end and not values[end - 1].strip():
        end -= 1
    return values[:end]
