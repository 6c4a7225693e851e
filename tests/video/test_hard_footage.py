"""The video rules on footage harder than the example's (pipeline.synthetic.conditions), against
the generator's exact truth: gradual bores, surge heads deeper than their bodies, strongly
decelerating fronts; the registration of a shaking camera; single misread frames.

The seeds of the end-to-end tests were kept out of development (developed on seeds 1-7)."""
from dataclasses import replace

import numpy as np
import pytest

from pipeline.ingest.campaign import read_and_calibrate
from pipeline.manifest import load_run_manifest
from pipeline.synthetic import signals as sg
from pipeline.synthetic.campaign import (
    campaign_run_ids,
    plan_campaign,
    video_renderer,
    write_example_campaign,
)
from pipeline.synthetic.conditions import Conditions, draw_conditions
from pipeline.synthetic.video import flow_height, shake_offsets
from pipeline.video.analysis import analyse_run_video
from pipeline.video.geometry import BedGeometry
from pipeline.video.measure import frontal_velocity
from pipeline.video.register import MIN_SHIFT_PX, Stabiliser

HELD_OUT = (101, 104, 107)  # an MJPG, a 16-bit TIFF folder and an MJPG run
SHAKEN = (201, 204, 207)  # two MJPG runs and a PNG folder, shaking by 0.8, 2.1 and 2.4 px
WET = (303, 305, 306)  # the first wet flows of the final check's seeds, every condition at once


def _flow_only(seed: int) -> Conditions:
    """The seed's gradual bore, surge head and deceleration, the example's camera and look."""
    c = draw_conditions(seed)
    return Conditions(shock_rise_s=c.shock_rise_s, surge_exponent=c.surge_exponent,
                      deceleration_m_s2=c.deceleration_m_s2)


@pytest.mark.parametrize("seed", WET)
def test_a_wet_flow_on_a_shaking_camera_with_a_gradual_bore_within_tolerance(tmp_path, seed):
    conditions = draw_conditions(seed)
    assert conditions.appearance == "wet" and conditions.shake_px > 0.5 and conditions.shock_rise_s >= 0.05
    result, expected = _analysed(tmp_path, seed, conditions)
    _within_tolerances(result, expected)


def _analysed(tmp_path, seed: int, conditions: Conditions):
    run = campaign_run_ids()[seed % 12]
    truth = write_example_campaign(tmp_path, seed=seed, runs=[run], conditions=conditions)
    assert truth["conditions"] == conditions.truth()  # recorded with the truth
    manifest = load_run_manifest(tmp_path / run, tmp_path)
    _, channels, _, _ = read_and_calibrate(manifest)
    return analyse_run_video(manifest, channels), truth["runs"][run]


def _within_tolerances(result, expected) -> None:
    m, cell = result.measurements, result.info["cell_m"]
    assert m.velocity_m_s == pytest.approx(expected["velocity_m_s"], rel=0.02)
    assert abs(m.depth_m - expected["depth_m"]) <= 0.03 * expected["depth_m"] + cell  # 3 % + one pixel
    assert m.runup_m == pytest.approx(expected["runup_m"], rel=0.05)


@pytest.mark.parametrize("seed", HELD_OUT)
def test_gradual_bores_deep_heads_and_deceleration_within_tolerance(tmp_path, seed):
    conditions = _flow_only(seed)
    assert conditions.shock_rise_s >= 0.05  # the bore rises over 10 frames or more
    result, expected = _analysed(tmp_path, seed, conditions)
    _within_tolerances(result, expected)
    assert "no_shock_detected" not in result.flags and "camera_shake" not in result.flags


@pytest.mark.parametrize("seed", SHAKEN)
def test_a_shaking_camera_measures_within_tolerance(tmp_path, seed):
    c = draw_conditions(seed)
    result, expected = _analysed(tmp_path, seed, replace(Conditions(), shake_px=c.shake_px, shake_hz=c.shake_hz,
                                                         shake_phase_rad=c.shake_phase_rad))
    _within_tolerances(result, expected)
    assert "camera_shake" in result.flags
    assert np.abs(result.tracks["shift_u_px"]).max() > 0.5  # the shifts are stored as tracks


def _shaky_renderer(seed: int, shake: bool = True):
    c = draw_conditions(seed)
    conditions = replace(Conditions(), shake_px=c.shake_px, shake_hz=c.shake_hz,
                         shake_phase_rad=c.shake_phase_rad) if shake else Conditions()
    plan = plan_campaign(seed, [campaign_run_ids()[0]], conditions)[0]
    camera = plan.video.camera
    geometry = BedGeometry.from_markers(camera.markers(), (camera.height_px, camera.width_px), file="run.toml")
    return video_renderer(plan, seed), camera, geometry


def _previous_material(renderer, k):
    """The previous frame's material heights on the bed, as the tracker gives them."""
    flow, x, t = renderer.flow, np.linspace(1.80, 2.50, 400), renderer.times[max(k - 1, 0)]
    heights = np.where(x <= float(sg.front_position(np.array(t), flow.front)), flow_height(x, t, flow), 0.0)
    return x, heights


def test_a_shaking_camera_is_registered_to_its_first_frame():
    """Before the flow (the whole wall static) and while it passes (only what it cannot have
    reached), every frame's shift is found to half a pixel (0.2 px rms)."""
    renderer, camera, geometry = _shaky_renderer(3)
    assert camera.shake_px > 0.5
    stabiliser = Stabiliser(renderer.frame_u8(0), geometry, (1.80, 2.50), 2.50, list(camera.led_roi_px))
    du, dv = shake_offsets(renderer.times, camera)
    errors = []
    for k in range(camera.n_frames):
        found = stabiliser.shift(renderer.frame_u8(k), *_previous_material(renderer, k))
        if np.hypot(du[k], dv[k]) >= MIN_SHIFT_PX + 0.3:  # then it must have been corrected
            assert found != (0.0, 0.0), k
        if found != (0.0, 0.0):
            errors.append(np.hypot(found[0] - du[k], found[1] - dv[k]))
    assert stabiliser.shaking and len(errors) > 0.5 * camera.n_frames
    assert max(errors) < 0.5 and float(np.sqrt(np.mean(np.square(errors)))) < 0.25  # measured: 0.43, 0.19


def test_a_still_camera_is_left_as_it_is():
    renderer, camera, geometry = _shaky_renderer(3, shake=False)
    stabiliser = Stabiliser(renderer.frame_u8(0), geometry, (1.80, 2.50), 2.50, list(camera.led_roi_px))
    shifts = {stabiliser.shift(renderer.frame_u8(k), *_previous_material(renderer, k))
              for k in range(camera.n_frames)}
    assert shifts == {(0.0, 0.0)} and not stabiliser.shaking


def test_one_misread_frame_neither_ends_the_approach_nor_bends_the_fit():
    """A frame whose 'front' lies at the face (the bed line seen as material) before the flow
    gets there, and one far behind the front, change v by less than its uncertainty."""
    fps, v_true, d, xb, cell = 200.0, 2.0, 2.0, 2.50, 0.0015
    t = np.arange(0, 0.4, 1 / fps)
    t_impact = 0.35
    x = xb + v_true * (t - t_impact) - 0.5 * d * (t - t_impact) ** 2  # decelerating at d
    x = np.round(x / cell) * cell  # a cell's quantisation
    x[t > t_impact] = xb - 0.5 * cell
    clean = frontal_velocity(t, x, xb, cell)
    assert clean[0] == pytest.approx(v_true, rel=0.01)
    bad = x.copy()
    k = int(np.searchsorted(t, 0.25))
    bad[k] = xb - 0.005  # at the face 20 frames early
    bad[k - 6] = x[k - 6] - 0.05  # 5 cm behind the front
    v, u, impact, window, n = frontal_velocity(t, bad, xb, cell)
    assert abs(v - clean[0]) < clean[1] and window[1] > 0.33 and n == clean[4] - 2
