"""Isolated spikes (DAQ glitches) are found, kept out of P_peak and F'_peak and flagged; peaks that
more than one sample sees are physical and kept (signal.py, rule in its docstring)."""
from __future__ import annotations

import numpy as np
import pytest
from reduce.support import build_model_run, model_plan, model_truth, rel

from pipeline.reduce import signal
from pipeline.reduce.reduction import reduce_run

RATE = 5000.0


def test_a_lone_sample_far_from_agreeing_neighbours_is_a_spike_anywhere_in_the_record():
    t = np.arange(400) / RATE
    values = 1e3 * np.sin(2 * np.pi * 20 * t)  # a slow, large signal
    glitched = values.copy()
    where = [0, 57, 59, 200, 399]  # both ends, two spikes two samples apart, one in the middle
    glitched[where] += [5e4, -3e4, 2e4, 1e6, -7e4]
    cleaned, mask = signal.remove_spikes(t, glitched)
    assert np.flatnonzero(mask).tolist() == where
    # replaced by the interpolation of the neighbours: the smooth signal to its curvature inside,
    # to one sample's change at the ends (the neighbour's value)
    assert np.abs(cleaned - values)[1:-1].max() < 1e3 * (2 * np.pi * 20 / RATE) ** 2
    assert np.abs(cleaned - values)[[0, -1]].max() < 1e3 * 2 * np.pi * 20 / RATE


def test_peaks_seen_by_more_than_one_sample_are_kept():
    t = np.arange(-200, 400) / RATE
    rng = np.random.default_rng(5)
    noise = rng.normal(0.0, 10.0, t.size)
    # a sharp physical peak: a Gaussian one sample wide (sigma), 1000 noise sigmas high
    sharp = 1e4 * np.exp(-0.5 * (np.arange(t.size) - 300.0) ** 2)
    rec = signal.condition(t, sharp + noise, RATE)
    assert rec.spike_samples == 0 and rec.raw.max() == pytest.approx(1e4, abs=50)
    # a glitch two samples long is seen by two samples: the rule keeps it, whatever its height
    two = noise.copy()
    two[[350, 351]] = 1e6
    assert signal.condition(t, two, RATE).spike_samples == 0
    # the same glitch one sample long is a spike
    one = noise.copy()
    one[350] = 1e6
    rec = signal.condition(t, one, RATE)
    assert rec.spike_samples == 1 and rec.spike_mask[350] and abs(rec.raw[350]) < 50


def test_white_noise_and_a_quantised_noise_free_log_have_no_spikes():
    rng = np.random.default_rng(8)
    t = np.arange(200_000) / RATE
    assert not signal.isolated_spikes(rng.normal(0.0, 1.0, t.size)).any()
    # a noise-free log stored to 0.1 Pa: a blip of its last digit is the record's resolution
    smooth = np.round(500.0 * np.sin(2 * np.pi * 3 * t[:5000]), 1)
    smooth[1234] += 0.1
    assert not signal.isolated_spikes(smooth).any()


def _spiked(values_by_sensor: dict[str, list[tuple[float, float]]]):
    """An ``edit`` for build_model_run adding single-sample spikes: sensor -> [(t, add Pa)]."""
    def edit(name, t, values):
        values = values.copy()
        for when, add in values_by_sensor.get(name, []):
            values[int(np.argmin(np.abs(t - when)))] += add
        return values
    return edit


@pytest.mark.parametrize("noise_pa", [0.0, 150.0])
def test_a_glitch_late_in_the_lowest_sensor_leaves_p_peak_and_f_peak_as_without_it(noise_pa):
    """A 1e6 kPa glitch (the size of a logger's full-scale error code) 1.5 s after impact in the
    lowest barrier sensor: P_peak, F'_peak, the static load and alpha1 come out exactly as from
    the clean record (without the rule P_peak was 4e8 Pa and alpha1 5.6e4). More glitches, before
    the trigger, inside the frontal window and on a sensor above, change them only by the
    interpolation of the replaced samples (< 0.1 %)."""
    plan = model_plan("I20-C04-b30")
    truth = model_truth(plan)
    t_a = plan.front.arrival_time_s
    noise = {}

    def with_noise(name, t, values):
        if noise_pa:
            rng = np.random.default_rng([21, *name.encode()])
            values = values + noise.setdefault(name, rng.normal(0.0, noise_pa, values.size))
        return values

    def run(spikes):
        glitch = _spiked(spikes)
        return reduce_run(build_model_run(plan, edit=lambda n, t, v: glitch(n, t, with_noise(n, t, v))))

    names = ("p_peak_pa", "p_peak_raw_pa", "f_peak_n_per_m", "static_f_n_per_m", "alpha1", "alpha2")
    clean = run({})
    assert "spikes_removed" not in clean.flags and clean.details["spikes_removed"] == {}
    assert abs(rel(clean.values["p_peak_pa"], truth["p_peak_pa"])) < (1e-3 if not noise_pa else 0.02)
    late = run({"P1": [(t_a + 1.5, 1e9)]})
    assert late.details["spikes_removed"] == {"P1": 1}
    assert set(late.flags) == set(clean.flags) | {"spikes_removed"}
    for name in names:
        assert late.values[name] == pytest.approx(clean.values[name], rel=1e-12), name
    many = run({"P1": [(t_a + 1.5, 1e9), (-0.3, 4e5), (t_a + 0.012, -6e4)], "P3": [(t_a + 0.6, 2e5)]})
    assert many.details["spikes_removed"] == {"P1": 3, "P3": 1}
    for name in names:
        assert many.values[name] == pytest.approx(clean.values[name], rel=1e-3), name


def test_the_noise_estimate_is_not_inflated_by_a_glitch_the_spike_rule_keeps():
    """Three samples of 40 sigma before the trigger (seen by more than one sample: not a spike)
    move the robust noise estimate by a few per cent; a plain standard deviation would triple."""
    rng = np.random.default_rng(5)
    t = np.arange(-0.5, 0.5, 1e-3)
    values = rng.normal(0.0, 2.0, t.size)
    clean = signal.noise_std(values, t < 0)
    assert clean == pytest.approx(2.0, rel=0.1)
    values[100:103] += 80.0
    assert signal.noise_std(values, t < 0) == pytest.approx(clean, rel=0.05)
    assert np.std(values[t < 0]) > 3 * clean
