"""Calibration and alignment against signals with a known answer."""
from datetime import UTC, datetime, timedelta

import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.ingest.calibrate import calibrate_logs, sensor_gain
from pipeline.run import RawChannel, RawLog
from pipeline.trigger import find_trigger_step


def _step(t, t_step, low=0.0, high=5.0):
    """A step with a linear transition over 4 sample intervals, centred on ``t_step``: linear
    interpolation between the samples on the ramp finds ``t_step`` exactly."""
    width = 4 * (t[1] - t[0])
    return low + (high - low) * np.clip((t - t_step) / width + 0.5, 0.0, 1.0)


@pytest.mark.parametrize("t_step", [0.41234, 0.5, 0.2999])
def test_trigger_step_time_is_interpolated(t_step):
    t = np.arange(1000) / 1000.0
    step = find_trigger_step(_step(t, t_step))
    assert step.rising
    assert step.time_s(0.0, 1e-3, None) == pytest.approx(t_step, abs=1e-9)
    assert step.time_s(0.0, None, t) == pytest.approx(t_step, abs=1e-9)


def test_falling_trigger_and_noise_spike_do_not_fool_it():
    rng = np.random.default_rng(0)
    t = np.arange(4000) / 2000.0
    v = _step(t, 1.2345, low=5.0, high=0.0) + rng.normal(0, 0.02, t.size)
    v[500] = 0.0  # a single glitch before the step: not a step (debounced)
    step = find_trigger_step(v)
    assert not step.rising
    assert step.time_s(0.0, 1 / 2000, None) == pytest.approx(1.2345, abs=0.5 / 2000)


def test_no_step_in_flat_or_noisy_record():
    rng = np.random.default_rng(1)
    t = np.arange(1000) / 1000.0
    assert find_trigger_step(rng.normal(0, 0.05, t.size)) is None
    assert find_trigger_step(np.full(t.size, 5.0)) is None


def test_sensor_gain_folds_units_and_area():
    assert sensor_gain({"kind": "barrier_pressure", "unit": "kPa", "gain": 2.0, "offset": 0.5}) == (2000.0, 500.0)
    gain, offset = sensor_gain({"kind": "barrier_force", "unit": "N", "gain": 10.0, "offset": 1.0, "area_m2": 2e-4})
    assert gain == pytest.approx(5e4) and offset == pytest.approx(5e3)


def _log(name, t0_s, rate, n, channels, start=None):
    raw = {k: RawChannel(name=k, values=np.asarray(v, float), dt_s=1 / rate, t0_s=t0_s) for k, v in channels.items()}
    return RawLog(path=f"{name}.x", format="test", reader="test", channels=raw, start_time=start)


def _sensors():
    return [
        {"name": "TRIG", "kind": "trigger", "log": "daq", "channel": "T", "unit": "V"},
        {"name": "P1", "kind": "barrier_pressure", "log": "daq", "channel": "P", "unit": "kPa", "gain": 2.0, "height_m": 0.01},
        {"name": "F2", "kind": "barrier_force", "log": "daq", "channel": "F", "unit": "N", "gain": 1.0, "area_m2": 1e-3, "height_m": 0.05},
        {"name": "T2", "kind": "trigger", "log": "basal", "channel": "T", "unit": "V"},
        {"name": "N1", "kind": "basal_normal", "log": "basal", "channel": "N", "unit": "Pa", "gain": 100.0, "x_m": 2.3},
    ]


def _two_logs():
    """daq at 2 kHz, trigger at log time 0.7 s; basal at 500 Hz starting 0.25 s later, trigger at its 0.45 s."""
    n1, n2 = 4000, 1000
    t1, t2 = np.arange(n1) / 2000.0, np.arange(n2) / 500.0
    p_kpa_raw = 0.3 + np.where(t1 > 1.0, 1.5, 0.0)  # 0.3 raw baseline, +1.5 raw -> +3 kPa at run t > 0.3
    force = 0.02 + np.where(t1 > 1.2, 4.0, 0.0)  # N
    normal = 0.7 + np.where(t2 > 0.95, 8.0, 0.0)  # raw; +800 Pa at run t > 0.5
    daq = _log("daq", 0.0, 2000.0, n1, {"T": _step(t1, 0.7), "P": p_kpa_raw, "F": force})
    basal = _log("basal", 0.0, 500.0, n2, {"T": _step(t2, 0.45), "N": normal})
    return {"daq": daq, "basal": basal}


def test_calibrate_aligns_logs_on_their_triggers_and_removes_baselines():
    channels, flags, alignment = calibrate_logs(_sensors(), _two_logs(), "R/run.toml", {"daq": "daq.x", "basal": "basal.x"})
    assert flags == []
    assert alignment["daq"]["time_zero_s"] == pytest.approx(0.7)
    assert alignment["basal"]["time_zero_s"] == pytest.approx(0.45)
    p1, f2, n1 = channels["P1"], channels["F2"], channels["N1"]
    assert p1.unit == "Pa" and f2.unit == "Pa" and channels["TRIG"].unit == "V"
    assert p1.t0_s == pytest.approx(-0.7) and n1.t0_s == pytest.approx(-0.45)
    # baseline removed: zero before the load, the calibrated step after it
    assert np.allclose(p1.values[p1.t < 0.25], 0.0) and np.allclose(p1.values[p1.t > 0.35], 3000.0)
    assert p1.meta["baseline"] == pytest.approx(600.0)
    assert np.allclose(f2.values[f2.t > 0.55], 4.0 / 1e-3)  # pressure = force / area
    assert np.allclose(n1.values[n1.t < 0.45], 0.0) and np.allclose(n1.values[n1.t > 0.55], 800.0)
    # the trigger keeps its levels: it is not baseline-corrected
    assert channels["TRIG"].values.max() == pytest.approx(5.0)


def test_untriggered_log_aligned_by_absolute_start_time():
    logs = _two_logs()
    start = datetime(2026, 3, 14, 10, 0, tzinfo=UTC)
    logs["daq"].start_time = start
    logs["basal"].start_time = start + timedelta(seconds=0.25)
    sensors = [s for s in _sensors() if s["name"] != "T2"]
    channels, flags, alignment = calibrate_logs(sensors, logs, "R/run.toml", {"daq": "d", "basal": "b"})
    # basal started 0.25 s after daq, whose t = 0 is 0.7 s into it: basal log time 0.45 s is t = 0
    assert alignment["basal"]["time_zero_s"] == pytest.approx(0.45)
    assert "no_baseline" in flags  # basal has no pre-trigger window of its own
    assert channels["N1"].t0_s == pytest.approx(-0.45)


def test_untriggered_log_without_clock_is_flagged():
    sensors = [s for s in _sensors() if s["name"] != "T2"]
    _, flags, _ = calibrate_logs(sensors, _two_logs(), "R/run.toml", {"daq": "d", "basal": "b"})
    assert "log_unsynced" in flags


def test_missing_channel_names_manifest_field_and_log_file():
    sensors = _sensors()
    sensors[2]["channel"] = "Force9"
    with pytest.raises(InputError) as info:
        calibrate_logs(sensors, _two_logs(), "R/run.toml", {"daq": "daq.tdms", "basal": "basal.csv"})
    assert info.value.file == "R/run.toml" and info.value.field == "sensors[2].channel"
    assert "'Force9' is not a channel of daq.tdms" in info.value.message and "'P'" in info.value.message


def test_two_sensors_on_one_channel_both_calibrated():
    sensors = _sensors()
    sensors.append({**sensors[1], "name": "P1b", "unit": "Pa", "gain": 1.0})
    channels, _, _ = calibrate_logs(sensors, _two_logs(), "R/run.toml", {"daq": "d", "basal": "b"})
    p1, p1b = channels["P1"], channels["P1b"]
    assert len(p1b.values) == len(p1.values)
    assert np.allclose(p1b.values * 2000.0, p1.values)


def test_untriggered_local_log_against_utc_log_is_an_input_error_not_a_type_error():
    """A naive (local) start against an aware (UTC) one: without a zone for the naive log the
    run fails naming the field to set; with the zone the offset is the true one."""
    from datetime import timezone

    from pipeline.manifest import LogClock

    logs = _two_logs()
    logs["daq"].start_time = datetime(2026, 3, 14, 10, 0, tzinfo=UTC)
    logs["basal"].start_time = datetime(2026, 3, 14, 11, 0, 0, 250000)  # UTC+1 wall clock
    sensors = [s for s in _sensors() if s["name"] != "T2"]
    with pytest.raises(InputError) as info:
        calibrate_logs(sensors, logs, "R/run.toml", {"daq": "d", "basal": "b.lvm"},
                       {"daq": LogClock(None, "logs[0].time_zone"), "basal": LogClock(None, "logs[1].time_zone")})
    assert info.value.field == "logs[1].time_zone" and "'basal' (b.lvm)" in info.value.message
    clocks = {"daq": LogClock(None, "logs[0].time_zone"), "basal": LogClock(timezone(timedelta(hours=1)), "logs[1].time_zone")}
    _, _, alignment = calibrate_logs(sensors, _two_logs_with_starts(logs), "R/run.toml", {"daq": "d", "basal": "b"}, clocks)
    assert alignment["basal"]["time_zero_s"] == pytest.approx(0.45)


def _two_logs_with_starts(previous):
    logs = _two_logs()
    for name in logs:
        logs[name].start_time = previous[name].start_time
    return logs
