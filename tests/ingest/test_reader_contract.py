"""The reader contract, run on every format (after neo's rawio_compliance and MNE's
_test_raw_reader): write a small file with known values, read it through the registry and
check what every reader promises."""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import nptdms
import numpy as np
import pandas as pd
import pytest

from pipeline.ingest import registry
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log
from pipeline.run import RawLog

RATE_HZ = 2400.0
N = 50


@dataclass
class Expected:
    """What reading the written file must give."""

    path: Path
    spec: LogSpec
    format: str
    library: str  # must appear in RawLog.reader
    values: dict[str, np.ndarray]
    units: dict[str, str]
    dt_s: float | None = None
    t0_s: float = 0.0
    time_s: np.ndarray | None = None
    start_time: datetime | None = None
    sniff: str = ""  # name of the module's is_<fmt> function
    extra: dict = field(default_factory=dict)


def _signal(seed: int) -> np.ndarray:
    # rounded to 6 decimals so the text formats hold the values exactly
    return np.round(np.random.default_rng(seed).normal(size=N), 6)


def write_tdms(folder: Path) -> Expected:
    path = folder / "daq.tdms"
    start = np.datetime64("2026-03-14T10:22:00.125000", "us")
    p1, trig = _signal(1), np.arange(N, dtype=np.int16) % 2
    waveform = {"wf_increment": 1.0 / RATE_HZ, "wf_start_offset": 0.5, "wf_start_time": start}
    half = N // 2
    with nptdms.TdmsWriter(path) as writer:
        for part in (slice(0, half), slice(half, N)):  # two segments
            writer.write_segment([
                nptdms.ChannelObject("Barrier/left", "P1", p1[part],
                                     properties={**waveform, "unit_string": "V"}),
                nptdms.ChannelObject("Barrier/left", "TRIG", trig[part], properties=waveform),
            ])
    return Expected(path, LogSpec(file=path.name), "tdms", f"npTDMS {nptdms.__version__}",
                    {"Barrier/left/P1": p1, "Barrier/left/TRIG": trig.astype(float)},
                    {"Barrier/left/P1": "V", "Barrier/left/TRIG": ""},
                    dt_s=1.0 / RATE_HZ, t0_s=0.5,
                    start_time=datetime(2026, 3, 14, 10, 22, 0, 125000, tzinfo=UTC),
                    sniff="is_tdms")


def write_lvm(folder: Path) -> Expected:
    path = folder / "daq.lvm"
    p1, p2 = _signal(2), _signal(3)
    rows = "".join(f"\t{a:.6f}\t{b:.6f}\n" for a, b in zip(p1, p2, strict=True))
    path.write_text(
        "LabVIEW Measurement\t\nWriter_Version\t2\nReader_Version\t2\nSeparator\tTab\n"
        "Decimal_Separator\t.\nMulti_Headings\tNo\nX_Columns\tNo\nTime_Pref\tAbsolute\n"
        "Date\t2026/03/14\nTime\t10:22:00.125\n***End_of_Header***\t\n\t\n"
        "Channels\t2\t\t\n"
        f"Samples\t{N}\t{N}\t\n"
        "Date\t2026/03/14\t2026/03/14\t\n"
        "Time\t10:22:00.125\t10:22:00.125\t\n"
        "Y_Unit_Label\tV\tkPa\t\n"
        "X_Dimension\tTime\tTime\t\n"
        "X0\t5.0000000000000000E-1\t5.0000000000000000E-1\t\n"
        f"Delta_X\t{1 / RATE_HZ:.12f}\t{1 / RATE_HZ:.12f}\t\n"
        "***End_of_Header***\t\t\t\n"
        "X_Value\tP1\tP2\tComment\n" + rows, encoding="ascii")
    return Expected(path, LogSpec(file=path.name), "lvm", f"pandas {pd.__version__}",
                    {"P1": p1, "P2": p2}, {"P1": "V", "P2": "kPa"},
                    dt_s=float(f"{1 / RATE_HZ:.12f}"), t0_s=0.5,
                    start_time=datetime(2026, 3, 14, 10, 22, 0, 125000), sniff="is_lvm")


def write_csv(folder: Path) -> Expected:
    path = folder / "daq.csv"
    p1, p2 = _signal(4), _signal(5)
    t = 1.0 + np.arange(N) / 1000.0
    rows = "".join(f"{ti:.3f},{a:.6f},{b:.6f}\n" for ti, a, b in zip(t, p1, p2, strict=True))
    path.write_text("time,P1,P2\ns,kPa,kPa\n" + rows, encoding="ascii")
    spec = LogSpec(file=path.name, time_column="time", units_row=True)
    return Expected(path, spec, "delimited", f"pandas {pd.__version__}",
                    {"P1": p1, "P2": p2}, {"P1": "kPa", "P2": "kPa"},
                    dt_s=(t[-1] - t[0]) / (N - 1), t0_s=1.0, sniff="is_delimited")


WRITERS = {"tdms": write_tdms, "lvm": write_lvm, "delimited": write_csv}


@pytest.fixture(params=sorted(WRITERS))
def written(request, tmp_path) -> Expected:
    return WRITERS[request.param](tmp_path)


@pytest.fixture(params=["delimited", "lvm"])
def written_text(request, tmp_path) -> Expected:
    return WRITERS[request.param](tmp_path)


def _snapshot(folder: Path) -> dict[str, tuple[bytes, int]]:
    return {p.name: (p.read_bytes(), p.stat().st_mtime_ns) for p in sorted(folder.iterdir())}


def test_reads_a_raw_log_of_its_format(written):
    log = read_log(written.path, written.spec)
    assert isinstance(log, RawLog)
    assert log.path == written.path
    assert log.format == written.format
    assert written.library in log.reader
    assert log.n_segments >= 1
    assert all(isinstance(flag, str) for flag in log.flags) and "truncated" not in log.flags


def test_channels_are_keyed_by_manifest_name_and_hold_the_written_values(written):
    log = read_log(written.path, written.spec)
    assert set(log.channels) == set(written.values)
    for name, expected in written.values.items():
        channel = log.channels[name]
        assert channel.name == name
        assert channel.values.dtype == np.float64
        np.testing.assert_array_equal(channel.values, expected)
        assert channel.unit == written.units[name]


def test_text_readers_hand_over_arrays_calibration_overwrites_in_place(written_text):
    """No copy of a large text log: its values are writeable, C-contiguous float64."""
    log = read_log(written_text.path, written_text.spec)
    for name, channel in log.channels.items():
        values = channel.values
        assert values.dtype == np.float64
        assert values.flags.c_contiguous and values.flags.writeable
        out = channel.calibrated(2.0, 0.5, consume=True)
        assert out is values
        np.testing.assert_array_equal(out, 2.0 * written_text.values[name] + 0.5)


def test_time_base(written):
    log = read_log(written.path, written.spec)
    assert log.start_time == written.start_time
    for channel in log.channels.values():
        if written.time_s is None:
            assert channel.time_s is None
            assert channel.dt_s == pytest.approx(written.dt_s, rel=1e-12)
            assert channel.t0_s == pytest.approx(written.t0_s, rel=1e-12)
        else:
            np.testing.assert_array_equal(channel.time_s, written.time_s)


def test_header_and_properties_are_json_serialisable(written):
    log = read_log(written.path, written.spec)
    json.dumps(log.header)
    for channel in log.channels.values():
        json.dumps(channel.properties)


def test_raw_file_is_left_untouched_and_nothing_is_written_beside_it(written):
    before = _snapshot(written.path.parent)
    read_log(written.path, written.spec)
    read_log(written.path, written.spec)  # a second read finds no cache either
    assert _snapshot(written.path.parent) == before


def test_registry_picks_the_module_whose_sniff_accepts_the_file(written):
    module = registry.reader_for(written.path)
    assert getattr(module, written.sniff)(written.path)
    assert written.path.suffix in module.SUFFIXES


def test_every_read_meets_the_invariants_the_fuzz_harness_checks(written):
    from fuzz.targets import check_raw_log

    log = read_log(written.path, written.spec)
    check_raw_log(log, written.format, equal_lengths=written.format != "tdms")


@pytest.mark.parametrize("change, words", [
    ({"values": np.empty(0)}, "values"),
    ({"t0_s": 2e7}, "time axis"),
    ({"dt_s": 1e-12}, "dt_s"),
    ({"dt_s": None, "time_s": np.array([0.0, 1.0, 1.0])}, "strictly increasing"),
    ({"dt_s": None, "time_s": np.array([0.0, np.nan, 2.0])}, "not finite"),
], ids=["empty", "late", "tiny-dt", "repeated-time", "nan-time"])
def test_the_invariants_refuse_a_log_that_breaks_them(written, change, words):
    """The harness's oracle can fail: a channel of the read log changed to break one rule."""
    from fuzz.targets import Invalid, check_raw_log

    log = read_log(written.path, written.spec)
    channel = next(iter(log.channels.values()))
    if "values" not in change:
        channel.values = channel.values[:3]
    for key, value in change.items():
        object.__setattr__(channel, key, value)
    with pytest.raises(Invalid, match=words):
        check_raw_log(log, written.format, equal_lengths=False)
