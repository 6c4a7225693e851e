"""Mutations of a seed file: each ``mutator(rng, data) -> bytes``.

Byte mutations apply to every format; text mutations to LVM and delimited text (they work on
lines, fields, numbers and header values); ``tdms_random_properties`` writes a fresh TDMS file
with npTDMS whose waveform and other properties have random types and values. A mutation in
:data:`PRESERVING` must not change what a reader reads (the harness compares the read with
the seed's).
"""
from __future__ import annotations

import io
import re
from collections.abc import Callable

import numpy as np

Mutator = Callable[[np.random.Generator, bytes], bytes]

#: Values a number or a header value is replaced with: huge, negative, non-finite, odd digits.
ODD_VALUES = [
    "0", "-1", "-0", "1e308", "1e309", "-1e309", "1e-320", "nan", "NaN", "inf", "-inf",
    "Infinity", "9" * 5000, "9" * 40, "-" + "9" * 30, "\u0663", "\u0661\u0662\u0663", "\u00b2",
    "\uff11\uff12", "1,5", "1.5.5", "0x10", "1_000", " ", "", "\"", "\"1\"", "\x00", "\u00e9",
    "1e", ".", "-", "+", "1\r2", "TRUE", "2026/13/45", "25:61:61,5",
]
_NUMBER = re.compile(rb"[-+]?\d+(?:[.,]\d+)?(?:[eE][-+]?\d+)?")


def _choice(rng: np.random.Generator, items):
    return items[int(rng.integers(len(items)))]


# --- bytes -----------------------------------------------------------------------------------

def identity(rng, data: bytes) -> bytes:
    """The seed itself (for tests of the harness)."""
    return data


def flip_bytes(rng, data: bytes) -> bytes:
    out = bytearray(data)
    for _ in range(int(rng.integers(1, 9))):
        if out:
            out[int(rng.integers(len(out)))] ^= 1 << int(rng.integers(8))
    return bytes(out)


def random_bytes(rng, data: bytes) -> bytes:
    """A few bytes overwritten with random or special values (NUL, quote, CR, FF, 0xFF)."""
    out = bytearray(data)
    special = b'\x00"\r\n\x0c\xff\t;,. '
    for _ in range(int(rng.integers(1, 5))):
        if out:
            value = special[int(rng.integers(len(special)))] if rng.random() < 0.5 else int(
                rng.integers(256))
            out[int(rng.integers(len(out)))] = value
    return bytes(out)


def truncate(rng, data: bytes) -> bytes:
    return data[:int(rng.integers(len(data) + 1))]


def insert_bytes(rng, data: bytes) -> bytes:
    pos = int(rng.integers(len(data) + 1))
    return data[:pos] + rng.bytes(int(rng.integers(1, 64))) + data[pos:]


def delete_span(rng, data: bytes) -> bytes:
    start = int(rng.integers(len(data) + 1))
    return data[:start] + data[start + int(rng.integers(1, 256)):]


def duplicate_span(rng, data: bytes) -> bytes:
    start = int(rng.integers(len(data) + 1))
    span = data[start:start + int(rng.integers(1, 512))]
    return data[:start] + span + data[start:]


def overwrite_int(rng, data: bytes) -> bytes:
    """A 4- or 8-byte integer overwritten with an extreme value (lengths, counts, offsets)."""
    if len(data) < 8:
        return data
    size = _choice(rng, [4, 8])
    value = _choice(rng, [0, 1, 2**31 - 1, 2**32 - 1, 2**63 - 1, 2**64 - 1, 2**20, 2**40])
    pos = int(rng.integers(len(data) - size + 1))
    return data[:pos] + (value % 2 ** (8 * size)).to_bytes(size, "little") + data[pos + size:]


BYTE_MUTATORS: list[Mutator] = [flip_bytes, random_bytes, truncate, insert_bytes, delete_span,
                                duplicate_span, overwrite_int]


# --- text ------------------------------------------------------------------------------------

def _lines(data: bytes) -> list[bytes]:
    return data.split(b"\n")


def delete_lines(rng, data: bytes) -> bytes:
    lines = _lines(data)
    start = int(rng.integers(len(lines)))
    del lines[start:start + int(rng.integers(1, 4))]
    return b"\n".join(lines)


def duplicate_lines(rng, data: bytes) -> bytes:
    lines = _lines(data)
    start = int(rng.integers(len(lines)))
    block = lines[start:start + int(rng.integers(1, 40))]
    lines[start:start] = block * int(rng.integers(1, 3))
    return b"\n".join(lines)


def swap_lines(rng, data: bytes) -> bytes:
    lines = _lines(data)
    i, j = rng.integers(len(lines), size=2)
    lines[i], lines[j] = lines[j], lines[i]
    return b"\n".join(lines)


def insert_odd_line(rng, data: bytes) -> bytes:
    """A form-feed, whitespace-only, delimiter-only or lone-quote line."""
    lines = _lines(data)
    line = _choice(rng, [b"\x0c", b" ", b"\t", b"\v", b"\r", b" \x0c ", b";", b",", b"\t\t",
                         b'"', b"#", b"\x00"])
    lines.insert(int(rng.integers(len(lines) + 1)), line)
    return b"\n".join(lines)


def replace_number(rng, data: bytes) -> bytes:
    matches = list(_NUMBER.finditer(data))
    if not matches:
        return data
    m = _choice(rng, matches)
    value = _choice(rng, ODD_VALUES).encode("utf-8")
    return data[:m.start()] + value + data[m.end():]


def odd_header_value(rng, data: bytes) -> bytes:
    """A value in the first lines (the header) replaced, repeated or given an extra field."""
    lines = _lines(data)
    head = min(len(lines), 40)
    k = int(rng.integers(head))
    sep = _choice(rng, [b"\t", b",", b";"])
    parts = lines[k].split(sep)
    how = int(rng.integers(3))
    if how == 0 and len(parts) > 1:  # repeated value: Tag<TAB>A<TAB>A
        parts.append(parts[-1])
    elif how == 1 and len(parts) > 1:
        parts[int(rng.integers(1, len(parts)))] = _choice(rng, ODD_VALUES).encode("utf-8")
    else:
        parts.append(_choice(rng, ODD_VALUES).encode("utf-8"))
    lines[k] = sep.join(parts)
    return b"\n".join(lines)


def many_fields(rng, data: bytes) -> bytes:
    """One line given a great many extra fields (bounded memory and time per line)."""
    lines = _lines(data)
    k = int(rng.integers(len(lines)))
    sep = _choice(rng, [b"\t", b",", b";"])
    lines[k] = lines[k] + sep * int(_choice(rng, [100, 10_000, 100_000]))
    return b"\n".join(lines)


def quote_field(rng, data: bytes) -> bytes:
    """A lone quote, a quoted field or a quoted delimiter somewhere."""
    pos = int(rng.integers(len(data) + 1))
    piece = _choice(rng, [b'"', b'""', b'"1;2"', b'"1,2"', b'"a\nb"', b"'", b'"\t"'])
    return data[:pos] + piece + data[pos:]


def bare_cr(rng, data: bytes) -> bytes:
    pos = int(rng.integers(len(data) + 1))
    return data[:pos] + b"\r" + data[pos:]


def decimal_commas(rng, data: bytes) -> bytes:
    if rng.random() < 0.5:
        return data.replace(b".", b",")
    lines = _lines(data)
    k = int(rng.integers(len(lines)))
    lines[k] = lines[k].replace(b".", b",") if b"." in lines[k] else lines[k].replace(b",", b".")
    return b"\n".join(lines)


def reencode(rng, data: bytes) -> bytes:
    """The text re-encoded: UTF-16 (with or without BOM), Latin-1, or Latin-1 characters."""
    text = data.decode("utf-8", errors="replace")
    encoding = _choice(rng, ["utf-16", "utf-16-le", "utf-16-be", "latin-1", "cp1252"])
    if encoding in ("latin-1", "cp1252"):
        text = text.replace("e", "\u00e9", 3)
    return text.encode(encoding, errors="replace")


def cr_only(rng, data: bytes) -> bytes:
    """Classic Mac line ends: CR alone."""
    return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r")


def crlf(rng, data: bytes) -> bytes:
    return data.replace(b"\r\n", b"\n").replace(b"\n", b"\r\n")


def utf8_bom(rng, data: bytes) -> bytes:
    return data if data.startswith(b"\xef\xbb\xbf") else b"\xef\xbb\xbf" + data


def trailing_blank_lines(rng, data: bytes) -> bytes:
    return data + b"\n" * int(rng.integers(1, 4))


TEXT_MUTATORS: list[Mutator] = [
    delete_lines, duplicate_lines, swap_lines, insert_odd_line, replace_number,
    odd_header_value, many_fields, quote_field, bare_cr, decimal_commas, reencode, cr_only,
    crlf, utf8_bom, trailing_blank_lines,
]
#: Mutations after which a reader must read exactly what it read from the seed.
PRESERVING = {crlf, utf8_bom, trailing_blank_lines}


# --- TDMS with random property types ---------------------------------------------------------

def _random_property(rng):
    kind = int(rng.integers(9))
    if kind == 0:
        return float(_choice(rng, [1e-3, 2.5e-4, 0.0, -1e-3, np.nan, np.inf, -np.inf, 1e-300,
                                   1e300, 5e-10, 1e7]))
    if kind == 1:
        return np.int32(_choice(rng, [0, 1, -1, 2**31 - 1]))
    if kind == 2:
        return np.uint64(_choice(rng, [0, 1, 2**64 - 1]))
    if kind == 3:
        return _choice(rng, ["0.001", "", "abc", "nan", "2026-03-14T10:00:00"])
    if kind == 4:
        return bool(rng.integers(2))
    if kind == 5:
        return np.float32(_choice(rng, [1e-3, np.nan, -2.0]))
    if kind == 6:
        return np.datetime64(_choice(rng, ["1904-01-01T00:00:00", "2026-03-14T10:22:00.125",
                                           "1970-01-01T00:00:00", "2199-12-31T23:59:59",
                                           "2200-01-01T00:00:01", "1903-12-31T23:59:59"]), "us")
    if kind == 7:
        return np.datetime64(int(rng.integers(-2**62, 2**62)), "us")
    return float(rng.normal() * 10 ** int(rng.integers(-12, 12)))


_PROPERTY_NAMES = ["wf_increment", "wf_start_offset", "wf_start_time", "unit_string",
                   "wf_samples", "wf_time_pref", "NI_UnitDescription", "description"]
_DTYPES = [np.float64, np.float32, np.int8, np.int16, np.int32, np.int64, np.uint8, np.uint16,
           np.uint32, np.uint64]


def tdms_random_properties(rng, data: bytes) -> bytes:
    """A TDMS file written by npTDMS: 1-3 channels in 1-2 groups, 1-3 segments, random data
    types and lengths (0 included), each property present or not with a random type and value
    (mostly valid ones, so that correct reads are exercised too). ``data`` is not used."""
    import nptdms

    n_channels = int(rng.integers(1, 4))
    channels = []
    for c in range(n_channels):
        properties = {"wf_increment": 1e-3, "wf_start_offset": 0.0,
                      "wf_start_time": np.datetime64("2026-03-14T10:22:00", "us")}
        for name in _PROPERTY_NAMES:
            if rng.random() < 0.3:
                properties[name] = _random_property(rng)
            elif rng.random() < 0.1:
                properties.pop(name, None)
        channels.append((f"G{int(rng.integers(2))}", f"c{c}", _choice(rng, _DTYPES),
                         properties))
    buffer = io.BytesIO()
    with nptdms.TdmsWriter(buffer) as writer:
        for _ in range(int(rng.integers(1, 4))):
            objects = []
            for group, name, dtype, properties in channels:
                n = int(_choice(rng, [0, 1, 2, 10, 100]))
                values = (rng.normal(size=n) * 100).astype(dtype)
                objects.append(nptdms.ChannelObject(group, name, values, properties=properties))
            writer.write_segment(objects)
    return buffer.getvalue()


def _stacking(mutators: list[Mutator], name: str) -> Mutator:
    """A mutator applying 2 to 4 of ``mutators`` in turn (faults seldom come alone)."""
    def stacked(rng, data: bytes) -> bytes:
        for _ in range(int(rng.integers(2, 5))):
            data = _choice(rng, mutators)(rng, data)
        return data
    stacked.__name__ = name
    return stacked


stacked_bytes = _stacking(BYTE_MUTATORS, "stacked_bytes")
stacked_text = _stacking([*BYTE_MUTATORS, *[m for m in TEXT_MUTATORS if m is not many_fields]],
                         "stacked_text")

#: The mutators fuzzing each target.
FOR_TARGET: dict[str, list[Mutator]] = {
    "tdms": [*BYTE_MUTATORS, stacked_bytes, tdms_random_properties, tdms_random_properties,
             tdms_random_properties],
    "lvm": [*BYTE_MUTATORS, *TEXT_MUTATORS, stacked_text, stacked_text],
    "delimited": [*BYTE_MUTATORS, *TEXT_MUTATORS, stacked_text, stacked_text],
    "video": [*BYTE_MUTATORS, stacked_bytes],
    "frames": [*BYTE_MUTATORS, stacked_bytes],
}
for _name in ("tdms", "lvm", "delimited"):
    FOR_TARGET[f"{_name}+calibrate"] = FOR_TARGET[_name]
