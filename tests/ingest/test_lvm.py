"""LVM reader: the facts of the real files in ../shared/data/external/lvm (README section 1),
segments and bad inputs."""
from __future__ import annotations

import json
from datetime import datetime
from pathlib import Path

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest import lvm, text_table
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log


def read(path: Path, **options):
    return read_log(path, LogSpec(file=path.name, **options))


# --- real files -------------------------------------------------------------------------------

def test_short_decimal_comma_without_x_column(external_data):
    log = read(external_data / "lvm" / "short.lvm")
    assert list(log.channels) == ["Excitation (Trigger)", "Response (Trigger)"]
    excitation = log.channels["Excitation (Trigger)"]
    response = log.channels["Response (Trigger)"]
    assert [excitation.unit, response.unit] == ["Newtons", "m/s^2"]
    assert excitation.values[0] == 0.914018 and excitation.values[-1] == 0.680572
    assert (excitation.values.min(), excitation.values.max()) == (0.39407, 1.046658)
    assert excitation.values.mean() == pytest.approx(0.6917138, abs=5e-8)
    assert response.values[0] == 1.204792 and response.values[-1] == 1.212775
    assert (response.values.min(), response.values.max()) == (1.204792, 1.222088)
    assert response.values.mean() == pytest.approx(1.2138708, abs=5e-8)
    for channel in (excitation, response):
        assert len(channel.values) == 10 and not np.isnan(channel.values).any()
        assert channel.dt_s == 3.90625e-05 and channel.t0_s == 0.0
    assert log.n_segments == 1 and log.flags == []
    assert log.header["decimal_separator"] == "," and "comments" not in log.header
    assert log.start_time == datetime(2013, 2, 19, 9, 51, 40, 727189)  # local clock, naive


def test_no_decimal_separator_key_and_one_x_column_per_channel(external_data):
    log = read(external_data / "lvm" / "no_decimal_separator.lvm")
    assert log.header["file_header"]["X_Columns"] == "Multi"
    assert "Decimal_Separator" not in log.header["file_header"]
    expected = {"ax": (-0.008807, 0.059248), "ay": (-0.028189, -0.021172),
                "az": (0.021503, -0.009433)}
    assert list(log.channels) == list(expected)
    for (name, (first, last)), x_column in zip(expected.items(), (0, 2, 4), strict=True):
        channel = log.channels[name]
        assert (channel.values[0], channel.values[-1]) == (first, last)
        assert len(channel.values) == 4 and channel.unit == "g"
        assert channel.properties["x_column"] == x_column
        # each X column holds 0, 0.00025, 0.0005, 0.00075: uniform
        assert channel.dt_s == pytest.approx(0.00025, rel=1e-12) and channel.t0_s == 0.0
    # header Time stamps use a comma even though numbers use a point
    assert log.start_time == datetime(2016, 12, 12, 9, 54, 7, 483999)


def test_latin1_names_irregular_x_and_comments(external_data):
    log = read(external_data / "lvm" / "with_comments.lvm")
    assert log.header["encoding"] == "latin-1"
    assert list(log.channels) == ["Pressão ABS. (MPa)", "Temperatura (°C)", "Volume (ml)"]
    assert [c.unit for c in log.channels.values()] == ["MPa", "°C", "ml"]
    pressure, temperature, volume = log.channels.values()
    assert (pressure.values[0], pressure.values[-1]) == (1.833787, 1.717152)
    assert (temperature.values[0], temperature.values[-1]) == (5.479238, 5.407475)
    assert (volume.values[0], volume.values[-1], volume.values.max()) == (0.0, 89.8217, 89.8219)
    times = [0.0, 0.328878, 1.208397, 1.533401, 1.927769, 2.844771, 3.834297, 7.961557, 9.723275]
    for channel in log.channels.values():
        assert channel.dt_s is None
        np.testing.assert_array_equal(channel.time_s, times)
    # "Samples 1 1 1" over 9 rows with an X column: one segment, not nine, and not truncated
    assert log.n_segments == 1 and log.flags == []
    comments = log.header["comments"]
    lost = [row for row, text in enumerate(comments, start=1) if text == "LOST COMMUNICATION"]
    assert lost == [1, 8, 9] and comments.count("OK") == 6


def test_one_header_two_acquisitions(external_data):
    path = external_data / "lvm" / "long_single_header_multi_ch.lvm"
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == "logs[0].segment"
    assert info.value.message == "file holds 2 segments; set segment = 1..2 to choose one"

    first, second = read(path, segment=1), read(path, segment=2)
    for log in (first, second):
        assert log.n_segments == 2 and list(log.channels) == ["F", "m_1", "m_2"]
        assert [c.unit for c in log.channels.values()] == ["g", "m/s^2", "m/s^2"]
        for channel in log.channels.values():
            assert len(channel.values) == 8192 and not np.isnan(channel.values).any()
            assert channel.dt_s == 0.000977 and channel.t0_s == 0.0
        assert [s["first_line"] for s in log.header["segments"]] == [23, 8215]
    assert first.header["segment"] == 1 and second.header["segment"] == 2

    def rows(log, i):
        return [log.channels[name].values[i] for name in ("F", "m_1", "m_2")]

    assert rows(first, 0) == [0.052530, 0.234571, 0.244440]
    assert rows(first, -1) == [0.052156, 0.240408, 0.254688]
    assert rows(second, 0) == [0.052115, 0.210231, 0.276808]
    assert rows(second, -1) == [0.052073, 0.235689, 0.263686]
    f1, f2 = first.channels["F"].values, second.channels["F"].values
    assert (f1.argmin(), f1.min()) == (85, -18.032922)
    assert list(np.flatnonzero(f1 < -1)) == [85]
    assert (f2.argmin(), f2.min()) == (84, -17.268434)
    assert list(np.flatnonzero(f2 < -1)) == [82, 84, 85, 87]
    for name, mean in {"F": 0.052415, "m_1": 0.230589, "m_2": 0.243345}.items():
        both = np.concatenate([first.channels[name].values, second.channels[name].values])
        assert both.mean() == pytest.approx(mean, abs=5e-7)
    assert first.start_time == datetime(2013, 8, 30, 9, 18, 17, 725441)
    assert second.start_time is None  # the header's time is the first acquisition's


def test_segment_out_of_range(external_data):
    path = external_data / "lvm" / "short.lvm"
    with pytest.raises(InputError) as info:
        read(path, segment=2)
    assert info.value.field == "logs[0].segment" and "1 segment(s)" in info.value.message


def test_crlf_copy_reads_the_same(external_data, tmp_path):
    original = external_data / "lvm" / "short.lvm"
    path = tmp_path / "short_crlf.lvm"
    path.write_bytes(original.read_bytes().replace(b"\n", b"\r\n"))
    a, b = read(original), read(path)
    assert list(a.channels) == list(b.channels)
    for name in a.channels:
        np.testing.assert_array_equal(a.channels[name].values, b.channels[name].values)
        assert a.channels[name].unit == b.channels[name].unit


def test_headers_are_json_and_sniff_recognises_lvm(external_data):
    for path in sorted((external_data / "lvm").glob("*.lvm")):
        assert lvm.is_lvm(path)
        log = read(path, segment=1)
        json.dumps(log.header)
        assert log.header["file_header"]["Separator"] == "Tab"


# --- synthetic files --------------------------------------------------------------------------

FILE_HEADER = ("LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
               "Decimal_Separator\t.\nMulti_Headings\tYes\nX_Columns\tNo\nTime_Pref\tAbsolute\n"
               "Date\t2026/03/14\nTime\t10:22:00.5\n***End_of_Header***\t\n")


def segment(rows: list[str], *, samples: int | None = None, delta_x: str = "1.000000E-3",
            x0: str = "0.0000000000000000E+0", time: str = "10:22:00.5",
            names: str = "X_Value\ta\tb\tComment") -> str:
    samples = len(rows) if samples is None else samples
    return (f"\t\nChannels\t2\t\t\nSamples\t{samples}\t{samples}\t\n"
            f"Date\t2026/03/14\t2026/03/14\t\nTime\t{time}\t{time}\t\n"
            "Y_Unit_Label\tV\tV\t\nX_Dimension\tTime\tTime\t\n"
            f"X0\t{x0}\t{x0}\t\nDelta_X\t{delta_x}\t{delta_x}\t\n***End_of_Header***\t\t\t\n"
            f"{names}\n" + "".join(row + "\n" for row in rows))


ROWS = [f"\t{k}.5\t{-k}.25" for k in range(6)]


def write(tmp_path: Path, text: str, name: str = "log.lvm") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def test_segments_with_their_own_headers(tmp_path):
    text = FILE_HEADER + segment(ROWS[:3]) + segment(
        ROWS[3:], delta_x="2.000000E-3", x0="1.0000000000000000E+0", time="10:23:00.25")
    path = write(tmp_path, text)
    with pytest.raises(InputError, match="2 segments"):
        read(path)
    second = read(path, segment=2)
    np.testing.assert_array_equal(second.channels["a"].values, [3.5, 4.5, 5.5])
    np.testing.assert_array_equal(second.channels["b"].values, [-3.25, -4.25, -5.25])
    assert second.channels["a"].dt_s == 0.002 and second.channels["a"].t0_s == 1.0
    assert second.start_time == datetime(2026, 3, 14, 10, 23, 0, 250000)
    assert [s["first_line"] for s in second.header["segments"]] == [23, 37]
    np.testing.assert_array_equal(read(path, segment=1).channels["a"].values, [0.5, 1.5, 2.5])


def test_trailing_tabs_blank_lines_and_uneven_comments(tmp_path):
    rows = [ROWS[0] + "\tfirst note", ROWS[1], ROWS[2] + "\t", ROWS[3] + "\tlast note"]
    path = write(tmp_path, FILE_HEADER + segment(rows) + "\t\n\n")
    log = read(path)
    np.testing.assert_array_equal(log.channels["a"].values, [0.5, 1.5, 2.5, 3.5])
    assert log.header["comments"] == ["first note", "", "", "last note"]
    assert log.header["engine"] == "c"  # rows of different widths: pyarrow cannot take them


def test_fewer_rows_than_samples_is_flagged_truncated(tmp_path):
    path = write(tmp_path, FILE_HEADER + segment(ROWS[:4], samples=10))
    log = read(path)
    assert "truncated" in log.flags
    assert log.header["truncated"] == [{"segment_header_line": 13, "declared_samples": 10,
                                        "rows": 4}]
    assert len(log.channels["a"].values) == 4


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
def test_more_rows_than_samples_are_kept_timed_as_written_and_flagged(tmp_path, monkeypatch,
                                                                      fast):
    """Two rows duplicated: 6 declared, 8 found (not a multiple: not two acquisitions)."""
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    rows = ROWS[:3] + ROWS[1:3] + ROWS[3:]
    path = write(tmp_path, FILE_HEADER + segment(rows, samples=6))
    log = read(path)
    assert log.flags == ["rows_beyond_declared"]
    assert log.header["rows_beyond_declared"] == [{"segment_header_line": 13,
                                                   "declared_samples": 6, "rows": 8}]
    a = log.channels["a"]
    np.testing.assert_array_equal(a.values, [0.5, 1.5, 2.5, 1.5, 2.5, 3.5, 4.5, 5.5])
    assert (a.dt_s, a.t0_s, a.time_s) == (1e-3, 0.0, None)


def test_an_exact_multiple_of_samples_is_still_acquisitions_not_extra_rows(tmp_path):
    path = write(tmp_path, FILE_HEADER + segment(ROWS, samples=3))
    log = read(path, segment=2)
    assert log.flags == [] and log.n_segments == 2
    np.testing.assert_array_equal(log.channels["a"].values, [3.5, 4.5, 5.5])


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "pandas"])
@pytest.mark.parametrize("line", ["\f", "\v", " \f "], ids=["form-feed", "vtab", "mixed"])
def test_a_form_feed_line_in_the_data_is_an_error_not_a_row_of_nan(tmp_path, monkeypatch,
                                                                   fast, line):
    monkeypatch.setattr(text_table, "FAST_PATH", fast)
    rows = [*ROWS[:3], line, *ROWS[3:]]
    path = write(tmp_path, FILE_HEADER + segment(rows, samples=6))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "a"
    assert "data row 4 (line 26) has 1 fields, expected 3" in info.value.message


@pytest.mark.parametrize("tag_line, field, words", [
    ("Time_Pref\tAbsolute\tRelative", "Time_Pref", "several values ['Absolute', 'Relative']"),
    ("Time_Pref\tSometimes", "Time_Pref", "'Sometimes' is not one of ['Absolute', 'Relative']"),
    ("X_Columns\tTwo", "X_Columns", "is not one of ['No', 'One', 'Multi']"),
    ("Decimal_Separator\t.\t,", "Decimal_Separator", "several values"),
    ("Separator\t0", "Separator", "not part of a number"),
], ids=["time-pref-two", "time-pref-odd", "x-columns", "decimal-two", "separator-digit"])
def test_file_header_values_are_parsed_strictly(tmp_path, tag_line, field, words):
    tag = tag_line.split("\t")[0]
    header = "".join(line + "\n" if not line.startswith(tag) else tag_line + "\n"
                     for line in FILE_HEADER.splitlines())
    path = write(tmp_path, header + segment(ROWS))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == field
    assert words in info.value.message


def test_a_repeated_file_header_value_counts_once(tmp_path):
    header = FILE_HEADER.replace("Time_Pref\tAbsolute", "Time_Pref\tRelative\tRelative")
    log = read(write(tmp_path, header + segment(ROWS)))
    assert log.start_time is None  # Relative: no absolute start
    np.testing.assert_array_equal(log.channels["a"].values, [0.5, 1.5, 2.5, 3.5, 4.5, 5.5])


@pytest.mark.parametrize("count", ["\u00b2", "\u0663", "9" * 5000, "-2", "2.0"],
                         ids=["superscript", "arabic-indic", "5000-digits", "negative", "float"])
@pytest.mark.parametrize("tag", ["Channels", "Samples"])
def test_counts_are_ascii_digits_of_bounded_length(tmp_path, tag, count):
    text = FILE_HEADER + segment(ROWS)
    text = text.replace("Channels\t2", f"Channels\t{count}") if tag == "Channels" else (
        text.replace("Samples\t6\t6", f"Samples\t{count}\t{count}"))
    path = write(tmp_path, text)
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == tag
    assert "is not a count of at most 18 digits" in info.value.message
    assert len(info.value.message) < 200  # a 5000-digit value is not copied into the message


@pytest.mark.parametrize("x0, delta_x, field, words", [
    ("nan", "1.0E-3", "X0", "'nan' is not a number"),
    ("0", "inf", "Delta_X", "'inf' is not a number"),
    ("1_000", "1.0E-3", "X0", "'1_000' is not a number"),
    ("\u0661", "1.0E-3", "X0", "is not a number"),
    ("1e300", "1.0E-3", "X0", "not a finite number within +-1e+07 s"),
    ("0", "1e-300", "Delta_X", "below 1e-09 s"),
    ("0", "1e299", "Delta_X", "beyond +-1e+07 s"),
])
def test_header_numbers_are_plain_decimals_and_give_a_usable_time_axis(tmp_path, x0, delta_x,
                                                                         field, words):
    path = write(tmp_path, FILE_HEADER + segment(ROWS, x0=x0, delta_x=delta_x))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == field and words in info.value.message


@pytest.mark.parametrize("where", [0, 3], ids=["first-row", "later-row"])
def test_a_row_of_100000_extra_fields_is_refused_quickly(tmp_path, where):
    rows = list(ROWS)
    rows[where] += "\t" * 100_000
    path = write(tmp_path, FILE_HEADER + segment(rows))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == f"line {23 + where}"
    assert f"data row {where + 1} (line {23 + where}) has 100003 fields, expected 5" in (
        info.value.message)



def test_a_header_line_of_100000_trailing_separators_reads_in_linear_time(tmp_path):
    text = FILE_HEADER + segment(ROWS)
    text = text.replace("Y_Unit_Label\tV\tV\t\n", "Y_Unit_Label\tV\tV" + "\t" * 100_000 + "\n")
    log = read(write(tmp_path, text))
    assert log.header["segment_headers"][0]["Y_Unit_Label"] == ["V", "V"]
    assert log.channels["b"].unit == "V"


def test_a_single_data_row_without_a_final_newline_and_a_comment(tmp_path):
    """pandas' pyarrow engine finds no columns in it; the C engine reads it."""
    path = write(tmp_path, FILE_HEADER + segment([ROWS[1] + "\tnote"]).rstrip("\n"))
    log = read(path)
    np.testing.assert_array_equal(log.channels["b"].values, [-1.25])
    assert log.header["comments"] == ["note"]

# --- the fast path and the pandas path -------------------------------------------------------

def read_both_paths(path: Path, monkeypatch, **options):
    """The log read by the fast path (checked to be taken) and by the pandas path, which must
    give the same channels and header (but for the engine)."""
    taken = []
    real = lvm.read_floats

    def spy(block, width):
        values = real(block, width)
        taken.append(values is not None)
        return values

    with monkeypatch.context() as patch:
        patch.setattr(lvm, "read_floats", spy)
        fast = read(path, **options)
        patch.setattr(text_table, "FAST_PATH", False)
        slow = read(path, **options)
    assert taken == [True, False], "the fast path was not taken"
    assert list(fast.channels) == list(slow.channels)
    for name, a in fast.channels.items():
        b = slow.channels[name]
        np.testing.assert_array_equal(a.values, b.values)
        assert (a.unit, a.dt_s, a.t0_s, a.properties) == (b.unit, b.dt_s, b.t0_s, b.properties)
        assert (a.time_s is None and b.time_s is None) or np.array_equal(a.time_s, b.time_s)
    assert {**fast.header, "engine": ""} == {**slow.header, "engine": ""}
    assert (fast.start_time, fast.flags, fast.n_segments) == (
        slow.start_time, slow.flags, slow.n_segments)
    return fast, slow


MANY = [f"\t{k % 17}.5\t{-k / 3:.6f}" for k in range(3000)]
X_ONE = FILE_HEADER.replace("X_Columns\tNo", "X_Columns\tOne")
COMMA = FILE_HEADER.replace("Decimal_Separator\t.", "Decimal_Separator\t,").replace(
    "Time_Pref", "Operator\tJosé\nTime_Pref")
WELL_FORMED = {  # file text, options
    "X_Columns No": (FILE_HEADER + segment(MANY), {}),
    "empty comments, blank tail": (FILE_HEADER + segment([r + "\t" for r in MANY]) + "\t\n\n", {}),
    "irregular X_Columns One": (
        X_ONE + segment([f"{k / 1000 + (k % 3) * 1e-4:.6f}" + r for k, r in enumerate(MANY)]), {}),
    "X_Columns Multi": (
        FILE_HEADER.replace("X_Columns\tNo", "X_Columns\tMulti") + segment(
            [f"{k / 1000:.6f}\t{k % 5}\t{k / 1000:.6f}\t{k / 9:.6f}" for k in range(3000)],
            names="X_Value\ta\tX_Value\tb\tComment") + "\n", {}),
    "one header, two acquisitions": (FILE_HEADER + segment(MANY, samples=1500), {"segment": 2}),
}


@pytest.mark.parametrize("case", WELL_FORMED)
def test_fast_path_gives_the_channels_of_the_pandas_path(tmp_path, monkeypatch, case):
    text, options = WELL_FORMED[case]
    fast, _ = read_both_paths(write(tmp_path, text), monkeypatch, **options)
    assert fast.header["engine"] == "pyarrow"


def test_fast_path_hands_out_rows_of_one_owned_writeable_array(tmp_path):
    log = read(write(tmp_path, FILE_HEADER + segment(MANY)))
    a, b = log.channels["a"].values, log.channels["b"].values
    base = a.base
    # X (all empty: NaN), a, b; the Comment column is in no row
    assert base is b.base and base.shape == (3, 3000) and base.dtype == np.float64
    assert base.flags.c_contiguous and base.flags.owndata and base.flags.writeable
    assert np.isnan(base[0]).all()
    for values in (a, b):
        assert values.dtype == np.float64 and values.flags.c_contiguous and values.flags.writeable
    np.testing.assert_array_equal(b, [float(f"{-k / 3:.6f}") for k in range(3000)])
    assert log.channels["a"].calibrated(10.0, 0.0, consume=True) is a  # in place


def test_fast_path_decimal_comma_latin1_crlf_and_bom(tmp_path, monkeypatch):
    rows = [r.replace(".", ",") for r in MANY]
    text = COMMA + segment(rows, delta_x="2,000000E-3", x0="1,5")
    path = tmp_path / "latin1.lvm"
    path.write_bytes(text.replace("\n", "\r\n").encode("latin-1"))
    fast, _ = read_both_paths(path, monkeypatch)
    assert fast.header["encoding"] == "latin-1"
    assert fast.header["file_header"]["Operator"] == "José"
    assert fast.channels["a"].dt_s == 0.002 and fast.channels["a"].t0_s == 1.5
    np.testing.assert_array_equal(fast.channels["a"].values, [k % 17 + 0.5 for k in range(3000)])
    path = tmp_path / "bom.lvm"
    path.write_bytes(b"\xef\xbb\xbf" + text.replace("\n", "\r\n").encode("utf-8"))
    bom, _ = read_both_paths(path, monkeypatch)
    assert bom.header["encoding"] == "utf-8" and bom.header["file_header"]["Operator"] == "José"
    np.testing.assert_array_equal(bom.channels["b"].values, fast.channels["b"].values)


def test_fast_path_reads_only_the_head_of_the_file(tmp_path, monkeypatch):
    path = write(tmp_path, FILE_HEADER + segment(MANY))

    def no_whole_read(self):
        raise AssertionError("read whole")

    monkeypatch.setattr(Path, "read_bytes", no_whole_read)
    assert len(read(path).channels["a"].values) == 3000


def test_numbers_in_the_comment_column_keep_their_text(tmp_path):
    """pyarrow would read them as numbers; the pandas path keeps them as comments."""
    path = write(tmp_path, FILE_HEADER + segment([r + "\t7" for r in ROWS]))
    log = read(path)
    assert log.header["comments"] == ["7"] * len(ROWS)
    np.testing.assert_array_equal(log.channels["b"].values, [float(f"{-k}.25") for k in range(6)])


def test_second_segment_beyond_the_head_of_the_file(tmp_path):
    """The head shows one segment header; the rows after the first segment do not parse as
    numbers, so the pandas path finds the second one."""
    path = write(tmp_path, FILE_HEADER + segment(MANY) + segment(ROWS[:2], delta_x="0.5"))
    with pytest.raises(InputError, match="2 segments"):
        read(path)
    second = read(path, segment=2)
    np.testing.assert_array_equal(second.channels["a"].values, [0.5, 1.5])
    assert second.channels["a"].dt_s == 0.5
    assert len(read(path, segment=1).channels["b"].values) == 3000


def test_non_numeric_cell_deep_in_a_big_file(tmp_path):
    rows = [f"\t{k % 17}.5\t{-k / 3:.6f}" for k in range(60000)]  # 1.1 MB
    rows[50000] = "\t2.5\toverload"
    path = write(tmp_path, FILE_HEADER + segment(rows))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == "b"
    assert info.value.message == "non-numeric value 'overload' at data row 50001 (line 50023)"


# --- bad inputs -------------------------------------------------------------------------------

def test_data_row_missing_a_column(tmp_path):
    rows = list(ROWS)
    rows[2] = "\t2.5"  # lost its last field
    path = write(tmp_path, FILE_HEADER + segment(rows))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path)
    assert info.value.field == "b"
    assert "data row 3 (line 25)" in info.value.message and "missing: 'b'" in info.value.message


def test_names_line_with_fewer_names_than_channels(tmp_path):
    path = write(tmp_path, FILE_HEADER + segment(ROWS, names="X_Value\ta\tComment"))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "Channels"
    assert "says '2' channels" in info.value.message and "names 1" in info.value.message


def test_negative_delta_x(tmp_path):
    path = write(tmp_path, FILE_HEADER + segment(ROWS, delta_x="-1.000000E-3"))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == "Delta_X"
    assert "sampling interval must be a positive number" in info.value.message


def test_non_numeric_cell(tmp_path):
    rows = list(ROWS)
    rows[4] = "\t4.5\toverload"
    path = write(tmp_path, FILE_HEADER + segment(rows))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "b"
    assert "'overload'" in info.value.message and "data row 5 (line 27)" in info.value.message


def test_x_column_going_backwards(tmp_path):
    header = FILE_HEADER.replace("X_Columns\tNo", "X_Columns\tOne")
    rows = ["0.0\t1\t2", "0.1\t1\t2", "0.05\t1\t2"]
    path = write(tmp_path, header + segment(rows))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "X_Value" and "time decreases at data row 3" in info.value.message


def test_segment_header_cut_short(tmp_path):
    text = FILE_HEADER + segment(ROWS)
    path = write(tmp_path, text[:text.index("Delta_X")])
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "line 13" and "End_of_Header" in info.value.message


def test_segment_without_data_rows(tmp_path):
    path = write(tmp_path, FILE_HEADER + segment([], samples=10))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "" and "no data rows" in info.value.message


def test_not_an_lvm_file(tmp_path):
    path = write(tmp_path, "time,a\n0,1\n")
    assert not lvm.is_lvm(path)
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "" and "not a LabVIEW Measurement file" in info.value.message


def test_empty_file(tmp_path):
    path = write(tmp_path, "")
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == ""
    assert "empty" in info.value.message
