"""Video measurements and clock sync on tracks with a known answer."""
import numpy as np
import pytest

from pipeline.video.measure import FIT_FAR_M, measure
from pipeline.video.sync import video_clock

X_B, CELL = 2.5, 1.5e-3


def _tracks(fps=200.0, v=2.2, d=0.8, t_a=1.0, h=0.035, h1=0.07, runup=0.16, quantise=True):
    """Front decelerating at d onto the face at t_a with speed v; a surge of depth h at the
    station, lifted to h1 by the shock at t_a + 0.12 s; face height rising to the runup."""
    t = np.arange(0.0, 2.0, 1.0 / fps)
    x = X_B - v * (t_a - t) - 0.5 * d * (t_a - t) ** 2  # x(t_a) = x_b, dx/dt(t_a) = v
    x = np.where((t <= t_a) & (x > 1.8), np.minimum(x, X_B), np.nan)
    x[t > t_a] = X_B
    t_pass = t_a - 0.09
    surge = np.where(t > t_pass, h * np.clip((t - t_pass) / 0.05, 0, 1) * np.exp(-np.clip(t - t_pass - 0.05, 0, None)), 0.0)
    shock = np.clip((t - (t_a + 0.12)) / 0.03, 0, 1)
    depth = surge + (h1 - surge) * shock
    face = np.where(t > t_a, runup * np.sin(np.clip((t - t_a) / 0.3, 0, 1) * np.pi / 2), 0.0)
    if quantise:  # heights and positions come in cells
        depth, face = np.round(depth / CELL) * CELL, np.round(face / CELL) * CELL
        x = np.round(x / CELL) * CELL
    return t, x, depth, face


def test_quadratic_front_fit_gives_velocity_at_impact():
    t, x, depth, face = _tracks(quantise=False)
    m = measure(t, x, depth, face, x_barrier=X_B, cell_m=CELL)
    assert m.velocity_m_s == pytest.approx(2.2, rel=1e-9)
    assert m.impact_time_s == pytest.approx(1.0, abs=1e-9)
    assert m.fit_frames >= 30 and m.fit_window_s[1] < 1.0
    # a straight line over the same 0.4 m window would give the window's mean speed instead
    assert FIT_FAR_M == 0.40


def test_quantised_tracks_within_their_uncertainty():
    t, x, depth, face = _tracks()
    m = measure(t, x, depth, face, x_barrier=X_B, cell_m=CELL)
    assert abs(m.velocity_m_s - 2.2) < 3 * m.velocity_u and m.velocity_u < 0.02 * 2.2
    assert m.depth_m == pytest.approx(0.035, abs=CELL) and m.depth_u > 0
    assert m.shock_arrival_s == pytest.approx(1.12, abs=0.03)
    assert m.shock_depth_m == pytest.approx(0.07, abs=CELL)
    assert m.runup_m == pytest.approx(0.16, abs=CELL)
    assert m.flags == []


def test_no_shock_and_no_front_are_flagged():
    t, x, depth, face = _tracks(h1=0.0)
    # no front track: the impact is when material first shows at the face; no shock after it
    m = measure(t, np.full_like(x, np.nan), np.minimum(depth, 0.035), face, x_barrier=X_B, cell_m=CELL)
    assert {"no_velocity", "no_shock_detected"} <= set(m.flags)
    assert np.isnan(m.velocity_m_s) and m.depth_m == pytest.approx(0.035, abs=CELL)
    # with a front track but no face data at all, the shock cannot be told from the surge
    m = measure(t, np.full_like(x, np.nan), depth, np.zeros_like(face), x_barrier=X_B, cell_m=CELL)
    assert "no_impact" in m.flags and "no_shock_detected" in m.flags


def _led(t_centre, exposure, t_on, t_off):
    """Mean LED grey level over each frame's exposure (centred on its time): partly lit frames
    straddle an edge."""
    lo, hi = t_centre - exposure / 2, t_centre + exposure / 2
    lit = np.clip(np.minimum(hi, t_off) - np.maximum(lo, t_on), 0, None) / exposure
    return 20.0 + 180.0 * lit + np.random.default_rng(0).normal(0, 1, t_centre.size)


@pytest.mark.parametrize("drift", [3000e-6, 50e-6, -3000e-6])
def test_two_led_edges_correct_offset_and_drift(drift):
    """A camera whose clock runs off by `drift` (a mis-set rate: thousands of ppm; crystal
    tolerance: tens) and starts 0.1 s before the trigger."""
    fps = 200.0
    k = np.arange(600)
    t_daq = -0.1 + k / (fps * (1 + drift))
    trigger_t = np.arange(-0.5, 3.0, 1e-3)
    trigger_v = np.where((trigger_t >= 0) & (trigger_t < 2.0), 5.0, 0.0)
    clock = video_clock(_led(t_daq, 1.0 / fps, 0.0, 2.0), k / fps, trigger_t, trigger_v)
    assert clock.events == 2 and clock.flags == []
    # interpolating between frames that bracket a partly lit one is good to a fraction of a frame
    assert np.max(np.abs(clock.to_daq(k / fps) - t_daq)) < 0.25 / fps
    if abs(drift) > 1e-3:  # resolved by 2 edges 2 s apart
        assert clock.scale == pytest.approx(1 / (1 + drift), abs=3e-4)  # ~0.1 frame per edge over 2 s
    else:
        assert clock.scale == 1.0
    # a short exposure lights no frame partly: the edges are then good to a frame
    clock = video_clock(_led(t_daq, 0.1 / fps, 0.0, 2.0), k / fps, trigger_t, trigger_v)
    assert np.max(np.abs(clock.to_daq(k / fps) - t_daq)) < 1.0 / fps


def test_without_led_the_clock_is_unsynced():
    k = np.arange(100)
    clock = video_clock(None, k / 200.0, None, None)
    assert clock.flags == ["clock_unsynced"] and clock.to_daq(1.0) == 1.0
