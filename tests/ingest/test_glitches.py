"""Glitch-proof calibration: logs written by the real writers with a known baseline and noise,
the same log again with NaN, inf, empty cells or outliers inserted, both read by the real
readers and calibrated; the glitched channel must equal the clean one (within noise where a
sample was repaired) and the repair must be in the run's flags."""
from datetime import UTC, datetime

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest.calibrate import (
    MAX_GAP_SAMPLES,
    calibrate_logs,
    gap_runs,
    robust_level,
)
from pipeline.ingest.log_spec import LogSpec
from pipeline.ingest.registry import read_log
from pipeline.run import RawChannel, RawLog
from pipeline.synthetic.writers import waveform_properties, write_delimited, write_lvm, write_tdms

RATE_HZ, N = 1000.0, 2000
TRIGGER_S = 0.4  # 50 % of the trigger ramp: run t = 0
BASE_V, STEP_V, NOISE_V = 0.037, 1.5, 0.002  # P1 raw: baseline, load from log time 0.6 s, noise
GAIN = 1000.0  # Pa / V
NOISE_PA = NOISE_V * GAIN
SENSORS = [
    {"name": "TRIG", "kind": "trigger", "log": "daq", "channel": "TRIG", "unit": "V"},
    {"name": "P1", "kind": "barrier_pressure", "log": "daq", "channel": "P1", "unit": "Pa", "gain": GAIN,
     "height_m": 0.015},
]


def _signals(seed=3):
    t = np.arange(N) / RATE_HZ
    trig = 5.0 * np.clip((t - TRIGGER_S) * RATE_HZ / 4 + 0.5, 0.0, 1.0)
    p1 = BASE_V + np.where(t >= 0.6, STEP_V, 0.0) + np.random.default_rng(seed).normal(0.0, NOISE_V, N)
    return {"time": t, "TRIG": trig, "P1": p1}


def _write(fmt, folder, columns, empty=()):
    """Write ``columns`` in format ``fmt``; ``empty`` lists (column, row) cells left empty."""
    folder.mkdir(exist_ok=True)
    if fmt == "csv":
        path = folder / "daq.csv"
        write_delimited(path, columns, value_format="%.9f")
        lines, first, offset = path.read_text().split("\n"), 1, 0
    elif fmt == "lvm":
        path = folder / "daq.lvm"
        write_lvm(path, {k: v for k, v in columns.items() if k != "time"}, units=["V", "V"],
                  delta_x_s=1 / RATE_HZ, start=datetime(2026, 3, 14, 10, 22), value_format="%.9f")
        lines = path.read_text(encoding="latin-1").split("\n")
        first, offset = next(i for i, line in enumerate(lines) if line.startswith("X_Value")) + 1, 0
    else:
        path = folder / "daq.tdms"
        props = waveform_properties(1 / RATE_HZ, datetime(2026, 3, 14, 10, 22, tzinfo=UTC), "V")
        write_tdms(path, {f"Barrier/{k}": (v, props) for k, v in columns.items() if k != "time"})
        return path
    names = list(columns)
    for column, row in empty:
        fields = lines[first + row].split("\t" if fmt == "lvm" else ",")
        fields[names.index(column) + offset] = ""
        lines[first + row] = ("\t" if fmt == "lvm" else ",").join(fields)
    path.write_text("\n".join(lines), encoding="latin-1" if fmt == "lvm" else "utf-8")
    return path


def _calibrate(path):
    spec = LogSpec(file=path.name, time_column="time" if path.suffix == ".csv" else None)
    log = read_log(path, spec)
    sensors = [dict(s, channel=f"Barrier/{s['channel']}" if path.suffix == ".tdms" else s["channel"]) for s in SENSORS]
    return calibrate_logs(sensors, {"daq": log}, "R1/run.toml", {"daq": path.name})


def _clean(fmt, tmp_path):
    channels, flags, alignment = _calibrate(_write(fmt, tmp_path / "clean", _signals()))
    assert flags == [] and "baseline_outliers" not in channels["P1"].meta
    return channels, alignment


# (format, what to insert: {column: {row: value}} or empty cells, the flag expected)
CASES = {
    "empty cell before the trigger (csv)": ("csv", {}, [("P1", 100)], "gaps_interpolated"),
    "nan before the trigger (lvm)": ("lvm", {"P1": {120: np.nan}}, [], "gaps_interpolated"),
    "inf before the trigger (tdms)": ("tdms", {"P1": {150: np.inf}}, [], "gaps_interpolated"),
    "-inf and nan late in the record (tdms)": ("tdms", {"P1": {1500: -np.inf, 1700: np.nan}}, [], "gaps_interpolated"),
    f"a gap of {MAX_GAP_SAMPLES} late (csv)": ("csv", {"P1": dict.fromkeys(range(1500, 1505), np.nan)}, [],
                                             "gaps_interpolated"),
    "outlier of 1e6 before the trigger (lvm)": ("lvm", {"P1": {200: 1e6}}, [], "baseline_outliers"),
    "two outliers before the trigger (csv)": ("csv", {"P1": {50: -300.0, 51: 4e3}}, [], "baseline_outliers"),
    "empty trigger cell on the step (lvm)": ("lvm", {}, [("TRIG", 400)], "gaps_interpolated"),
    "nan trigger sample on the step (tdms)": ("tdms", {"TRIG": {401: np.nan}}, [], "gaps_interpolated"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_glitched_log_calibrates_as_the_clean_one(tmp_path, case):
    fmt, inserted, empty, flag = CASES[case]
    clean, clean_alignment = _clean(fmt, tmp_path)
    columns = _signals()
    touched = {"TRIG": [], "P1": []}
    for column, rows in inserted.items():
        for row, value in rows.items():
            columns[column][row] = value
            touched[column].append(row)
    for column, row in empty:
        touched[column].append(row)
    channels, flags, alignment = _calibrate(_write(fmt, tmp_path / "glitched", columns, empty))
    assert flag in flags
    # the time base is the clean one: the trigger step is found where it was
    assert alignment["daq"]["time_zero_s"] == pytest.approx(clean_alignment["daq"]["time_zero_s"], abs=1e-9)
    for name in ("TRIG", "P1"):
        got, want = channels[name].values, clean[name].values
        assert np.isfinite(got).all()
        others = np.setdiff1d(np.arange(N), touched[name])
        if flag == "baseline_outliers" and name == "P1":
            # outliers stay in the record (the reduction judges them); the level removed is the clean one
            assert np.allclose(got[others], want[others], atol=0.05 * NOISE_PA)
            assert channels[name].meta["baseline"] == pytest.approx(clean[name].meta["baseline"], abs=0.05 * NOISE_PA)
            assert channels[name].meta["baseline_outliers"] == len(touched[name])
        else:
            # a repair inside the baseline window moves the level by about noise / window length
            assert np.allclose(got[others], want[others], atol=0.05 * NOISE_PA if name == "P1" else 1e-9)
            # a repaired sample: within the noise of the clean one (a trigger on its ramp: exact)
            tolerance = 4 * NOISE_PA if name == "P1" else 1e-6
            assert np.allclose(got[touched[name]], want[touched[name]], atol=tolerance)
            if touched[name]:
                assert channels[name].meta["gaps_interpolated"] == len(touched[name])
    baseline_noise = channels["P1"].meta["baseline_noise"]
    assert baseline_noise == pytest.approx(NOISE_PA, rel=0.15)  # the noise estimate ignores the glitch


def test_one_nan_before_the_trigger_no_longer_turns_the_channel_into_nan(tmp_path):
    columns = _signals()
    columns["P1"][10] = np.nan
    channels, flags, _ = _calibrate(_write("csv", tmp_path, columns))
    p1 = channels["P1"]
    load = p1.values[p1.t > 0.25]  # the load of 1500 Pa from run t = 0.2 s
    assert np.isfinite(p1.values).all() and np.median(load) == pytest.approx(STEP_V * GAIN, abs=NOISE_PA)
    assert "gaps_interpolated" in flags


def test_gap_longer_than_the_limit_fails_naming_log_and_channel(tmp_path):
    columns = _signals()
    columns["P1"][1500:1500 + MAX_GAP_SAMPLES + 1] = np.nan
    with pytest.raises(InputError) as info:
        _calibrate(_write("csv", tmp_path, columns))
    assert info.value.file == "R1/daq.csv" and info.value.field == "P1"
    assert f"{MAX_GAP_SAMPLES + 1} samples in a row" in info.value.message and "1.5 s" in info.value.message


def test_too_many_isolated_gaps_fail_the_channel(tmp_path):
    columns = _signals()
    columns["P1"][100:1900:60] = np.nan  # 30 of 2000 samples: 1.5 %
    with pytest.raises(InputError) as info:
        _calibrate(_write("tdms", tmp_path, columns))
    assert info.value.field == "Barrier/P1" and "30 of 2000 samples" in info.value.message


def test_non_finite_start_time_is_an_input_error_not_a_crash():
    values = np.where(np.arange(N) / RATE_HZ >= TRIGGER_S, 5.0, 0.0)
    raw = {"TRIG": RawChannel(name="TRIG", values=values, dt_s=1 / RATE_HZ, t0_s=np.nan),
           "P1": RawChannel(name="P1", values=np.zeros(N), dt_s=1 / RATE_HZ, t0_s=np.nan)}
    log = RawLog(path="daq.tdms", format="tdms", reader="test", channels=raw)
    with pytest.raises(InputError) as info:
        calibrate_logs(SENSORS, {"daq": log}, "R1/run.toml", {"daq": "daq.tdms"})
    assert info.value.file == "R1/daq.tdms" and "not a finite number" in info.value.message


def test_robust_level_of_a_noise_free_quantised_window():
    flat = np.full(400, 0.037)
    flat[7] = 0.037001  # one step of the last digit: not an outlier
    level = robust_level(flat)
    assert level.outliers == 0 and level.level == pytest.approx(flat.mean(), abs=1e-15)
    flat[9] = 1e6  # a spike: left out, the level exact
    level = robust_level(flat)
    assert level.outliers == 1 and level.level == pytest.approx(np.delete(flat, 9).mean(), abs=1e-15)


def test_robust_level_equals_the_mean_of_gaussian_noise():
    values = np.random.default_rng(5).normal(3.0, 0.5, 10_000)
    level = robust_level(values)
    assert level.outliers == 0 and level.level == values.mean()
    assert level.noise == pytest.approx(0.5, rel=0.03)


def test_gap_runs():
    starts, lengths = gap_runs(np.array([1, 1, 0, 0, 1, 0, 1, 1, 1], bool))
    assert starts.tolist() == [0, 4, 6] and lengths.tolist() == [2, 1, 3]
