"""The synthetic side-view video (pipeline.synthetic.video) and its place in the example campaign:
the flow field's identities with the 1-D truths, the camera geometry and timing, rendered frames
against the free surface, the LED, the written files, their [video] tables and truth.json."""
import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np
import pytest

from pipeline.synthetic import DEFAULT_SEED, plan_campaign, write_example_campaign
from pipeline.synthetic import signals as sg
from pipeline.synthetic import video as sv
from pipeline.synthetic.campaign import VIDEO_SOURCES, video_renderer, video_truth

cv2 = pytest.importorskip("cv2")

#: an MJPG run, the PNG run and the TIFF run
RUNS = ["I20-C04-chk", "I20-C04-b30", "I25-C06-b20"]


@pytest.fixture(scope="module")
def plans():
    return {plan.run_id: plan for plan in plan_campaign()}


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    root = tmp_path_factory.mktemp("video") / "campaign"
    return root, write_example_campaign(root, runs=RUNS)


def _hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _decode(path: Path):
    """The frames of a video file as cv2.VideoCapture decodes them (BGR, three equal channels)."""
    cap = cv2.VideoCapture(str(path))
    try:
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            yield frame
    finally:
        cap.release()


@pytest.fixture(scope="module")
def decoded(written):
    """Per run, read back once: frame count, shape and dtype of the frames, and the mean of the
    LED region in every frame (8-bit scale)."""
    root, truth = written
    out = {}
    for run_id in RUNS:
        entry = truth["runs"][run_id]["video"]
        lu, lv, lw, lh = entry["led_roi_px"]
        path = root / run_id / entry["file"]
        if entry["source_type"] == "avi":
            frames = _decode(path)
        else:
            frames = (cv2.imread(str(f), cv2.IMREAD_UNCHANGED) for f in sorted(path.iterdir()))
        scale = 256.0 if entry["bit_depth"] == 16 else 1.0
        shapes, dtypes, led = set(), set(), []
        for frame in frames:
            shapes.add(frame.shape)
            dtypes.add(frame.dtype)
            led.append(frame[lv:lv + lh, lu:lu + lw].mean() / scale)
        out[run_id] = {"shapes": shapes, "dtypes": dtypes, "led": np.array(led)}
    return out


def _pixel_bed_coordinates(homography: list, width: int, height: int) -> tuple[np.ndarray, np.ndarray]:
    v, u = np.mgrid[0:height, 0:width].astype(float)
    return sv.apply_homography(np.linalg.inv(np.array(homography)), u, v)


# --------------------------------------------------------------------------------------------
# Flow field
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize("run_id", ["I20-C04-chk", "I20-C04-b36", "I25-C06-b12", "I25-C06-b50"])
def test_flow_field_holds_the_station_face_and_front_truths(plans, run_id):
    plan = plans[run_id]
    flow, t_a = plan.video.flow, plan.front.arrival_time_s
    t = np.linspace(-0.2, t_a + 2.5, 100001)
    # the depth station and the barrier face: the 1-D truths, exactly
    assert np.abs(sv.flow_height(2.30, t, flow) - sg.approach_depth(t, plan.depth)).max() <= 1e-12
    assert np.abs(sv.flow_height(2.50, t, flow) - sg.face_height(t, plan.face)).max() <= 1e-12
    assert float(sv.shock_times(2.30, flow)) == plan.depth.shock_arrival_s
    # the front: nothing downstream of x_f, material just behind it (a blunt nose)
    x = np.linspace(0.0, 2.6, 2601)[:, None]
    tt = np.linspace(0.0, t_a + 1.0, 400)[None, :]
    eta = sv.flow_height(x, tt, flow)
    x_f = sg.front_position(tt, plan.front)
    assert eta.min() >= 0.0 and eta.max() == pytest.approx(plan.face.runup_m, rel=1e-6)
    assert np.all(eta[x > x_f + 1e-9] == 0.0)
    running = (tt > 0.05) & (tt < t_a)
    nose = sv.flow_height(x_f - 0.002, tt, flow)[running]
    assert np.all(nose > 0.3 * plan.depth_m)  # 2 mm behind the tip already about half the depth
    # upstream of the face blend the field is the surge and the shock alone
    upstream = x[:, 0] <= 2.50 - flow.face_blend_m
    assert np.array_equal(eta[upstream], sv.approach_height(x, tt, flow)[upstream])


def test_the_reflected_shock_runs_upstream_at_the_shock_speed_to_the_plateau(plans):
    plan = plans["I20-C04-b12"]
    flow = plan.video.flow
    x = np.array([2.0, 2.2, 2.3, 2.4])
    t_sh = sv.shock_times(x, flow)
    assert np.allclose(np.diff(t_sh) / np.diff(x), -1.0 / plan.extra["shock_speed_m_s"], rtol=1e-12)
    after = t_sh + 2.0 * plan.depth.shock_rise_s
    early = after < plan.depth.drain_start_s  # where the shock passes before the deposit drains
    assert early[1:].all() and not early[0]  # the slow shock reaches x = 2.0 m only while draining
    behind = sv.flow_height(x, after, flow)
    assert np.allclose(behind[early], plan.depth.shock_depth_m, rtol=1e-12)  # the plateau h1
    assert behind[0] < plan.depth.shock_depth_m
    # the material stops behind the shock; its displacement is the time integral of its speed
    t = np.linspace(0.0, t_sh[0] + 0.2, 20001)
    disp = sv.material_displacement(x[0], t, flow)
    speed = sv.material_speed(x[0], t, flow)
    assert np.allclose(np.gradient(disp, t), speed, atol=2e-3 * plan.velocity_m_s)
    assert speed[t > t_sh[0] + plan.depth.shock_rise_s].max() == 0.0
    running = t < plan.front.arrival_time_s  # before impact the plug moves with the front
    assert np.allclose(speed[running], sg.front_velocity(t[running], plan.front), rtol=1e-12)


def test_track_truth_is_the_1d_truth(plans):
    plan = plans["I20-C04-chk"]
    t = np.linspace(0.0, 2.0, 101)
    tracks = sv.track_truth(plan.video.flow, t)
    assert np.array_equal(tracks["front_x_m"], sg.front_position(t, plan.front))
    assert np.array_equal(tracks["depth_at_station_m"], sg.approach_depth(t, plan.depth))
    assert np.array_equal(tracks["face_height_m"], sg.face_height(t, plan.face))


# --------------------------------------------------------------------------------------------
# Camera geometry and timing
# --------------------------------------------------------------------------------------------


def test_markers_round_trip_through_the_homography(plans):
    for plan in plans.values():
        camera = plan.video.camera
        markers = camera.markers()
        assert len(markers) >= 4
        px = np.array([m["px"] for m in markers])
        xz = np.array([m["xz_m"] for m in markers])
        found, _ = cv2.findHomography(xz, px)  # what the analysis does with the manifest
        gx, gz = np.meshgrid(np.linspace(1.75, 2.6, 18), np.linspace(0.0, 0.3, 7))
        (u_found, v_found), (u_true, v_true) = (sv.apply_homography(h, gx, gz) for h in (found, camera.matrix))
        assert np.hypot(u_found - u_true, v_found - v_true).max() < 0.02  # markers are given to 0.01 px
        x, z = sv.apply_homography(np.linalg.inv(found), px[:, 0], px[:, 1])
        assert np.allclose(x, xz[:, 0], atol=2e-5) and np.allclose(z, xz[:, 1], atol=2e-5)
        assert (px[:, 0] > 5).all() and (px[:, 0] < camera.width_px - 6).all()
        assert (px[:, 1] > 5).all() and (px[:, 1] < camera.height_px - 6).all()
        # not axis-aligned: the bed line is tilted and the view has a keystone
        (u0, v0), (u1, v1), (u2, v2), (u3, v3) = px[:4]
        assert abs(v1 - v0) > 1.0  # the bed line is tilted in the image
        near, far = sv.local_scale_px_per_m(camera.matrix, 1.85, 0.0), sv.local_scale_px_per_m(camera.matrix, 2.5, 0.0)
        assert np.abs(np.divide(far, near) - 1.0).max() > 0.02  # perspective: the scale changes across the view
        scale_x, scale_z = sv.local_scale_px_per_m(camera.matrix, 2.30, 0.0)
        assert 0.8 < scale_x * 0.85 / camera.width_px < 1.2 and 0.7 < scale_z / scale_x < 1.0  # ~0.85 m in view


def test_frame_times_drift_and_led_fraction(plans):
    camera = plans["I20-C04-chk"].video.camera
    t = sv.frame_times(camera)
    assert t[0] == camera.t0_s < 0 and len(t) == camera.n_frames
    assert np.allclose(np.diff(t), 1.0 / (camera.fps_nominal * (1 + camera.drift_ppm * 1e-6)), rtol=1e-12)
    half = camera.exposure_s / 2
    fall = camera.trigger_high_s[1]
    assert t[-1] > fall + 0.1  # both edges filmed
    led = sv.led_fraction(t, camera)
    assert np.all(led[(t >= half) & (t <= fall - half)] == 1.0)
    assert np.all(led[(t <= -half) | (t >= fall + half)] == 0.0)
    edge = sv.led_fraction(np.array([0.0, fall]), camera)  # exposures centred on the edges: half lit
    assert np.allclose(edge, 0.5)


def test_campaign_cameras_vary_in_pose_rate_and_timing(plans):
    cameras = [plan.video.camera for plan in plans.values()]
    assert len({c.homography for c in cameras}) == len(cameras)
    assert {c.fps_nominal for c in cameras} == {200.0, 125.0, 100.0}
    assert all(-0.15 <= c.t0_s <= -0.05 and abs(c.drift_ppm) <= 100 for c in cameras)
    assert all(1.2 <= c.trigger_high_s[1] <= 1.8 for c in cameras)
    sources = {plan.index: plan.video.source for plan in plans.values()}
    assert {i: s for i, s in sources.items() if s != "avi"} == {i: v[0] for i, v in VIDEO_SOURCES.items()}
    for plan in plans.values():
        assert plan.trigger_pulse_s == plan.video.camera.trigger_high_s[1]
        assert sv.frame_times(plan.video.camera)[-1] >= plan.front.arrival_time_s + 0.99


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def renderer(plans):
    return video_renderer(plans["I20-C04-chk"], seed=1)


@pytest.mark.parametrize("after_impact_s", [-0.12, 0.03, 0.17, 0.6])
def test_rendered_material_is_where_the_free_surface_says(plans, renderer, after_impact_s):
    """A noise-free frame, with the lamp factor divided out, against the first frame (no
    material yet): dark wherever 0 <= z < eta(x, t) by more than a pixel, unchanged wherever
    the flow field says there is no material."""
    plan, camera = plans["I20-C04-chk"], renderer.camera
    times = renderer.times
    k = int(np.argmin(np.abs(times - (plan.front.arrival_time_s + after_impact_s))))
    t = times[k]
    change = renderer.render(k, noise=False) / sv.lamp_factor(t, camera) - renderer.render(0, noise=False) / sv.lamp_factor(times[0], camera)
    x, z = _pixel_bed_coordinates(camera.homography, camera.width_px, camera.height_px)
    pixel_m = 1.0 / np.array(sv.local_scale_px_per_m(camera.matrix, 2.2, 0.05)).min()
    eta = sv.flow_height(np.minimum(x, 2.5), t, plan.video.flow)
    x_f = sg.front_position(np.array(t), plan.front)
    inside = (z > 1.5 * pixel_m) & (z < eta - 1.5 * pixel_m) & (x < min(x_f, 2.5) - 1.5 * pixel_m)
    outside = (z > eta + 1.5 * pixel_m) | (x > x_f + 1.5 * pixel_m) | (z < -1.5 * pixel_m)
    lu, lv, lw, lh = camera.led_roi_px
    outside[lv:lv + lh, lu:lu + lw] = False  # the LED is tested on its own
    assert inside.sum() > 300
    assert change[inside].max() < -25.0  # the material is darker than the backdrop everywhere
    assert np.abs(change[outside]).max() < 1e-3
    # the material's area matches the coverage of the free surface within the edge pixels
    dark = change < -12.0
    assert inside.sum() <= dark.sum() <= (~outside).sum()


def test_flowing_texture_moves_and_the_deposit_is_at_rest(plans, renderer):
    plan, camera = plans["I20-C04-chk"], renderer.camera
    times = renderer.times
    x, z = _pixel_bed_coordinates(camera.homography, camera.width_px, camera.height_px)

    def frame(k):
        return renderer.render(k, noise=False) / sv.lamp_factor(times[k], camera)

    def material(k):  # well inside the material at frames k and k + 1
        eta = np.minimum(sv.flow_height(np.minimum(x, 2.5), times[k], plan.video.flow),
                         sv.flow_height(np.minimum(x, 2.5), times[k + 1], plan.video.flow))
        return (z > 0.004) & (z < eta - 0.004) & (x < 2.49)

    k = int(np.searchsorted(times, plan.front.arrival_time_s - 0.08))  # flowing toward the barrier
    moving = material(k)
    assert moving.sum() > 300 and np.abs(frame(k + 1) - frame(k))[moving].mean() > 5.0
    # the texture moved with the front's speed: resample a band along the bed in bed
    # coordinates (0.5 mm steps) in both frames and find the shift that best aligns them
    xs, zs = np.arange(1.95, 2.20, 0.0005), np.linspace(0.003, 0.009, 7)
    u, v = (a.astype(np.float32) for a in sv.apply_homography(camera.matrix, *np.meshgrid(xs, zs)))

    def band(j):
        return cv2.remap(frame(j).astype(np.float32), u, v, cv2.INTER_LINEAR).mean(axis=0)

    before, after = band(k), band(k + 1)
    misfit = [np.mean((after[s:] - before[:len(before) - s]) ** 2) for s in range(60)]
    expected_m = float(np.diff(sv.material_displacement(2.0, times[k:k + 2], plan.video.flow))[0])
    midway = times[k:k + 1] + 0.5 / camera.fps_true
    assert expected_m == pytest.approx(sg.front_velocity(midway, plan.front)[0] / camera.fps_true, rel=1e-6)
    assert int(np.argmin(misfit)) * 0.0005 == pytest.approx(expected_m, abs=0.0015)
    k = int(np.searchsorted(times, plan.front.arrival_time_s + 0.7))  # behind the shock, draining
    resting = material(k) & (sv.shock_times(np.minimum(x, 2.5), plan.video.flow) < times[k] - 0.05)
    assert resting.sum() > 300 and np.abs(frame(k + 1) - frame(k))[resting].max() < 1e-3


def test_noise_flicker_and_led_levels(plans, renderer):
    camera, look, times = renderer.camera, renderer.look, renderer.times
    k = 3
    noise = renderer.render(k) - renderer.render(k, noise=False)
    assert noise.std() == pytest.approx(camera.noise_dn, rel=0.03) and abs(noise.mean()) < 0.05
    assert np.array_equal(renderer.render(k), renderer.render(k))  # the noise depends on k only
    # the lamp flickers at 100 Hz: frame-to-frame brightness ratios follow lamp_factor
    ratio = [np.median(renderer.render(j, noise=False) / renderer.render(0, noise=False)) for j in range(1, 6)]
    expected = sv.lamp_factor(times[1:6], camera) / sv.lamp_factor(times[:1], camera)
    assert np.allclose(ratio, expected, rtol=1e-5) and np.ptp(expected) > 0.01
    lu, lv, lw, lh = camera.led_roi_px
    centre = (lv + lh // 2, lu + lw // 2)
    on = int(np.searchsorted(times, 0.5))
    assert renderer.render(0, noise=False)[centre] == pytest.approx(look.led_off_dn)
    assert renderer.render(on, noise=False)[centre] == pytest.approx(look.led_on_dn)


# --------------------------------------------------------------------------------------------
# Files, manifests and truth
# --------------------------------------------------------------------------------------------


def test_video_files_read_back_with_the_truths_frame_count_and_size(written, decoded):
    root, truth = written
    for run_id in RUNS:
        entry = truth["runs"][run_id]["video"]
        width, height = entry["frame_size_px"]
        path = root / run_id / entry["file"]
        if entry["source_type"] == "avi":
            cap = cv2.VideoCapture(str(path))
            assert cap.isOpened() and path.name == "side.avi"
            assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == entry["n_frames"]
            assert int(cap.get(cv2.CAP_PROP_FOURCC)).to_bytes(4, "little") == b"MJPG"
            cap.release()
            assert decoded[run_id]["shapes"] == {(height, width, 3)}
        else:
            assert path.name == "frames" and [f.name for f in sorted(path.iterdir())] == [
                entry["frame_pattern"].format(k) for k in range(entry["n_frames"])]
            assert decoded[run_id]["shapes"] == {(height, width)}
            assert decoded[run_id]["dtypes"] == {np.dtype(np.uint16 if entry["bit_depth"] == 16 else np.uint8)}
        assert len(decoded[run_id]["led"]) == entry["n_frames"]


def test_led_in_the_written_frames_marks_both_trigger_edges(written, decoded):
    _, truth = written
    for run_id in RUNS:
        entry = truth["runs"][run_id]["video"]
        brightness = decoded[run_id]["led"]
        share = np.array(entry["frames"]["led_fraction"])
        lit = brightness > 0.5 * (brightness.min() + brightness.max())
        assert np.array_equal(lit[share != 0.5], share[share != 0.5] > 0.5), run_id
        t = np.array(entry["frames"]["t_s"])
        first, last = np.flatnonzero(lit)[[0, -1]]
        frame_s = 1.0 / entry["fps_nominal"]
        assert abs(t[first] - 0.0) < frame_s and abs(t[last] - entry["t_pulse_s"]) < frame_s


def test_the_same_seed_writes_identical_video_files(written, plans, tmp_path):
    root, _ = written
    again = tmp_path / "again"
    write_example_campaign(again, runs=RUNS[:1])  # the MJPG run: the same bytes on one machine
    assert {k: v for k, v in _hashes(root).items() if k.startswith(RUNS[0])} == \
        {k: v for k, v in _hashes(again).items() if k.startswith(RUNS[0])}
    for run_id in RUNS[1:]:  # frame folders: a fresh renderer encodes the same bytes
        plan = plans[run_id]
        renderer = video_renderer(plan, seed=DEFAULT_SEED)
        for k in (0, plan.video.camera.n_frames // 2, plan.video.camera.n_frames - 1):
            name = plan.video.frame_pattern.format(k)
            written_bytes = (root / run_id / "frames" / name).read_bytes()
            image = renderer.frame_u16(k) if plan.video.source == "tiff" else renderer.frame_u8(k)
            params = [cv2.IMWRITE_TIFF_COMPRESSION, cv2.IMWRITE_TIFF_COMPRESSION_ADOBE_DEFLATE,
                      cv2.IMWRITE_TIFF_PREDICTOR, cv2.IMWRITE_TIFF_PREDICTOR_HORIZONTAL] if plan.video.source == "tiff" else []
            assert cv2.imencode(Path(name).suffix, image, params)[1].tobytes() == written_bytes, name


def test_video_tables_follow_the_design_contract_and_validate(written):
    manifest = pytest.importorskip("pipeline.manifest")
    root, truth = written
    for run_id in RUNS:
        run = tomllib.loads((root / run_id / "run.toml").read_text("utf-8"))
        video, entry = run["video"], truth["runs"][run_id]["video"]
        assert set(video) == {"file", "fps", "markers", "depth_station_x_m", "sync"}
        assert set(video["sync"]) == {"led_roi_px", "trigger_sensor"}
        assert video["file"] == entry["file"] and video["fps"] == entry["fps_nominal"]
        assert video["depth_station_x_m"] == 2.3
        assert video["markers"] == entry["markers"] and len(video["markers"]) >= 4
        assert all(len(m["px"]) == 2 and len(m["xz_m"]) == 2 and set(m) == {"px", "xz_m"} for m in video["markers"])
        assert video["sync"]["led_roi_px"] == entry["led_roi_px"] and all(isinstance(n, int) for n in video["sync"]["led_roi_px"])
        trigger = next(s for s in run["sensors"] if s["name"] == video["sync"]["trigger_sensor"])
        assert trigger["kind"] == "trigger" and trigger["log"] == "daq"
        assert manifest.load_run_manifest(root / run_id, root).run_id == run_id


def test_video_truth_matches_the_plan(written, plans):
    root, truth = written
    assert json.loads((root / "truth.json").read_text("utf-8")) == truth
    for run_id in RUNS:
        r, plan = truth["runs"][run_id], plans[run_id]
        entry, camera = r["video"], plan.video.camera
        recomputed = video_truth(plan)
        for key, values in entry["frames"].items():
            assert np.array_equal(values, recomputed[key]), key
        assert len(entry["frames"]["t_s"]) == entry["n_frames"] == camera.n_frames
        assert entry["frames"]["t_s"][0] == entry["t_cam0_s"] < 0
        assert entry["t_pulse_s"] == r["trigger"]["fall_s"] and r["trigger"]["rise_s"] == 0.0
        assert np.array_equal(entry["homography_bed_to_px"], camera.matrix)
        # the targets stay the run's: the front hits the face at arrival, the station's maximum
        # before the shock is h, the face's maximum is the runup
        frames = {k: np.array(v) for k, v in entry["frames"].items()}
        before_shock = frames["t_s"] < r["depth_history"]["shock_arrival_s"]
        assert frames["depth_at_station_m"][before_shock].max() == pytest.approx(r["depth_m"], rel=1e-2)
        assert frames["face_height_m"].max() == pytest.approx(r["runup_m"], rel=1e-3)
        assert frames["front_x_m"].max() == pytest.approx(2.5)
        lo, hi = entry["view_x_range_m"]
        assert lo < 1.80 and 2.55 < hi
        assert entry["px_per_m"]["station"]["along_x"] == pytest.approx(
            sv.local_scale_px_per_m(camera.matrix, 2.3, 0.0)[0])
        assert entry["appearance"]["noise_dn"] == camera.noise_dn


def test_a_campaign_without_video_has_no_video_table_but_the_same_pulse(tmp_path, written):
    root, truth = written
    bare = write_example_campaign(tmp_path / "bare", runs=RUNS[:1], video=False)
    assert "video" not in bare["runs"][RUNS[0]]
    assert bare["runs"][RUNS[0]]["trigger"] == truth["runs"][RUNS[0]]["trigger"]
    assert "[video]" not in (tmp_path / "bare" / RUNS[0] / "run.toml").read_text("utf-8")
    assert sorted(p.name for p in (tmp_path / "bare" / RUNS[0]).iterdir()) == sorted(
        p.name for p in (root / RUNS[0]).iterdir() if p.name != "side.avi")
