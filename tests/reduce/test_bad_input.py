"""Bad and partial inputs: each run computes what its data allow, says what
it could not, and a run that cannot be reduced fails alone with a message naming the field."""
from __future__ import annotations

import json
import math

import h5py
import numpy as np
import pandas as pd
import pytest
from reduce.support import build_model_run, model_plan, model_truth, rel, run_cli

from pipeline.reduce.reduction import reduce_run
from pipeline.store import read_reduced


def table(out) -> pd.DataFrame:
    return pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""]).set_index("run_id")


def flags(row) -> set[str]:
    return set(str(row["flags"]).split(";")) - {""}


def test_model_run_reduces_exactly():
    """The in-memory model run (5000 Hz, noise-free) against its truth: the reference case."""
    plan = model_plan("I20-C04-b30")
    truth = model_truth(plan)
    values = reduce_run(build_model_run(plan)).values
    for name in ("p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "froude", "static_f_n_per_m"):
        assert abs(rel(values[name], truth[name])) < 1e-3, name


def test_no_barrier_sensor_leaves_alphas_empty_with_a_flag(model_out, capsys):
    plan = model_plan("I20-C04-chk")
    out = model_out(build_model_run(plan, sensors=("N1", "U1")), build_model_run(model_plan("I25-C06-chk")))
    assert run_cli(["reduce", str(out)]) == 0  # not an error for the campaign
    row = table(out).loc["I20-C04-chk"]
    assert "no_barrier_sensor" in flags(row)
    for name in ("p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "alpha1_u", "alpha2_u"):
        assert math.isnan(row[name]), name
    assert row["froude"] == pytest.approx(model_truth(plan)["froude"])  # v, h, rho still known
    assert math.isfinite(row["pore_pressure_ratio"])
    assert math.isfinite(table(out).loc["I25-C06-chk", "alpha2"])


def test_single_barrier_sensor_gives_p_peak_and_flags_f_peak(model_out):
    plan = model_plan("I20-C04-b12")
    truth = model_truth(plan)
    out = model_out(build_model_run(plan, sensors=("P1",)))
    assert run_cli(["reduce", str(out)]) == 0
    row = table(out).loc[plan.run_id]
    assert abs(rel(row["p_peak_pa"], truth["p_peak_pa"])) < 1e-3
    assert abs(rel(row["alpha1"], truth["alpha1"])) < 1e-3
    assert "profile_single_sensor" in flags(row)
    assert math.isnan(row["f_peak_n_per_m"]) and math.isnan(row["alpha2"])  # no face height: no F'


def test_single_barrier_sensor_with_the_face_height_uses_it():
    """One sensor + the video's face height: a linear profile vanishing at eta(t), which is the
    example's profile: F'_peak within 1 %, still flagged."""
    plan = model_plan("I20-C04-b12")
    truth = model_truth(plan)
    reduced = reduce_run(build_model_run(plan, sensors=("P1",), face_track=True))
    assert "profile_single_sensor" in reduced.flags
    assert abs(rel(reduced.values["f_peak_n_per_m"], truth["f_peak_n_per_m"])) < 0.01
    assert reduced.details["f_peak_profile_rule"] == "single_video_face_height"


@pytest.mark.parametrize(("field", "value"), [("depth_m", 0.0), ("velocity_m_s", 0.0), ("depth_m", -0.01)])
def test_zero_velocity_or_depth_is_an_error_for_that_run_only(model_out, capsys, field, value):
    bad, good = model_plan("I20-C04-chk"), model_plan("I25-C06-chk")
    out = model_out(build_model_run(bad, reduce={field: value}), build_model_run(good))
    assert run_cli(["reduce", str(out)]) == 1
    err = capsys.readouterr().err
    assert f"FAILED {bad.run_id}: {bad.run_id}/run.toml: reduce.{field}:" in err and "must be > 0" in err
    results = table(out)
    assert "not_reduced" in flags(results.loc[bad.run_id]) and "reduce_failed" in flags(results.loc[bad.run_id])
    assert math.isfinite(results.loc[good.run_id, "alpha2"])


def test_a_failing_run_keeps_its_earlier_reduced(model_out, capsys):
    plan = model_plan("I20-C04-b20")
    out = model_out(build_model_run(plan))
    path = out / "runs" / f"{plan.run_id}.h5"
    assert run_cli(["reduce", str(out)]) == 0
    before = read_reduced(path)
    with h5py.File(path, "a") as h5:  # the depth override becomes 0 (hand-edited run file)
        manifest = json.loads(h5.attrs["manifest_json"])
        manifest["reduce"]["depth_m"] = 0.0
        h5.attrs["manifest_json"] = json.dumps(manifest)
    assert run_cli(["reduce", str(out)]) == 1
    after = read_reduced(path)
    assert after["alpha2"] == before["alpha2"] and after["reduce_fingerprint"] == before["reduce_fingerprint"]
    row = table(out).loc[plan.run_id]
    assert {"reduce_failed", "reduced_stale"} <= flags(row)  # the earlier values, marked
    assert row["alpha2"] == pytest.approx(before["alpha2"])


def test_video_depth_zero_is_an_error_naming_the_video_field():
    plan = model_plan("I20-C04-chk")
    run = build_model_run(plan, overrides=False)
    run.attrs["video"] = {"measurements": {"velocity_m_s": 2.0, "velocity_u": 0.01, "depth_m": 0.0, "depth_u": 0.001}}
    from pipeline.errors import InputError

    with pytest.raises(InputError, match=r"video\.measurements\.depth_m.*must be > 0"):
        reduce_run(run)


def test_no_video_and_no_override_leaves_v_h_empty():
    plan = model_plan("I20-C04-chk")
    reduced = reduce_run(build_model_run(plan, overrides=False))
    values = reduced.values
    assert "no_video" in reduced.flags and "no_velocity" not in reduced.flags
    for name in ("velocity_m_s", "depth_m", "froude", "alpha1", "alpha2", "runup_ratio"):
        assert math.isnan(values[name]), name
    assert abs(rel(values["p_peak_pa"], model_truth(plan)["p_peak_pa"])) < 1e-3


def test_nan_samples_are_filled_counted_and_flagged():
    plan = model_plan("I25-C06-b36")
    truth = model_truth(plan)
    rng = np.random.default_rng(3)

    def drop_samples(name, t, values):
        values = values.copy()
        if name in ("P2", "P3", "N1"):
            values[rng.choice(len(values), 40, replace=False)] = np.nan  # scattered dropouts
            values[len(values) // 3: len(values) // 3 + 5] = np.nan  # and a short gap
        return values

    reduced = reduce_run(build_model_run(plan, edit=drop_samples))
    assert "nan_samples" in reduced.flags
    assert reduced.details["nan_samples"] == {"P2": 45, "P3": 45, "N1": 45}
    assert abs(rel(reduced.values["f_peak_n_per_m"], truth["f_peak_n_per_m"])) < 0.01
    assert abs(rel(reduced.values["p_peak_pa"], truth["p_peak_pa"])) < 1e-3
    assert math.isfinite(reduced.values["pore_pressure_ratio"])


def test_an_all_nan_sensor_is_left_out():
    plan = model_plan("I25-C06-b36")

    def kill_p4(name, t, values):
        return np.full_like(values, np.nan) if name == "P4" else values

    reduced = reduce_run(build_model_run(plan, edit=kill_p4))
    assert "sensor_unusable" in reduced.flags
    assert set(reduced.details["barrier_sensors"]) == {"P1", "P2", "P3"}
    assert math.isfinite(reduced.values["f_peak_n_per_m"])


def test_saturated_lowest_sensor_is_flagged():
    plan = model_plan("I20-C04-chk")
    truth = model_truth(plan)

    def clip(name, t, values):
        return np.minimum(values, 0.8 * truth["p_peak_pa"]) if name == "P1" else values

    reduced = reduce_run(build_model_run(plan, edit=clip))
    assert "sensor_saturated" in reduced.flags


def test_a_later_higher_maximum_is_no_clear_frontal_peak():
    plan = model_plan("I20-C04-chk")
    truth = model_truth(plan)

    def late_surge(name, t, values):
        if name != "P1":
            return values
        return values + 1.5 * truth["p_peak_pa"] * np.exp(-((t - truth["arrival_time_s"] - 0.5) / 0.05) ** 2)

    reduced = reduce_run(build_model_run(plan, edit=late_surge))
    assert "no_clear_frontal_peak" in reduced.flags
    assert abs(rel(reduced.values["p_peak_pa"], truth["p_peak_pa"])) < 1e-3  # still the frontal one


def test_irregular_sampling_is_not_filtered_but_reduced(model_out):
    plan = model_plan("I20-C04-chk")
    run = build_model_run(plan)
    channel = run.channels["P2"]
    channel.time_s, channel.dt_s = channel.t.copy(), None  # explicit time stamps
    reduced = reduce_run(run)
    assert "irregular_sampling" in reduced.flags
    assert math.isnan(reduced.details["barrier_sensors"]["P2"]["cutoff_hz"])
    assert abs(rel(reduced.values["f_peak_n_per_m"], model_truth(plan)["f_peak_n_per_m"])) < 1e-3


def test_cutoff_at_or_above_nyquist_is_an_error_naming_the_field(model_out, capsys):
    plan = model_plan("I20-C04-chk")
    out = model_out(build_model_run(plan, reduce={"lowpass_hz": 2500.0}))
    assert run_cli(["reduce", str(out)]) == 1
    assert "reduce.lowpass_hz: 2500 Hz is not below the Nyquist frequency 2500 Hz" in capsys.readouterr().err


def test_lowpass_override_is_used_and_recorded():
    plan = model_plan("I20-C04-chk")
    reduced = reduce_run(build_model_run(plan, reduce={"lowpass_hz": 600.0}))
    assert reduced.values["lowpass_hz"] == 600.0 and reduced.options["lowpass_hz"] == 600.0
    assert abs(rel(reduced.values["p_peak_pa"], model_truth(plan)["p_peak_pa"])) < 0.005
