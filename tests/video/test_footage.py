"""The video analysis on footage as real cameras give it (pipeline.synthetic.video.footage_case):
gradual bores, surges with a head deeper than the body, decelerating fronts, slow camera shake
and a dim, low-contrast wet flow, each with exact truth, through real PNG files, the frame
reader, the geometry, the tracks and the measurement rules.

The seeds here (201-207) were never run while the rules and their constants were developed
(development used seeds 1-8); each case draws its own frame size (320-480 px wide), frame rate
(200-400 fps), pose, v, h, shock and runup.
"""
from __future__ import annotations

import numpy as np
import pytest

from pipeline.synthetic import video as sv
from pipeline.video.frames import open_frames
from pipeline.video.geometry import BedGeometry
from pipeline.video.measure import measure
from pipeline.video.track import analyse

cv2 = pytest.importorskip("cv2")

ALL = tuple(sv.FOOTAGE_FEATURES)
CASES = [(201, ("gradual_bore",)), (202, ("surge_head",)), (203, ("decelerating",)), (204, ("shake",)),
         (205, ("low_contrast",)), (206, ALL), (207, ("gradual_bore", "surge_head"))]


def _analyse(tmp_path, case: sv.FootageCase):
    camera = case.camera
    folder = tmp_path / "frames"
    folder.mkdir()
    for k in range(camera.n_frames):
        cv2.imwrite(str(folder / f"frame_{k:05d}.png"), case.renderer.frame_u8(k))
    source = open_frames(folder, file="frames")
    markers = camera.markers()
    geometry = BedGeometry.from_markers(markers, source.shape, file="run.toml")
    tracks = analyse(source, geometry, x_view=(1.80, 2.55), z_top_m=0.30, x_barrier_m=sv.FOOTAGE_BARRIER_X_M,
                     x_station_m=sv.FOOTAGE_STATION_X_M, markers_px=[tuple(m["px"]) for m in markers], file="frames")
    t = sv.frame_times(camera)[tracks.index]
    m = measure(t, tracks.front_x_m, tracks.depth_station_m, tracks.face_height_m,
                x_barrier=sv.FOOTAGE_BARRIER_X_M, cell_m=tracks.cell_m)
    return tracks, m


@pytest.mark.parametrize(("seed", "features"), CASES, ids=["+".join(f) + f"-{s}" for s, f in CASES])
def test_v_h_and_runup_within_the_tolerances(tmp_path, seed, features):
    case = sv.footage_case(seed, features)
    tracks, m = _analyse(tmp_path, case)
    truth = case.truth
    assert m.velocity_m_s == pytest.approx(truth["velocity_m_s"], rel=0.02)
    assert abs(m.depth_m - truth["depth_m"]) <= 0.03 * truth["depth_m"] + tracks.cell_m  # 3 % + one pixel
    assert m.runup_m == pytest.approx(truth["runup_m"], rel=0.05)
    assert "no_shock_detected" not in m.flags and m.shock_arrival_s > truth["impact_s"]
    assert ("camera_shake" in tracks.flags) == ("shake" in features)
    if "shake" in features:  # the scene's shift was measured, to a fraction of a pixel
        du, dv = sv.camera_shift(sv.frame_times(case.camera)[tracks.index], case.camera)
        assert np.abs(tracks.shift_u_px - du).max() < 0.5 and np.abs(tracks.shift_v_px - dv).max() < 0.5
