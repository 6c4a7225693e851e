"""Delimited text reader: the facts of the real files in ../shared/data/external (README
sections 3 and 4.2), options and bad inputs."""
from __future__ import annotations

import json
from importlib.util import find_spec
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest import delimited, text_table
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log

GAUGES = {  # gauge: (first, last, max, t at max, first t with h > 0, sum), README section 3
    "G1": (0, 0.052, 0.125, 2.11, 1.09, 238.911),
    "G2": (0, 0.09, 0.118, 19.05, 0.85, 199.497),
    "G3": (0, 0.085, 0.116, 5.22, 1.80, 233.797),
    "G4": (0, 0.072, 0.132, 5.60, 1.66, 241.289),
    "G5": (0, 0.048, 0.108, 5.42, 2.71, 172.034),
    "G6": (0.4, 0.1668, 0.4, 0.00, 0.00, 785.82202),
}


def read(path: Path, **options):
    return read_log(path, LogSpec(file=path.name, **options))


def read_both_paths(path: Path, monkeypatch, module=delimited, **options):
    """The log read by the fast path (checked to be taken) and by the pandas path."""
    taken = []
    real = module.read_floats

    def spy(block, width):
        values = real(block, width)
        taken.append(values is not None)
        return values

    with monkeypatch.context() as patch:
        patch.setattr(module, "read_floats", spy)
        fast = read_log(path, LogSpec(file=path.name, **options))
        patch.setattr(text_table, "FAST_PATH", False)
        slow = read_log(path, LogSpec(file=path.name, **options))
    assert taken == [True, False], "the fast path was not taken"
    return fast, slow


def assert_same_logs(a, b):
    """Same channels (values, units, time base, properties) and header but for the engine."""
    assert list(a.channels) == list(b.channels)
    for name, ca in a.channels.items():
        cb = b.channels[name]
        np.testing.assert_array_equal(ca.values, cb.values)
        assert ca.values.dtype == cb.values.dtype == np.float64
        assert (ca.unit, ca.dt_s, ca.t0_s, ca.properties) == (cb.unit, cb.dt_s, cb.t0_s,
                                                              cb.properties)
        if cb.time_s is None:
            assert ca.time_s is None
        else:
            np.testing.assert_array_equal(ca.time_s, cb.time_s)
    assert {**a.header, "engine": ""} == {**b.header, "engine": ""}
    assert (a.start_time, a.flags, a.n_segments) == (b.start_time, b.flags, b.n_segments)


def write(tmp_path: Path, text: str, name: str = "log.csv") -> Path:
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8"))
    return path


# --- real files -------------------------------------------------------------------------------

@pytest.mark.parametrize("delimiter", [None, "\t"], ids=["sniffed", "given"])
def test_dambreak_gauges(external_data, delimiter):
    log = read(external_data / "dambreak" / "building_gauges_h.txt", delimiter=delimiter,
               units_row=True, time_column=0)
    assert log.header["delimiter"] == "\t"
    assert log.header["names"] == ["", *GAUGES] and log.header["n_rows"] == 3001
    assert log.header["time"] == {"column": "", "index": 0, "unit": "t (s)"}
    assert list(log.channels) == list(GAUGES)
    for name, (first, last, high, t_high, t_wet, total) in GAUGES.items():
        channel = log.channels[name]
        values, t = channel.values, channel.times(3001)
        assert channel.unit == "h (m)"
        # steps lie in [0.00999999999999801, 0.010000000000001563]: uniform, 100 Hz
        assert channel.time_s is None and channel.dt_s == 0.01 and channel.t0_s == 0.0
        assert (values[0], values[-1], values.max()) == (first, last, high)
        assert t[np.argmax(values)] == pytest.approx(t_high, abs=1e-9)
        assert t[np.argmax(values > 0)] == pytest.approx(t_wet, abs=1e-9)
        assert values.sum() == pytest.approx(total, rel=1e-12)
    row = [log.channels[name].values for name in GAUGES]
    assert [v[500] for v in row] == [0.071, 0.039, 0.106, 0.12, 0.089, 0.35024]  # t = 5 s
    assert [v[1000] for v in row] == [0.102, 0.036, 0.111, 0.093, 0.078, 0.27227]  # t = 10 s
    json.dumps(log.header)


def test_dambreak_uses_pyarrow_when_installed(external_data):
    log = read(external_data / "dambreak" / "building_gauges_h.txt", units_row=True,
               time_column=0)
    engine = "pyarrow" if find_spec("pyarrow") else "c"
    assert log.header["engine"] == engine and engine in log.reader


def test_palagram_summary_has_text_columns_and_dashes(external_data):
    """Not a time series: its text columns (file_ID, author, ...) are fine, but ``setup`` mixes
    numbers with "SedFoam" and several columns use "-" for "no value", which is not a number.
    The honest answer is an error naming the first bad cell (lines 2-3 are empty and skipped,
    so data row 182 is line 185) and the other columns with such cells."""
    path = external_data / "palagram" / "dataset_summary.csv"
    with pytest.raises(InputError) as info:
        read(path, sample_rate_hz=1.0)
    assert info.value.file == str(path) and info.value.field == "setup"
    message = info.value.message
    assert message.startswith("non-numeric value 'SedFoam' at data row 182 (line 185)")
    assert "'nu_f (kg/(m.s))'" in message and "'L_1 (m)'" in message


# --- options ----------------------------------------------------------------------------------

def test_preamble_units_and_uniform_time_column(tmp_path):
    rows = "".join(f"{1 + k * 0.002:.3f},{k},{k * 0.5}\n" for k in range(6))
    path = write(tmp_path, "logger v1\nrun 7\ntime,P1,P2\ns,kPa,kPa\n" + rows)
    log = read(path, skip_rows=2, units_row=True, time_column="time")
    assert log.header["preamble"] == ["logger v1", "run 7"]
    assert log.header["delimiter"] == ","
    np.testing.assert_array_equal(log.channels["P2"].values, np.arange(6) * 0.5)
    assert log.channels["P1"].unit == "kPa"
    assert log.channels["P1"].dt_s == pytest.approx(0.002, rel=1e-12)
    assert log.channels["P1"].t0_s == 1.0


def test_irregular_time_column_gives_explicit_times(tmp_path):
    path = write(tmp_path, "t;x\n0;1\n0.1;2\n0.35;3\n")
    log = read(path, time_column="t")
    assert log.header["delimiter"] == ";"
    assert log.channels["x"].dt_s is None
    np.testing.assert_array_equal(log.channels["x"].time_s, [0, 0.1, 0.35])


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
def test_decimal_comma_with_semicolons_crlf_and_blank_lines(tmp_path, monkeypatch, fast):
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    path = write(tmp_path, "t;a;b\r\n\r\n0,0;1,5;-2,25\r\n0,5;2,5;nan\r\n\r\n1,0;;3\r\n")
    log = read(path, decimal=",", time_column=0)
    # the pandas path takes a decimal comma with the "c" engine
    assert log.header["delimiter"] == ";" and log.header["engine"] == ("pyarrow" if fast else "c")
    np.testing.assert_array_equal(log.channels["a"].values, [1.5, 2.5, np.nan])
    np.testing.assert_array_equal(log.channels["b"].values, [-2.25, np.nan, 3.0])
    assert log.channels["a"].dt_s == 0.5


def test_sample_rate_and_text_columns(tmp_path):
    path = write(tmp_path, "date\tP1\tnote\n2026-03-14\t1.5\tok\n2026-03-14\t2.5\tok\n")
    log = read(path, sample_rate_hz=2400.0)
    assert list(log.channels) == ["P1"]
    assert log.header["text_columns"] == ["date", "note"]
    assert log.channels["P1"].dt_s == 1 / 2400.0 and log.channels["P1"].t0_s == 0.0


def test_sniff_accepts_any_text_file(tmp_path):
    assert delimited.is_delimited(write(tmp_path, "a,b\n1,2\n"))
    assert not delimited.is_delimited(write(tmp_path, "", name="empty.csv"))
    binary = tmp_path / "binary.dat"
    binary.write_bytes(b"TDSm\x00\x00\x00\x00")
    assert not delimited.is_delimited(binary)


# --- the fast path and the pandas path -------------------------------------------------------

def rows(k: int, sep: str = ",", quote: str = "") -> str:
    return "".join(f"{i * 0.001:.3f}{sep}{quote}{np.sin(i):.6f}{quote}{sep}{-i / 7:.9e}\n"
                   for i in range(k))


WELL_FORMED = {  # file text, options
    "plain": ("time,P1,P2\n" + rows(3000), {"time_column": "time"}),
    "preamble with blank lines, units": (
        "logger v1\n\n  \nrun 7\ntime,P1,P2\ns,kPa,kPa\n" + rows(3000),
        {"skip_rows": 4, "units_row": True, "time_column": 0}),
    "blank lines, missing cells, no final newline": (
        "time,P1,P2\n\n" + rows(50) + '\n\n1,,3\n2,nan,4\n\n3,NaN,5\n4,"",6\n5,-nan,7\n'
        + rows(40) + "\n6,1,8",
        {"sample_rate_hz": 10.0, "delimiter": ","}),
    "quoted cells, trailing blank lines": (
        "time,P1,P2\n" + rows(3000, quote='"') + "\n  \n\n", {"time_column": "time"}),
    "irregular time, tabs, inf": (
        "t\ta\n" + "".join(f"{k * k}\t{'-inf' if k == 3 else k}\n" for k in range(99)),
        {"time_column": "t"}),
    "UTF-8 byte-order mark, CRLF": (
        ("\ufeffZeit,Débit,P2\n" + rows(3000)).replace("\n", "\r\n"), {"time_column": "Zeit"}),
    "decimal comma, semicolons, CRLF": (
        ("time;P1;P2\n" + rows(3000, ";").replace(".", ",")).replace("\n", "\r\n"),
        {"time_column": "time", "decimal": ","}),
}


@pytest.mark.parametrize("case", WELL_FORMED)
def test_fast_path_gives_the_channels_of_the_pandas_path(tmp_path, monkeypatch, case):
    text, options = WELL_FORMED[case]
    fast, slow = read_both_paths(write(tmp_path, text), monkeypatch, **options)
    assert_same_logs(fast, slow)
    assert fast.header["engine"] == "pyarrow" and "pyarrow" in fast.reader


def test_fast_path_hands_out_rows_of_one_owned_writeable_array(tmp_path):
    path = write(tmp_path, "time,P1,P2\n" + rows(3000))
    log = read(path, time_column="time")
    p1, p2 = log.channels["P1"].values, log.channels["P2"].values
    base = p1.base
    assert base is p2.base and base.shape == (3, 3000) and base.dtype == np.float64
    assert base.flags.c_contiguous and base.flags.owndata and base.flags.writeable
    np.testing.assert_array_equal(base[0], [float(f"{i * 0.001:.3f}") for i in range(3000)])
    for column, values in ((1, p1), (2, p2)):
        assert values.dtype == np.float64
        assert values.flags.c_contiguous and values.flags.writeable
        assert np.shares_memory(values, base[column])
    # calibration overwrites the reader's array in place: no copy
    assert log.channels["P1"].calibrated(2.0, 1.0, consume=True) is p1


def test_fast_path_reads_only_the_head_of_the_file(tmp_path, monkeypatch):
    """The file's bytes are not read whole (pyarrow reads the data from disk); they are when a
    message needs a line number."""
    path = write(tmp_path, "time,P1\n" + "".join(f"{k},{k}\n" for k in range(5)) + "3,1\n")

    def no_whole_read(self):
        raise AssertionError("read whole")

    with monkeypatch.context() as patch:
        patch.setattr(Path, "read_bytes", no_whole_read)
        log = read(path, sample_rate_hz=1.0)
        with pytest.raises(AssertionError, match="read whole"):
            read(path, time_column="time")  # the time decreases: the message needs the lines
    np.testing.assert_array_equal(log.channels["P1"].values, [0, 1, 2, 3, 4, 1])
    with pytest.raises(InputError, match=r"time decreases at data row 6 \(line 7"):
        read(path, time_column="time")


def test_fast_path_decimal_comma_latin1_crlf(tmp_path, monkeypatch):
    lines = "".join(f"{k},5;{k / 8:.6f}\r\n".replace(".", ",") for k in range(400))
    path = tmp_path / "log.csv"
    path.write_bytes(("Gerät 4\r\nZeit (s);Druck (°C)\r\n" + lines).encode("latin-1"))
    fast, slow = read_both_paths(path, monkeypatch, skip_rows=1, decimal=",",
                                 time_column="Zeit (s)")
    assert_same_logs(fast, slow)
    assert fast.header["encoding"] == "latin-1" and fast.header["preamble"] == ["Gerät 4"]
    np.testing.assert_array_equal(fast.channels["Druck (°C)"].values, np.arange(400) / 8)
    assert fast.channels["Druck (°C)"].dt_s == 1.0 and fast.channels["Druck (°C)"].t0_s == 0.5


def test_fast_path_utf8_bom_crlf_and_a_preamble_longer_than_the_first_head(tmp_path,
                                                                          monkeypatch):
    preamble = [f"note {i}: " + "é" * 60 for i in range(1500)]  # 190 kB, past the first head
    text = "\r\n".join([*preamble, "t,Débit", *(f"{k / 4},{k % 7}" for k in range(300))])
    path = tmp_path / "log.csv"
    path.write_bytes(b"\xef\xbb\xbf" + text.encode("utf-8"))
    fast, slow = read_both_paths(path, monkeypatch, skip_rows=1500, time_column="t")
    assert_same_logs(fast, slow)
    assert fast.header["encoding"] == "utf-8" and fast.header["preamble"][-1] == preamble[-1]
    assert fast.header["preamble"][0] == "\ufeff" + preamble[0]  # kept as it was
    np.testing.assert_array_equal(fast.channels["Débit"].values, np.arange(300) % 7)


def test_non_numeric_cell_deep_in_a_big_file(tmp_path):
    """pyarrow declines the file late (past its first blocks and the head); the pandas path
    gives the precise message."""
    lines = [f"{k / 1000:.3f},{k % 97 / 7:.6f},{k % 13}" for k in range(80000)]  # 1.8 MB
    lines[70000] = "70.000,1.5,overload"
    path = write(tmp_path, "time,P1,P2\n" + "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="time")
    assert info.value.file == str(path) and info.value.field == "P2"
    assert info.value.message == "non-numeric value 'overload' at data row 70001 (line 70002)"


@pytest.mark.parametrize("cell", ["nAn", "+nan", "nan(1)"])
def test_nan_spelled_otherwise_with_decimal_comma_is_not_a_number(tmp_path, cell):
    """pyarrow would read these as NaN; the pandas path ("c" engine) does not."""
    path = write(tmp_path, f"t;P1\n0;1,5\n1;{cell}\n")
    with pytest.raises(InputError) as info:
        read(path, decimal=",", time_column="t")
    assert info.value.field == "P1"
    assert info.value.message == f"non-numeric value {cell!r} at data row 2 (line 3)"


# --- bad inputs -------------------------------------------------------------------------------

@pytest.mark.parametrize("cell", ["abc", "n/a", "-"])
def test_non_numeric_cell(tmp_path, cell):
    path = write(tmp_path, f"time,P1,P2\n0,1,2\n0.1,{cell},2\n0.2,1,2\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="time")
    assert info.value.file == str(path) and info.value.field == "P1"
    assert info.value.message == f"non-numeric value {cell!r} at data row 2 (line 3)"


def test_non_numeric_cell_with_decimal_comma(tmp_path):
    path = write(tmp_path, "t;P1\n0,0;1,5\n0,1;x\n")
    with pytest.raises(InputError) as info:
        read(path, decimal=",", time_column="t")
    assert info.value.field == "P1" and "'x' at data row 2 (line 3)" in info.value.message


def test_time_column_decreasing(tmp_path):
    path = write(tmp_path, "time,P1\n0.0,1\n0.1,1\n0.3,1\n0.2,1\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="time")
    assert info.value.field == "logs[0].time_column"
    assert info.value.message.startswith("time decreases at data row 4 (line 5")


def test_time_column_repeated_value(tmp_path):
    path = write(tmp_path, "time,P1\n0.0,1\n0.1,1\n0.1,1\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="time")
    assert info.value.field == "logs[0].time_column"
    assert "does not increase at data row 3" in info.value.message


@pytest.mark.parametrize("rate", [0.0, -1.0, float("nan")])
def test_sample_rate_not_positive(tmp_path, rate):
    path = write(tmp_path, "P1\n1\n2\n")
    with pytest.raises(InputError) as info:
        read(path, sample_rate_hz=rate)
    assert info.value.file == str(path) and info.value.field == "logs[0].sample_rate_hz"
    assert "must be positive" in info.value.message


@pytest.mark.parametrize("column", ["Time", 5])
def test_time_column_absent(tmp_path, column):
    path = write(tmp_path, "time,P1\n0,1\n1,2\n")
    with pytest.raises(InputError) as info:
        read(path, time_column=column)
    assert info.value.field == "logs[0].time_column"
    assert repr(column) in info.value.message or str(column) in info.value.message


@pytest.mark.parametrize("options", [{}, {"time_column": "time", "sample_rate_hz": 10.0}],
                         ids=["neither", "both"])
def test_exactly_one_time_option(tmp_path, options):
    path = write(tmp_path, "time,P1\n0,1\n1,2\n")
    with pytest.raises(InputError) as info:
        read(path, **options)
    assert info.value.field == "logs[0].time_column" and "exactly one" in info.value.message


@pytest.mark.parametrize("decimal", [".", ","])
def test_row_missing_a_field(tmp_path, decimal):
    rows = ["0;1;2", "1;1;2", "2;1", "3;1;2"]
    path = write(tmp_path, "t;P1;P2\n" + "\n".join(rows) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=";", decimal=decimal)
    assert info.value.field == "P2"
    assert info.value.message.startswith("data row 3 (line 4) has 2 fields, expected 3")


def test_units_row_of_another_width(tmp_path):
    path = write(tmp_path, "t,P1,P2\ns,kPa\n0,1,2\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", units_row=True)
    assert info.value.field == "logs[0].units_row"


def test_header_only(tmp_path):
    path = write(tmp_path, "time,P1\n\n")
    with pytest.raises(InputError, match="no data rows"):
        read(path, time_column="time")


def test_empty_file(tmp_path):
    path = write(tmp_path, "")
    with pytest.raises(InputError) as info:
        read(path, time_column="time")
    assert info.value.file == str(path) and info.value.field == ""
    assert info.value.message == "file is empty (0 bytes)"


# --- quoting, line ends, delimiters and bounded lines -----------------------------------------

GOOD = "t,P1,P2\n" + "".join(f"{k},{k}.5,{-k}\n" for k in range(8))


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
@pytest.mark.parametrize("line", ['3,3.5,"-3', '3,"3.5,-3', '3,3"5,-3', '3,3.5,-3"'],
                         ids=["opening", "opening-then-delimiter", "inside", "closing"])
def test_an_unclosed_quote_is_an_error_naming_its_line(tmp_path, monkeypatch, fast, line):
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    lines = GOOD.splitlines()
    lines[4] = line
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.file == str(path) and info.value.field == "line 5"
    assert "does not close on its line" in info.value.message


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
def test_text_after_a_closing_quote_is_an_error_naming_its_line(tmp_path, monkeypatch, fast):
    """Both quotes present, but the second field goes on past its closing quote: pandas would
    read on into the next lines."""
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    lines = GOOD.splitlines()
    lines[2] = '1,1.5",",-1'
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.field == "line 3" and "malformed quoting" in info.value.message


def test_quoted_names_and_quoted_numbers_still_read(tmp_path):
    path = write(tmp_path, '"t","P 1"\n"0","1.5"\n1,"2.5"\n')
    log = read(path, time_column="t", delimiter=",")
    np.testing.assert_array_equal(log.channels["P 1"].values, [1.5, 2.5])


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
@pytest.mark.parametrize("where, line", [("3,3.5\r,-3", 5), ("t,P1\r,P2", 1),
                                         ("3,3.5,-3\r\r", 5)], ids=["data", "names", "cr-cr-lf"])
def test_a_lone_carriage_return_is_an_error_naming_its_line(tmp_path, monkeypatch, fast, where,
                                                            line):
    """pandas and pyarrow end a row at a lone CR; this reader's lines would not."""
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    lines = GOOD.splitlines()
    lines[line - 1] = where
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.field == f"line {line}"
    assert "carriage return (CR) that does not end the line" in info.value.message


def test_a_file_with_cr_line_ends_is_refused_not_misread(tmp_path):
    path = write(tmp_path, GOOD.replace("\n", "\r"))
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.field == "line 1" and "must end with LF or CRLF" in info.value.message


@pytest.mark.parametrize("delimiter", ["\u00e9", "\n", "\r", "\x00", "a", "7", ".", "-", '"',
                                       ";;", ""],
                         ids=["e-acute", "newline", "cr", "nul", "letter", "digit", "point",
                              "minus", "quote", "two", "empty"])
def test_a_delimiter_no_parser_takes_is_refused(tmp_path, delimiter):
    path = write(tmp_path, GOOD)
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=delimiter)
    assert info.value.field == "logs[0].delimiter"
    assert "is not a usable delimiter" in info.value.message


def test_the_decimal_comma_is_no_delimiter(tmp_path):
    path = write(tmp_path, GOOD)
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",", decimal=",")
    assert info.value.field == "logs[0].delimiter"


@pytest.mark.parametrize("delimiter", ["|", ":", " ", "\t"])
def test_other_punctuation_and_whitespace_delimiters_read(tmp_path, delimiter):
    path = write(tmp_path, GOOD.replace(",", delimiter))
    log = read(path, time_column="t", delimiter=delimiter)
    np.testing.assert_array_equal(log.channels["P2"].values, -np.arange(8.0))


@pytest.mark.parametrize("options, field", [
    ({"decimal": ";"}, "decimal"), ({"skip_rows": -1}, "skip_rows"),
    ({"skip_rows": "2"}, "skip_rows"), ({"units_row": "yes"}, "units_row"),
])
def test_options_of_the_wrong_kind_are_refused(tmp_path, options, field):
    path = write(tmp_path, GOOD)
    with pytest.raises(InputError) as info:
        read(path, time_column="t", **options)
    assert info.value.field == f"logs[0].{field}"


@pytest.mark.parametrize("text", ["hello world", "hello world\n", "a;b\n\n", '"\n'],
                         ids=["two-words", "two-words-newline", "names-only", "a-quote"])
def test_a_file_without_data_is_an_error(tmp_path, text):
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        read(path, sample_rate_hz=10.0)
    assert info.value.file == str(path)


def test_a_file_of_text_only_has_no_channel_and_says_so(tmp_path):
    path = write(tmp_path, "t,label\nx,a\ny,b\n")
    with pytest.raises(InputError) as info:
        read(path, sample_rate_hz=10.0)
    assert info.value.field == "" and "no column holds numbers" in info.value.message


def test_a_utf16_file_is_refused_not_misread(tmp_path):
    path = tmp_path / "log.csv"
    path.write_bytes(GOOD.encode("utf-16"))
    with pytest.raises(InputError):
        read(path, time_column="t", delimiter=",")


@pytest.mark.parametrize("row", [0, 1, 5], ids=["names", "first-data", "later-data"])
@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
def test_a_line_of_100000_extra_fields_is_refused_quickly(tmp_path, monkeypatch, fast, row):
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    lines = GOOD.splitlines()
    lines[row] += "," * 100_000
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    message = info.value.message
    if row == 0:  # 100,000 empty names
        assert info.value.field == "" and "appears twice" in message
    else:
        assert info.value.field == f"line {row + 1}"
        assert f"data row {row} (line {row + 1}) has 100003 fields, expected 3" in message


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
def test_ragged_rows_name_the_first_bad_line(tmp_path, monkeypatch, fast):
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    lines = GOOD.splitlines()
    lines[3], lines[6] = lines[3] + ",9", lines[6][:-3]
    path = write(tmp_path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.field == "line 4"
    assert "data row 3 (line 4) has 4 fields, expected 3" in info.value.message


@pytest.mark.parametrize("rate, words", [(1e12, "below 1e-09 s"), (1e-12, "beyond +-1e+07 s")])
def test_a_sample_rate_giving_no_usable_time_axis(tmp_path, rate, words):
    path = write(tmp_path, GOOD)
    with pytest.raises(InputError) as info:
        read(path, sample_rate_hz=rate)
    assert info.value.field == "logs[0].sample_rate_hz" and words in info.value.message


def test_a_time_column_beyond_the_time_limit(tmp_path):
    path = write(tmp_path, "t,P\n0,1\n1e8,2\n")
    with pytest.raises(InputError) as info:
        read(path, time_column="t", delimiter=",")
    assert info.value.field == "logs[0].time_column" and "beyond +-1e+07 s" in (
        info.value.message)
