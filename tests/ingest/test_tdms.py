"""TDMS reader: the facts of the real files in ../shared/data/external/tdms (README section 2),
truncated files and bad inputs."""
from __future__ import annotations

import json
import shutil
import struct
from datetime import UTC, datetime
from pathlib import Path

import nptdms
import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest import tdms
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log

DIGITAL_GROUP = "07/09/2012 06:58:23 PM - Digital Input - "
DIGITAL_CHANNEL = "Dev1_port3_line7 - line 0"
RAW1 = {  # channel: (first, last, min, max), README table 2.2
    "First  Channel": (-0.18402661214026306, 0.0009155552842799158, -0.29725028229621264,
                       0.4147465437788018),
    "Second Chan": (1.0303048799096652, 0.8291879024628437, 0.5508590960417493,
                    1.2543107394634847),
    "Third Chan": (1.7352824488052003, 2.077700125125889, 1.390728476821192, 2.0996734519486067),
    "Fourth Chan": (2.49824518570513, 2.511368144779809, 2.216559343241676, 2.9206213568529313),
    "Fifth Chan": (3.2273323770867033, 3.6780907620471814, 3.0396435438093206,
                   3.7205114902188177),
    "Sixth Chan": (4.336680196539201, 3.9255958738975187, 3.80138554033021, 4.502700888088626),
    "Seventh Cha": (5.043183690908536, 5.074922940763573, 4.555192724387341, 5.248573259681997),
}


def read(path: Path):
    return read_log(path, LogSpec(file=path.name))


# --- real files -------------------------------------------------------------------------------

def test_digital_input_groups_with_slash_and_colon_in_their_names(external_data):
    log = read(external_data / "tdms" / "Digital_Input.tdms")
    expected = {  # group suffix: (samples, wf_increment, sum)
        "All Data": (20000, 0.0005, 10000),
        "Decimated Data_Level1": (400, 0.025, 200),
        "Decimated Data_Level2": (8, 1.25, 4),
    }
    assert set(log.channels) == {f"{DIGITAL_GROUP}{g}/{DIGITAL_CHANNEL}" for g in expected}
    for suffix, (n, dt, total) in expected.items():
        channel = log.channels[f"{DIGITAL_GROUP}{suffix}/{DIGITAL_CHANNEL}"]
        assert channel.properties["group"] == DIGITAL_GROUP + suffix
        assert channel.properties["channel"] == DIGITAL_CHANNEL
        assert channel.values.dtype == np.float64 and len(channel.values) == n
        assert channel.values.sum() == total
        assert (channel.values[0], channel.values[-1]) == (0.0, 1.0)
        assert channel.dt_s == dt
        assert channel.t0_s == 0.0  # no wf_start_offset: defaults to 0
        assert channel.unit == ""
    level1 = log.channels[f"{DIGITAL_GROUP}Decimated Data_Level1/{DIGITAL_CHANNEL}"]
    np.testing.assert_array_equal(level1.values[:10], [0, 1, 0, 1, 0, 1, 0, 1, 0, 1])


def test_digital_input_start_time_header_and_segments(external_data):
    log = read(external_data / "tdms" / "Digital_Input.tdms")
    assert log.start_time == datetime(2012, 7, 9, 23, 58, 24, 593732, tzinfo=UTC)
    assert log.header["n_segments_tdms"] == 9
    assert log.header["properties"]["WriterName"] == "LabVIEW SignalExpress 2011"
    assert log.header["properties"]["DateTime"] == "2012-07-09T23:58:24.000000"
    assert log.flags == [] and log.n_segments == 1
    json.dumps(log.header)


def test_raw1_daqmx_scaled_values(external_data):
    log = read(external_data / "tdms" / "raw1.tdms")
    assert set(log.channels) == {f"Layer Data/{name}" for name in RAW1}
    for name, (first, last, low, high) in RAW1.items():
        channel = log.channels[f"Layer Data/{name}"]
        values = channel.values
        assert len(values) == 2000 and not np.isnan(values).any()
        np.testing.assert_allclose([values[0], values[-1], values.min(), values.max()],
                                   [first, last, low, high], rtol=1e-12)
        assert channel.unit == "Volts"
        assert channel.dt_s == pytest.approx(2e-05, rel=1e-12)
        assert channel.t0_s == 0.0
    np.testing.assert_allclose(
        log.channels["Layer Data/First  Channel"].values[:10],
        [-0.18402661, 0.14801477, -0.24506363, -0.29725028, -0.20020142, 0.18158513,
         0.02380444, 0.20661031, 0.20447401, 0.2517777], atol=5e-9)
    assert log.start_time == datetime(2016, 12, 15, 22, 35, 21, tzinfo=UTC)
    assert log.header["n_segments_tdms"] == 3


def test_big_endian_relative_waveforms(external_data):
    log = read(external_data / "tdms" / "big_endian.tdms")
    assert set(log.channels) == {"Measured Data/Amplitude sweep", "Measured Data/Phase sweep"}
    amplitude = log.channels["Measured Data/Amplitude sweep"]
    phase = log.channels["Measured Data/Phase sweep"]
    for channel in (amplitude, phase):
        assert len(channel.values) == 3500
        assert channel.dt_s == 0.001 and channel.t0_s == 0.0
        assert channel.properties["NI_ChannelName"] == "Sine"
    assert amplitude.values.sum() == pytest.approx(92.4168263064218, rel=1e-12)
    assert phase.values.sum() == pytest.approx(24.607279472921544, rel=1e-12)
    assert (amplitude.values.min(), amplitude.values.max()) == pytest.approx(
        (-5.9980092134997065, 5.999957363359484), rel=1e-12)
    assert phase.values[-1] == pytest.approx(0.8446644287207723, rel=1e-12)
    np.testing.assert_allclose(
        phase.values[:10], [0, 0.0634176, 0.1265799, 0.1892325, 0.2511234, 0.3120033,
                            0.3716271, 0.4297548, 0.4861524, 0.5405928], atol=5e-8)
    # wf_start_time is the LabVIEW epoch: a relative waveform has no absolute start
    assert log.start_time is None
    assert log.header["wf_time_pref"] == "relative"
    assert phase.properties["NI_ExpStartTimeStamp"] == "2018-11-13T23:04:49.854590"
    assert log.header["n_segments_tdms"] == 2


# --- truncated files --------------------------------------------------------------------------

def write_segments(path: Path, n_segments: int = 3, n: int = 100,
                   properties: dict | None = None) -> dict[str, np.ndarray]:
    """A TDMS file of ``n_segments`` segments of ``n`` samples per channel; returns the values."""
    properties = {"wf_increment": 0.01} if properties is None else properties
    a = np.arange(n_segments * n, dtype=np.float64)
    b = -np.arange(n_segments * n, dtype=np.int32)
    with nptdms.TdmsWriter(path) as writer:
        for k in range(n_segments):
            part = slice(k * n, (k + 1) * n)
            writer.write_segment([nptdms.ChannelObject("G", "a", a[part], properties=properties),
                                  nptdms.ChannelObject("G", "b", b[part], properties=properties)])
    return {"G/a": a, "G/b": b.astype(np.float64)}


def segment_starts(path: Path) -> list[int]:
    raw, starts, pos = path.read_bytes(), [], 0
    while pos < len(raw):
        starts.append(pos)
        pos += 28 + struct.unpack("<Q", raw[pos + 12:pos + 20])[0]
    return starts


def cut(path: Path, size: int) -> None:
    path.write_bytes(path.read_bytes()[:size])


def assert_leading_part(log, full: dict[str, np.ndarray]) -> None:
    for name, values in full.items():
        got = log.channels[name].values
        np.testing.assert_array_equal(got, values[:len(got)])  # read as is, never padded


def test_cut_in_the_last_segments_data_keeps_the_whole_values_read(tmp_path):
    path = tmp_path / "cut.tdms"
    full = write_segments(path)
    size = path.stat().st_size
    cut(path, size - 150)
    log = read(path)
    assert "truncated" in log.flags
    assert log.header["truncated"] == {"declared_bytes": size, "file_bytes": size - 150,
                                       "segment": 3}
    assert log.header["n_segments_tdms"] == 3
    lengths = [len(c.values) for c in log.channels.values()]
    assert sum(lengths) < 600 and min(lengths) >= 200
    assert_leading_part(log, full)
    assert any("less data than expected" in w for w in log.header["nptdms_warnings"])


def test_truncated_real_file_keeps_the_leading_samples(external_data, tmp_path):
    path = tmp_path / "Digital_Input.tdms"
    shutil.copyfile(external_data / "tdms" / "Digital_Input.tdms", path)
    cut(path, 21000)  # inside segment 4, the raw data of the "All Data" group
    full = read(external_data / "tdms" / "Digital_Input.tdms")
    log = read(path)
    assert "truncated" in log.flags
    assert log.header["truncated"] == {"declared_bytes": 21678, "file_bytes": 21000,
                                       "segment": 4}
    name = f"{DIGITAL_GROUP}All Data/{DIGITAL_CHANNEL}"
    assert set(log.channels) == {name}  # the decimated groups come in later segments
    values = log.channels[name].values
    assert len(values) == 19322
    np.testing.assert_array_equal(values, full.channels[name].values[:19322])


def test_truncated_daqmx_file_that_lost_its_waveform_properties(external_data, tmp_path):
    path = tmp_path / "raw1.tdms"
    shutil.copyfile(external_data / "tdms" / "raw1.tdms", path)
    cut(path, path.stat().st_size - 5001)  # inside segment 2; segment 3 held the wf_ properties
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path)
    assert info.value.field == "Layer Data/First  Channel.wf_increment"
    assert "truncated at byte 29567" in info.value.message


@pytest.mark.parametrize("into", [10, 28 + 20], ids=["lead-in", "metadata"])
def test_cut_in_the_last_segments_lead_in_or_metadata_keeps_complete_segments(tmp_path, into):
    path = tmp_path / "cut.tdms"
    full = write_segments(path)
    cut(path, segment_starts(path)[2] + into)
    log = read(path)
    assert "truncated" in log.flags
    assert log.header["truncated"]["segment"] == 3
    for name, values in full.items():
        np.testing.assert_array_equal(log.channels[name].values, values[:200])


def test_segment_length_never_written_is_truncated(tmp_path):
    path = tmp_path / "open.tdms"
    full = write_segments(path)
    raw = bytearray(path.read_bytes())
    last = segment_starts(path)[-1]
    raw[last + 12:last + 20] = b"\xff" * 8  # what LabVIEW leaves when it does not close the file
    path.write_bytes(bytes(raw))
    log = read(path)
    assert "truncated" in log.flags
    assert log.header["truncated"]["declared_bytes"] is None
    assert_leading_part(log, full)


def test_cut_inside_the_first_segment_is_an_error(tmp_path):
    path = tmp_path / "cut.tdms"
    write_segments(path)
    cut(path, 40)
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == ""
    assert "no channel" in info.value.message


# --- bad inputs -------------------------------------------------------------------------------

def test_random_bytes_are_not_tdms(tmp_path):
    path = tmp_path / "noise.tdms"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    assert not tdms.is_tdms(path)
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and info.value.field == ""
    assert info.value.message.startswith("not a readable TDMS file")


def test_tdms_tag_then_garbage_is_reported_not_raised_raw(tmp_path):
    path = tmp_path / "garbage.tdms"
    path.write_bytes(b"TDSm" + np.random.default_rng(1).bytes(200))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "" and "not a readable TDMS file" in info.value.message


def test_empty_file(tmp_path):
    path = tmp_path / "empty.tdms"
    path.write_bytes(b"")
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path) and "empty" in info.value.message


def test_channel_without_wf_increment_has_no_time_base(tmp_path):
    path = tmp_path / "no_dt.tdms"
    write_segments(path, n_segments=1, properties={"unit_string": "V"})
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "G/a.wf_increment"
    assert "time base" in info.value.message


@pytest.mark.parametrize("dt", [0.0, -0.001])
def test_non_positive_wf_increment(tmp_path, dt):
    path = tmp_path / "bad_dt.tdms"
    write_segments(path, n_segments=1, properties={"wf_increment": dt})
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "G/a.wf_increment"
    assert "must be a positive number" in info.value.message


_WHEN = np.datetime64("2026-03-14T10:00:00", "us")


@pytest.mark.parametrize("properties, field, words", [
    ({"wf_increment": "0.001"}, "wf_increment", "got a string '0.001'"),
    ({"wf_increment": _WHEN}, "wf_increment", "got a timestamp"),
    ({"wf_increment": True}, "wf_increment", "got a boolean"),
    ({"wf_increment": float("nan")}, "wf_increment", "positive number, got nan"),
    ({"wf_increment": float("inf")}, "wf_increment", "positive number, got inf"),
    ({"wf_increment": 1e-300}, "wf_increment", "below 1e-09 s"),
    ({"wf_increment": 1e300}, "wf_increment", "beyond +-1e+07 s"),
    ({"wf_increment": 0.001, "wf_start_offset": "abc"}, "wf_start_offset", "got a string"),
    ({"wf_increment": 0.001, "wf_start_offset": _WHEN}, "wf_start_offset", "got a timestamp"),
    ({"wf_increment": 0.001, "wf_start_offset": float("nan")}, "wf_start_offset", "nan s"),
    ({"wf_increment": 0.001, "wf_start_offset": -float("inf")}, "wf_start_offset", "-inf s"),
    ({"wf_increment": 0.001, "wf_start_offset": 1e300}, "wf_start_offset", "1e+300 s"),
    ({"wf_increment": 0.001, "wf_start_time": "yesterday"}, "wf_start_time",
     "must be a timestamp, got a string"),
    ({"wf_increment": 0.001, "wf_start_time": 3.5}, "wf_start_time", "got a float"),
    ({"wf_increment": 0.001, "wf_start_time": np.datetime64("9999-12-31T23:59:59", "us")},
     "wf_start_time", "out of range"),
    ({"wf_increment": 0.001, "wf_start_time": np.datetime64("1800-01-01T00:00:00", "us")},
     "wf_start_time", "out of range"),
], ids=lambda v: v if isinstance(v, str) else None)
def test_waveform_properties_of_a_wrong_type_or_range(tmp_path, properties, field, words):
    path = tmp_path / "props.tdms"
    write_segments(path, n_segments=1, properties=properties)
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.file == str(path)
    assert info.value.field == f"G/a.{field}"
    assert words in info.value.message


def test_integer_wf_increment_and_offset_are_numbers(tmp_path):
    path = tmp_path / "ints.tdms"
    write_segments(path, n_segments=1, properties={"wf_increment": np.int32(2),
                                                   "wf_start_offset": np.int64(-3)})
    channel = read(path).channels["G/a"]
    assert (channel.dt_s, channel.t0_s) == (2.0, -3.0)


def test_a_channel_starting_years_later_is_an_error_not_a_time_axis(tmp_path):
    """Each start time is plausible alone, but together they would put one channel's samples
    decades after the log's t = 0."""
    path = tmp_path / "years.tdms"
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("G", "early", np.zeros(4), properties={
                "wf_increment": 0.1, "wf_start_time": np.datetime64("1990-01-01", "us")}),
            nptdms.ChannelObject("G", "late", np.zeros(4), properties={
                "wf_increment": 0.1, "wf_start_time": _WHEN}),
        ])
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "G/late.wf_start_offset"
    assert "starts 1.14" in info.value.message and "after the log's wf_start_time" in (
        info.value.message)


# --- time base and metadata details -----------------------------------------------------------

def test_channels_starting_later_get_the_difference_in_t0(tmp_path):
    path = tmp_path / "starts.tdms"
    start = np.datetime64("2026-03-14T10:00:00", "us")
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("G", "early", np.zeros(4), properties={
                "wf_increment": 0.1, "wf_start_time": start}),
            nptdms.ChannelObject("G", "late", np.zeros(4), properties={
                "wf_increment": 0.1, "wf_start_time": start + np.timedelta64(500, "ms"),
                "wf_start_offset": 0.25}),
        ])
    log = read(path)
    assert log.start_time == datetime(2026, 3, 14, 10, tzinfo=UTC)
    assert log.channels["G/early"].t0_s == 0.0
    assert log.channels["G/late"].t0_s == pytest.approx(0.75)


def test_string_channels_are_listed_not_read(tmp_path):
    path = tmp_path / "strings.tdms"
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("G", "x", np.ones(3), properties={"wf_increment": 1.0}),
            nptdms.ChannelObject("G", "note", np.array(["a", "b", "c"])),
        ])
    log = read(path)
    assert set(log.channels) == {"G/x"}
    assert log.header["non_numeric_channels"] == ["G/note"]


def test_channels_without_samples_are_listed_not_read(tmp_path):
    path = tmp_path / "empty_channel.tdms"
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("G", "x", np.ones(3), properties={"wf_increment": 1.0}),
            nptdms.ChannelObject("G", "none", np.zeros(0), properties={"wf_increment": 1.0}),
        ])
    log = read(path)
    assert set(log.channels) == {"G/x"}
    assert log.header["empty_channels"] == ["G/none"]


def test_a_file_of_only_empty_or_text_channels_is_an_error(tmp_path):
    path = tmp_path / "nothing.tdms"
    with nptdms.TdmsWriter(path) as writer:
        writer.write_segment([
            nptdms.ChannelObject("G", "none", np.zeros(0), properties={"wf_increment": 1.0}),
            nptdms.ChannelObject("G", "note", np.array(["a"])),
        ])
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field == "" and "no TDMS channel holds numeric samples" in (
        info.value.message)


def test_daqmx_scales_npTDMS_cannot_apply_are_an_error_naming_the_channel(external_data,
                                                                         tmp_path):
    """raw1.tdms is DAQmx raw data scaled by its NI_Scale properties; with the scale's type
    renamed npTDMS has no scaling for it."""
    raw = (external_data / "tdms" / "raw1.tdms").read_bytes()
    assert raw.count(b"NI_Scale[1]_Linear_Slope") >= 1
    path = tmp_path / "raw1.tdms"
    path.write_bytes(raw.replace(b"NI_Scale[1]_Linear_Slope", b"NI_Scale[1]_Linear_Slopx"))
    with pytest.raises(InputError) as info:
        read(path)
    assert info.value.field.startswith("Layer Data/")
    assert "npTDMS cannot give the channel's values" in info.value.message


_ODD_VALUES = [1e-3, 2.5e-4, 0.0, -1e-3, float("nan"), float("inf"), 1e-300, 1e300, 7,
               np.int32(2), np.uint64(2**64 - 1), np.float32(1e-3), True, "0.001", "",
               np.datetime64("2026-03-14T10:22:00", "us"), np.datetime64("1904-01-01", "us"),
               np.datetime64("2300-01-01", "us")]


_GOOD_VALUES = {"wf_increment": 1e-3, "wf_start_offset": -0.25,
                "wf_start_time": np.datetime64("2026-03-14T10:22:00", "us")}


def test_random_property_types_give_a_clean_error_or_the_written_values(tmp_path):
    """Files npTDMS writes with waveform properties of random types and values: each is either
    refused naming the channel's property, or read with exactly the values and time base
    written."""
    rng = np.random.default_rng(5)
    outcomes = {"read": 0, "refused": 0}
    for k in range(80):
        properties = {key: _ODD_VALUES[int(rng.integers(len(_ODD_VALUES)))]
                      if rng.random() < 0.3 else good
                      for key, good in _GOOD_VALUES.items() if rng.random() < 0.9}
        values = rng.normal(size=int(rng.integers(1, 20)))
        path = tmp_path / f"random{k}.tdms"
        with nptdms.TdmsWriter(path) as writer:
            writer.write_segment([nptdms.ChannelObject("G", "a", values, properties=properties)])
        try:
            channel = read(path).channels["G/a"]
        except InputError as error:
            outcomes["refused"] += 1
            assert error.field.startswith("G/a.wf_") and error.file == str(path)
            continue
        outcomes["read"] += 1
        np.testing.assert_array_equal(channel.values, values)
        assert channel.dt_s == float(properties["wf_increment"]) > 0
        assert channel.t0_s == float(properties.get("wf_start_offset", 0.0))
    assert outcomes["read"] >= 20 and outcomes["refused"] >= 20, outcomes
