"""Writers for the DAQ file formats the lab's loggers produce: NI TDMS, LabVIEW .lvm, delimited text.

File writing only, no physics: the caller hands over the numbers to store. Each format has a
writer taking whole arrays (``write_tdms``, ``write_lvm``, ``write_delimited``) and a streaming
one taking an iterable of chunks (``*_stream``), so a benchmark can write a file of ~100 MB
without holding it in memory. Nothing here reads the clock: every timestamp in a file comes from
the caller, so the same input gives byte-identical files.

Layouts follow real files (``../shared/data/external/README.md``): LVM as LabVIEW's
Writer_Version 2 (``lvm/short.lvm``) or the older 0.92 writer without a Decimal_Separator key
(``lvm/no_decimal_separator.lvm``); TDMS through npTDMS's ``TdmsWriter``, one segment per DAQ
read as a logging VI writes it, with the waveform properties LabVIEW stores.
"""
from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping, Sequence
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np
from nptdms import ChannelObject, GroupObject, RootObject, TdmsWriter

#: Rows formatted and written per chunk by the text writers.
CHUNK_ROWS = 20000


# --------------------------------------------------------------------------------------------
# TDMS
# --------------------------------------------------------------------------------------------


def waveform_properties(
    increment_s: float, start_time: datetime | np.datetime64, unit: str, *, start_offset_s: float = 0.0
) -> dict[str, Any]:
    """The per-channel properties LabVIEW writes for a waveform channel.

    Parameters
    ----------
    increment_s : float, s
        Sampling interval (``wf_increment``).
    start_time : datetime or numpy.datetime64
        Absolute time of the first sample (``wf_start_time``), UTC.
    unit : str
        Unit label of the stored values (``unit_string``).
    start_offset_s : float, s
        ``wf_start_offset``, the first sample's time relative to ``wf_start_time``.
    """
    return {
        "wf_start_time": _datetime64(start_time),
        "wf_start_offset": float(start_offset_s),
        "wf_increment": float(increment_s),
        "wf_xname": "Time",
        "wf_xunit_string": "s",
        "unit_string": unit,
    }


def _datetime64(value: datetime | np.datetime64) -> np.datetime64:
    if isinstance(value, np.datetime64):
        return value.astype("datetime64[us]")
    if value.tzinfo is not None:  # TDMS timestamps are UTC; numpy wants naive UTC
        value = value.astimezone(UTC).replace(tzinfo=None)
    return np.datetime64(value, "us")


def write_tdms(
    path: Path,
    channels: Mapping[str, tuple[np.ndarray, Mapping[str, Any]]],
    *,
    root_properties: Mapping[str, Any] | None = None,
    group_properties: Mapping[str, Mapping[str, Any]] | None = None,
    segment_samples: int = 1000,
) -> None:
    """Write channels to a TDMS file in segments of ``segment_samples`` samples.

    Parameters
    ----------
    path : Path
    channels : mapping
        ``{"Group/Channel": (values, properties)}``; all value arrays have the same length.
        Properties (e.g. from :func:`waveform_properties`) go into the first segment only.
    root_properties, group_properties : mapping, optional
        File properties, and ``{group: properties}``.
    segment_samples : int
        Samples per channel per segment, as a DAQ loop writes them.
    """
    arrays = {name: np.asarray(values) for name, (values, _) in channels.items()}
    lengths = {len(a) for a in arrays.values()}
    if len(lengths) > 1:
        raise ValueError(f"channels differ in length: {sorted(lengths)}")
    n = lengths.pop() if lengths else 0
    layout = {name: props for name, (_, props) in channels.items()}
    chunks = ({name: a[i:i + segment_samples] for name, a in arrays.items()} for i in range(0, n, segment_samples))
    write_tdms_stream(path, layout, chunks, root_properties=root_properties, group_properties=group_properties)


def write_tdms_stream(
    path: Path,
    layout: Mapping[str, Mapping[str, Any]],
    chunks: Iterable[Mapping[str, np.ndarray]],
    *,
    root_properties: Mapping[str, Any] | None = None,
    group_properties: Mapping[str, Mapping[str, Any]] | None = None,
) -> None:
    """Write a TDMS file one segment per chunk.

    Parameters
    ----------
    path : Path
    layout : mapping
        ``{"Group/Channel": properties}`` in the order the channels are to appear.
    chunks : iterable of mapping
        Each ``{"Group/Channel": values}`` for every channel of ``layout``: one segment.
    root_properties, group_properties : mapping, optional
    """
    split = {name: _split_path(name) for name in layout}
    groups = list(dict.fromkeys(group for group, _ in split.values()))
    group_properties = group_properties or {}
    with TdmsWriter(str(path)) as writer:
        first = True
        for chunk in chunks:
            objects: list[Any] = []
            if first:
                objects.append(RootObject(dict(root_properties or {})))
                objects.extend(GroupObject(g, dict(group_properties.get(g, {}))) for g in groups)
            for name, (group, channel) in split.items():
                props = dict(layout[name]) if first else None
                objects.append(ChannelObject(group, channel, np.asarray(chunk[name]), properties=props))
            writer.write_segment(objects)
            first = False


def _split_path(name: str) -> tuple[str, str]:
    group, sep, channel = name.rpartition("/")  # group names may hold '/', channel names not
    if not sep or not group or not channel:
        raise ValueError(f"TDMS channel {name!r} must be 'group/channel'")
    return group, channel


# --------------------------------------------------------------------------------------------
# LabVIEW Measurement (.lvm)
# --------------------------------------------------------------------------------------------

#: LVM writer styles: LabVIEW's Writer_Version 2 (``short.lvm``), and the 0.92 writer that has
#: no Decimal_Separator key (numbers with '.', header times with ',': ``no_decimal_separator.lvm``).
LVM_WRITERS = ("2", "0.92")


def _lvm_exponent(value: float, digits: int, decimal: str) -> str:
    """LabVIEW's %E: ``3,906250E-5``, ``0,0000000000000000E+0`` (no zero-padded exponent)."""
    mantissa, exponent = f"{value:.{digits}E}".split("E")
    return f"{mantissa}E{int(exponent):+d}".replace(".", decimal)


def _lvm_time(moment: datetime, decimal: str, fraction_digits: int) -> str:
    fraction = f"{moment.microsecond:06d}".ljust(fraction_digits, "0")[:fraction_digits]
    return f"{moment:%H:%M:%S}{decimal}{fraction}"


def lvm_header(
    names: Sequence[str],
    units: Sequence[str],
    n_samples: int,
    *,
    delta_x_s: float,
    start: datetime,
    x0_s: float = 0.0,
    decimal: str = ".",
    x_columns: str = "No",
    writer_version: str = "2",
    operator: str = "flume",
) -> str:
    """The file header, segment header and column-name line of a single-segment LVM file.

    Parameters
    ----------
    names, units : sequence of str
        Channel (column) names and their ``Y_Unit_Label``.
    n_samples : int
        Rows that follow (``Samples``).
    delta_x_s, x0_s : float, s
        ``Delta_X`` and ``X0``.
    start : datetime
        Date and time of the first sample (file and segment ``Date``/``Time``).
    decimal : str
        ``"."`` or ``","``; writer "0.92" supports only ``"."`` (it has no Decimal_Separator key).
    x_columns : str
        ``"No"`` (empty X field) or ``"One"`` (one X column).
    writer_version : str
        ``"2"`` or ``"0.92"`` (:data:`LVM_WRITERS`).
    """
    if writer_version not in LVM_WRITERS:
        raise ValueError(f"writer_version must be one of {LVM_WRITERS}")
    if x_columns not in ("No", "One"):
        raise ValueError("x_columns must be 'No' or 'One'")
    if writer_version == "0.92" and decimal != ".":
        raise ValueError("the 0.92 writer has no Decimal_Separator key: decimal must be '.'")
    n = len(names)
    legacy = writer_version == "0.92"
    time_decimal = "," if legacy else decimal  # the 0.92 writer stamps times with a comma
    time_digits = 6 if legacy else 19
    file_lines = [
        "LabVIEW Measurement\t",
        f"Writer_Version\t{writer_version}",
        f"Reader_Version\t{'1' if legacy else '2'}",
        "Separator\tTab",
        *([] if legacy else [f"Decimal_Separator\t{decimal}"]),
        "Multi_Headings\tYes",
        f"X_Columns\t{x_columns}",
        "Time_Pref\tAbsolute",
        f"Operator\t{operator}",
        f"Date\t{start:%Y/%m/%d}",
        f"Time\t{_lvm_time(start, time_decimal, time_digits)}",
        "***End_of_Header***\t",
        "\t",
    ]
    delta = f"{delta_x_s:.6f}" if legacy else _lvm_exponent(delta_x_s, 6, decimal)

    def row(label: str, values: Sequence[str]) -> str:
        return "\t".join([label, *values]) + "\t"

    segment_lines = [
        row("Channels", [str(n)] + [""] * (n - 1)),
        row("Samples", [str(n_samples)] * n),
        row("Date", [f"{start:%Y/%m/%d}"] * n),
        row("Time", [_lvm_time(start, time_decimal, time_digits)] * n),
        row("Y_Unit_Label", list(units)),
        row("X_Dimension", ["Time"] * n),
        row("X0", [_lvm_exponent(x0_s, 16, decimal)] * n),
        row("Delta_X", [delta] * n),
        "***End_of_Header***" + "\t" * (n + 1),
        "\t".join(["X_Value", *names, "Comment"]),
    ]
    return "\n".join(file_lines + segment_lines) + "\n"


def write_lvm(
    path: Path,
    columns: Mapping[str, np.ndarray],
    *,
    units: Sequence[str],
    delta_x_s: float,
    start: datetime,
    x0_s: float = 0.0,
    decimal: str = ".",
    x_columns: str = "No",
    writer_version: str = "2",
    operator: str = "flume",
    value_format: str = "%.6f",
    chunk_rows: int = CHUNK_ROWS,
) -> None:
    """Write equally sampled columns as a single-segment LabVIEW Measurement file.

    Parameters
    ----------
    path : Path
    columns : mapping
        ``{name: values}`` of equal length.
    units : sequence of str
        One ``Y_Unit_Label`` per column.
    delta_x_s, x0_s, start, decimal, x_columns, writer_version, operator
        See :func:`lvm_header`.
    value_format : str
        printf format of a value (LabVIEW's default is 6 decimals).
    chunk_rows : int
        Rows formatted and written at a time.
    """
    names = list(columns)
    data = [np.asarray(columns[name], dtype=float) for name in names]
    n = len(data[0]) if data else 0
    if any(len(d) != n for d in data):
        raise ValueError("LVM columns differ in length")
    chunks = (np.column_stack([d[i:i + chunk_rows] for d in data]) for i in range(0, n, chunk_rows))
    write_lvm_stream(
        path, names, units, n, chunks, delta_x_s=delta_x_s, start=start, x0_s=x0_s, decimal=decimal,
        x_columns=x_columns, writer_version=writer_version, operator=operator, value_format=value_format,
    )


def write_lvm_stream(
    path: Path,
    names: Sequence[str],
    units: Sequence[str],
    n_samples: int,
    chunks: Iterable[np.ndarray],
    *,
    delta_x_s: float,
    start: datetime,
    x0_s: float = 0.0,
    decimal: str = ".",
    x_columns: str = "No",
    writer_version: str = "2",
    operator: str = "flume",
    value_format: str = "%.6f",
) -> None:
    """Write an LVM file from row chunks (2-D arrays, one column per name) totalling
    ``n_samples`` rows; see :func:`write_lvm`. X values (``X_Columns One``) are
    ``x0 + k delta_x``, with 6 decimals as LabVIEW writes them."""
    header = lvm_header(
        names, units, n_samples, delta_x_s=delta_x_s, start=start, x0_s=x0_s, decimal=decimal,
        x_columns=x_columns, writer_version=writer_version, operator=operator,
    )
    lead = "%.6f\t" if x_columns == "One" else "\t"
    row_format = lead + "\t".join([value_format] * len(names))
    written = 0
    with open(path, "w", encoding="latin-1", newline="\n") as out:
        out.write(header)
        for chunk in chunks:
            block = np.asarray(chunk, dtype=float).reshape(-1, len(names))
            if x_columns == "One":
                x = x0_s + delta_x_s * np.arange(written, written + len(block))
                block = np.column_stack([x, block])
            out.write(_format_rows(block, row_format, decimal))
            written += len(block)
    if written != n_samples:
        raise ValueError(f"{path}: header says {n_samples} samples, {written} rows written")


def _format_rows(block: np.ndarray, row_format: str, decimal: str) -> str:
    """Rows of numbers as text lines (each ending with a newline); '.' becomes ``decimal``."""
    if len(block) == 0:
        return ""
    text = "\n".join(row_format % tuple(row) for row in block.tolist()) + "\n"
    return text.replace(".", decimal) if decimal != "." else text


# --------------------------------------------------------------------------------------------
# Delimited text
# --------------------------------------------------------------------------------------------


def write_delimited(
    path: Path,
    columns: Mapping[str, np.ndarray],
    *,
    delimiter: str = ",",
    decimal: str = ".",
    preamble: Sequence[str] = (),
    units: Sequence[str] | None = None,
    value_format: str | Sequence[str] = "%.6f",
    chunk_rows: int = CHUNK_ROWS,
) -> None:
    """Write columns as delimited text: preamble lines, the names, optionally a units row, rows.

    In a manifest the file is read with ``delimiter``, ``decimal``, ``skip_rows =
    len(preamble)``, ``units_row = units is not None`` (README, input contract).

    Parameters
    ----------
    path : Path
    columns : mapping
        ``{name: values}`` of equal length (a time column is just a column).
    delimiter : str
    decimal : str
        ``"."`` or ``","`` (then the delimiter must not be ``","``).
    preamble : sequence of str
        Lines written before the column names (logger banner).
    units : sequence of str, optional
        One unit label per column, written as the line after the names.
    value_format : str or sequence of str
        printf format for every column, or one per column.
    chunk_rows : int
    """
    names = list(columns)
    data = [np.asarray(columns[name], dtype=float) for name in names]
    n = len(data[0]) if data else 0
    if any(len(d) != n for d in data):
        raise ValueError("delimited columns differ in length")
    chunks = (np.column_stack([d[i:i + chunk_rows] for d in data]) for i in range(0, n, chunk_rows))
    write_delimited_stream(
        path, names, chunks, delimiter=delimiter, decimal=decimal, preamble=preamble, units=units,
        value_format=value_format,
    )


def write_delimited_stream(
    path: Path,
    names: Sequence[str],
    chunks: Iterable[np.ndarray],
    *,
    delimiter: str = ",",
    decimal: str = ".",
    preamble: Sequence[str] = (),
    units: Sequence[str] | None = None,
    value_format: str | Sequence[str] = "%.6f",
) -> None:
    """Write delimited text from row chunks (2-D arrays, one column per name); see
    :func:`write_delimited`."""
    if decimal not in (".", ","):
        raise ValueError("decimal must be '.' or ','")
    if decimal == delimiter:
        raise ValueError("the decimal separator cannot also be the delimiter")
    formats = [value_format] * len(names) if isinstance(value_format, str) else list(value_format)
    if len(formats) != len(names):
        raise ValueError("one value format per column")
    if units is not None and len(units) != len(names):
        raise ValueError("one unit per column")
    row_format = delimiter.join(formats)
    with open(path, "w", encoding="utf-8", newline="\n") as out:
        for line in _header_lines(names, preamble, units, delimiter):
            out.write(line + "\n")
        for chunk in chunks:
            out.write(_format_rows(np.asarray(chunk, dtype=float).reshape(-1, len(names)), row_format, decimal))


def _header_lines(
    names: Sequence[str], preamble: Sequence[str], units: Sequence[str] | None, delimiter: str
) -> Iterator[str]:
    yield from preamble
    yield delimiter.join(names)
    if units is not None:
        yield delimiter.join(units)
