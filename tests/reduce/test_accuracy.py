"""Accuracy of the reduction against the example campaign's truth (README, Reduction).

v and h: the video's own measurement errors on the example (noise-free sensors) are up to
~1.6 % in v and ~4.6 % in h, beyond the 1 % the issue asks of alpha1, alpha2 and Fr. So the
1 % and 5 % criteria are tested on the sensor side (P_peak, F'_peak, the static load) against
truth, and on the coefficients with the true v and h given as ``[reduce]`` overrides (then the
coefficients' uncertainties hold the sensor side only). The video path is tested end to end on
two runs with the looser bounds its measurements allow (``test_video_runs``).
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from reduce.support import VIDEO_RUNS, rel

from pipeline.reduce.results import CONTRACT_COLUMNS, RESULTS_COLUMNS, U_COLUMNS
from pipeline.store import read_reduced
from pipeline.synthetic import signals as sg

SENSOR_SIDE = ("p_peak_pa", "f_peak_n_per_m")
COEFFICIENTS = ("alpha1", "alpha2", "froude")


def results(out) -> pd.DataFrame:
    return pd.read_csv(out / "results.csv", keep_default_na=True).set_index("run_id")


def test_noise_free_within_one_percent(noise_free_campaign):
    out, truth = noise_free_campaign
    table = results(out)
    assert sorted(table.index) == sorted(truth["runs"])
    for run_id, t in truth["runs"].items():
        row = table.loc[run_id]
        for name in SENSOR_SIDE + COEFFICIENTS:
            assert abs(rel(row[name], t[name])) < 0.01, (run_id, name, row[name], t[name])
        # the sensor side is in fact far better than 1 %: the profile rule is exact for the
        # example's linear profile, the filter costs < 0.1 % of the frontal peak
        assert abs(rel(row["p_peak_pa"], t["p_peak_pa"])) < 1e-3
        assert abs(rel(row["f_peak_n_per_m"], t["f_peak_n_per_m"])) < 1e-3
        assert abs(rel(row["static_f_n_per_m"], t["static_f_n_per_m"])) < 0.01
        assert row["density_kg_m3"] == pytest.approx(t["density_kg_m3"])
        assert row["B"] == pytest.approx(t["B"]) and row["b_over_dmax"] == pytest.approx(t["b_over_dmax"])
        assert row["velocity_source"] == "override" and row["depth_source"] == "override"
        # the arrival at the lowest sensor follows the front's arrival by the time the face
        # takes to cover the sensor (a few ms)
        assert 0.0 <= row["arrival_time_s"] - t["arrival_time_s"] < 0.005
        assert row["barrier_type"] == t["barrier_type"]
        assert row["flags"] == "no_video"


def test_noise_free_pore_pressure_ratio(noise_free_campaign):
    out, truth = noise_free_campaign
    table = results(out)
    for run_id, t in truth["runs"].items():
        row = table.loc[run_id]
        ratio = sg.PorePressureRatio(
            front=t["pore_pressure_ratio"]["front"], body=t["pore_pressure_ratio"]["body"],
            hydrostatic=t["pore_pressure_ratio"]["hydrostatic"],
            front_passage_s=t["depth_history"]["front_passage_s"],
            rise_time_s=t["pore_pressure_ratio"]["rise_time_s"],
            dissipation_start_s=t["pore_pressure_ratio"]["dissipation_start_s"],
            dissipation_time_s=t["pore_pressure_ratio"]["dissipation_time_s"])
        expected = float(sg.pore_pressure_ratio(np.array([row["pore_pressure_ratio_time_s"]]), ratio)[0])
        assert row["pore_pressure_ratio"] == pytest.approx(expected, rel=0.01), run_id


def test_results_csv_has_exactly_the_contract_columns(noise_free_campaign):
    out, _ = noise_free_campaign
    header = (out / "results.csv").read_text().splitlines()[0].split(",")
    assert header[: len(CONTRACT_COLUMNS)] == [
        "run_id", "barrier_type", "inclination_deg", "solid_fraction", "B", "b_over_dmax",
        "density_kg_m3", "velocity_m_s", "depth_m", "froude", "p_peak_pa", "f_peak_n_per_m",
        "alpha1", "alpha2", "runup_m", "runup_ratio"]
    assert header[len(CONTRACT_COLUMNS): len(CONTRACT_COLUMNS) + len(U_COLUMNS)] == [
        "density_kg_m3_u", "velocity_m_s_u", "depth_m_u", "froude_u", "p_peak_pa_u", "f_peak_n_per_m_u",
        "alpha1_u", "alpha2_u", "runup_m_u", "runup_ratio_u"]
    assert header[len(CONTRACT_COLUMNS) + len(U_COLUMNS)] == "flags"
    assert header == list(RESULTS_COLUMNS)
    parquet = pd.read_parquet(out / "results.parquet")
    assert list(parquet.columns) == list(RESULTS_COLUMNS)
    csv = pd.read_csv(out / "results.csv", keep_default_na=False, na_values=[""])
    assert np.allclose(parquet["alpha2"], csv["alpha2"], equal_nan=True)


def test_reduced_group_holds_values_options_and_series(noise_free_campaign):
    out, truth = noise_free_campaign
    run_id = next(iter(truth["runs"]))
    reduced = read_reduced(out / "runs" / f"{run_id}.h5")
    assert reduced["format"] == "flume-reduced/1"
    assert reduced["lowpass_hz"] in (800.0, 1000.0)  # min(rate/5, 1000 Hz) of a 4000/5000 Hz log
    assert reduced["options"]["frontal_window_s"] == 0.02
    assert set(reduced["rules"]) >= {"filter", "profile", "static", "uncertainty"}
    import h5py

    with h5py.File(out / "runs" / f"{run_id}.h5", "r") as h5:
        group = h5["reduced"]
        force = group["force_per_width_n_per_m"][()]
        assert group["time_s"].shape == force.shape == group["lowest_sensor_filtered_pa"].shape
        assert np.nanmax(force) == pytest.approx(reduced["f_peak_n_per_m"], rel=1e-3)
        assert "U1" in group["pore_pressure_ratio"]


@pytest.mark.slow
def test_noisy_campaigns_within_five_percent_and_two_and_a_half_u(noisy_campaigns):
    """Three seeds x 12 runs with the example's sensor noise: >= 95 % of runs within 5 % and
    within 2.5 standard uncertainties, for each of P_peak, F'_peak, alpha1, alpha2 and Fr."""
    checked = {name: [] for name in SENSOR_SIDE + COEFFICIENTS + ("static_f_n_per_m",)}
    for out, truth in noisy_campaigns:
        table = results(out)
        for run_id, t in truth["runs"].items():
            row = table.loc[run_id]
            for name in checked:
                error = row[name] - t[name]
                u = row[f"{name}_u"]
                # (Fr from exact overrides has u = 0 and only rounding error)
                checked[name].append((abs(error) <= 0.05 * t[name], abs(error) <= 2.5 * u + 1e-9 * abs(t[name])))
    for name, outcomes in checked.items():
        within_5 = np.mean([a for a, _ in outcomes])
        within_u = np.mean([b for _, b in outcomes])
        assert within_5 >= 0.95 and within_u >= 0.95, (name, within_5, within_u)
    # the sensor side stays well inside 5 % (the noise is ~0.2 % of the peaks)
    for out, truth in noisy_campaigns:
        table = results(out)
        errors = [abs(rel(table.loc[r, "f_peak_n_per_m"], t["f_peak_n_per_m"])) for r, t in truth["runs"].items()]
        assert max(errors) < 0.02


@pytest.mark.slow
def test_noisy_video_runs_within_five_percent_and_two_and_a_half_u(noisy_video_campaign):
    """With v and h from the video and sensor noise: alpha1, alpha2 within 5 % and 2.5 u on every
    run of this small set (tests/benchmarks/bench_reduce.py --video runs all 12 runs per seed)."""
    out, truth = noisy_video_campaign
    table = results(out)
    for run_id, t in truth["runs"].items():
        row = table.loc[run_id]
        assert row["velocity_source"] == "video"
        for name in ("alpha1", "alpha2", "p_peak_pa", "f_peak_n_per_m"):
            error = row[name] - t[name]
            assert abs(error) <= 0.05 * t[name] and abs(error) <= 2.5 * row[f"{name}_u"], (run_id, name)


def test_video_runs(video_campaign):
    """v, h and runup from the video (noise-free sensors, the example's video noise)."""
    out, truth = video_campaign
    table = results(out)
    for run_id in VIDEO_RUNS:
        row, t = table.loc[run_id], truth["runs"][run_id]
        assert row["velocity_source"] == "video" and row["depth_source"] == "video"
        assert abs(rel(row["p_peak_pa"], t["p_peak_pa"])) < 0.01
        assert abs(rel(row["f_peak_n_per_m"], t["f_peak_n_per_m"])) < 0.01
        # the video's measurements, with the errors it has on these runs (module docstring)
        assert abs(rel(row["velocity_m_s"], t["velocity_m_s"])) < 0.02
        assert abs(rel(row["depth_m"], t["depth_m"])) < 0.05
        assert abs(rel(row["runup_m"], t["runup_m"])) < 0.03
        assert abs(rel(row["runup_ratio"], t["runup_ratio"])) < 0.06
        assert abs(rel(row["alpha1"], t["alpha1"])) < 0.04
        assert abs(rel(row["alpha2"], t["alpha2"])) < 0.08
        assert abs(rel(row["froude"], t["froude"])) < 0.03
        # the coefficients are the definitions applied to the row's own values
        assert row["alpha1"] == pytest.approx(row["p_peak_pa"] / (row["density_kg_m3"] * row["velocity_m_s"] ** 2))
        assert row["alpha2"] == pytest.approx(
            row["f_peak_n_per_m"] / (row["density_kg_m3"] * row["velocity_m_s"] ** 2 * row["depth_m"]))
        assert row["runup_ratio"] == pytest.approx(row["runup_m"] / row["depth_m"])
        assert row["shock_depth_ratio"] == pytest.approx(row["shock_depth_m"] / row["depth_m"])
        # uncertainties now include the video's: alpha1's at least twice v's relative one
        assert row["alpha1_u"] / row["alpha1"] >= 2 * row["velocity_m_s_u"] / row["velocity_m_s"]
        for name in ("alpha1", "alpha2", "froude", "runup_ratio", "velocity_m_s", "depth_m"):
            assert math.isfinite(row[f"{name}_u"]) and row[f"{name}_u"] > 0
