"""Camera-native video (TIFF stacks, Photron MRAW) and the static mask, on the example campaign's
synthetic footage: a lossless container must measure exactly what the frame folder measures."""

import importlib.util
import itertools
import json
import re
import shutil
import sys

import numpy as np
import pytest
import tifffile

from pipeline.cli import main
from pipeline.errors import InputError, ManifestError
from pipeline.ingest.campaign import read_and_calibrate
from pipeline.manifest import load_run_manifest
from pipeline.store import read_run
from pipeline.synthetic import stacks
from pipeline.synthetic import video as sv
from pipeline.synthetic.campaign import write_example_campaign
from pipeline.video import native
from pipeline.video.analysis import analyse_run_video
from pipeline.video.frames import open_frames
from pipeline.video.native import video_files
from pipeline.video.segment import BedGrid, mask_cells

# the 8-bit PNG-folder run and the 16-bit TIFF-folder run of the example campaign
PNG_RUN, TIFF_RUN = (20260314, "I20-C04-b30"), (20260314, "I25-C06-b20")


@pytest.fixture(scope="module")
def written(tmp_path_factory):
    out = {}
    for seed, run_id in (PNG_RUN, TIFF_RUN):
        root = tmp_path_factory.mktemp(f"campaign-{run_id}")
        truth = write_example_campaign(root, seed=seed, runs=[run_id])
        out[seed, run_id] = root, truth["runs"][run_id], _analyse(root, run_id)
    return out


def _analyse(root, run_id):
    manifest = load_run_manifest(root / run_id, root)
    _, channels, _, _ = read_and_calibrate(manifest)
    return analyse_run_video(manifest, channels)


def _copy(written, key, tmp_path):
    root, truth, folder = written[key]
    copy = tmp_path / "campaign"
    shutil.copytree(root, copy)
    return copy, copy / key[1], truth, folder


def _use(run_dir, file, extra=""):
    """Point the run's [video] at ``file``; ``extra`` lines go into the [video] table."""
    path = run_dir / "run.toml"
    text = path.read_text()
    assert 'file = "frames"' in text
    path.write_text(
        text.replace('file = "frames"', f'file = "{file}"').replace(
            "[video.sync]", f"{extra}\n[video.sync]" if extra else "[video.sync]"
        )
    )


def _same(a, b):
    ma, mb = a.measurements, b.measurements
    for name in ("velocity_m_s", "depth_m", "runup_m"):
        assert getattr(ma, name) == pytest.approx(getattr(mb, name), rel=1e-9, abs=1e-12), name
    np.testing.assert_array_equal(a.tracks["t_s"], b.tracks["t_s"])


def _within_truth(result, truth):
    m, cell = result.measurements, result.info["cell_m"]
    assert m.velocity_m_s == pytest.approx(truth["velocity_m_s"], rel=0.02)
    assert abs(m.depth_m - truth["depth_m"]) <= 0.03 * truth["depth_m"] + cell
    assert m.runup_m == pytest.approx(truth["runup_m"], rel=0.05)


# --------------------------------------------------------------------------------------------
# TIFF stacks
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "key, colour",
    [(PNG_RUN, False), (TIFF_RUN, False), (PNG_RUN, True)],
    ids=["8-bit", "16-bit", "8-bit-as-rgb"],
)
def test_a_stack_measures_what_its_frame_folder_measures(written, tmp_path, key, colour):
    root, run_dir, truth, folder = _copy(written, key, tmp_path)
    plan = stacks.run_plan(key[1], key[0])
    frames = stacks.run_frames(plan, key[0])
    if colour:  # a colour camera's grey scene: three equal channels
        frames = (np.repeat(f[..., None], 3, axis=2) for f in frames)
    stacks.write_tiff_stack(run_dir / "side.tif", frames)
    _use(run_dir, "side.tif")
    result = _analyse(root, key[1])
    assert result.info["source"] == "stack" and result.flags == []
    _same(result, folder)
    _within_truth(result, truth)


def test_a_timed_stack_with_dropped_frames_is_flagged_and_timed_by_its_stamps(written, tmp_path):
    root, run_dir, truth, folder = _copy(written, PNG_RUN, tmp_path)
    video = truth["video"]
    plan = stacks.run_plan(PNG_RUN[1], PNG_RUN[0])
    dropped = {50, 51, 120}
    kept = np.array([k for k in range(video["n_frames"]) if k not in dropped])
    # the camera's own clock: an arbitrary start, k / fps after it
    stamps = 12.5 + kept / video["fps_nominal"]
    frames = (f for k, f in enumerate(stacks.run_frames(plan, PNG_RUN[0])) if k not in dropped)
    stacks.write_tiff_stack(run_dir / "side.tif", frames, times_s=stamps)
    _use(run_dir, "side.tif")
    result = _analyse(root, PNG_RUN[1])
    assert "frames_dropped" in result.flags
    exposed = video["t_cam0_s"] + kept / video["fps_true_hz"]
    assert np.max(np.abs(result.tracks["t_s"] - exposed)) < 1.0 / video["fps_nominal"]
    _within_truth(result, truth)
    assert result.measurements.velocity_m_s == pytest.approx(
        folder.measurements.velocity_m_s, rel=0.005
    )


def _small_stack(path, n=6, shape=(20, 30), dtype=np.uint16, **page):
    rng = np.random.default_rng(1)
    data = rng.integers(0, np.iinfo(dtype).max, (n, *shape), dtype=dtype)
    with tifffile.TiffWriter(path) as tif:
        for k, frame in enumerate(data):
            tif.write(frame, metadata=None, **{key: value(k) for key, value in page.items()})
    return data


def test_stack_pages_stream_with_their_values(tmp_path):
    data = _small_stack(tmp_path / "a.tif")
    source = open_frames(tmp_path / "a.tif", file="R1/a.tif", fps=100.0)
    assert (source.kind, source.shape, source.bit_depth, list(source.indices)) == (
        "stack",
        (20, 30),
        16,
        list(range(6)),
    )
    for (_, frame), expected in zip(source.frames(), data, strict=True):
        np.testing.assert_array_equal(frame, expected)
    # true colour takes OpenCV's luma weights; planar RGB and min-is-white are read too
    import cv2

    rgb = np.random.default_rng(2).integers(0, 255, (3, 20, 30, 3), dtype=np.uint8)
    luma = [cv2.cvtColor(np.ascontiguousarray(f[..., ::-1]), cv2.COLOR_BGR2GRAY) for f in rgb]
    tifffile.imwrite(tmp_path / "rgb.tif", rgb, photometric="rgb")
    tifffile.imwrite(
        tmp_path / "planar.tif", np.moveaxis(rgb, -1, 1), photometric="rgb", planarconfig="separate"
    )
    tifffile.imwrite(
        tmp_path / "white.tif", 255 - luma[0][None].repeat(3, 0), photometric="miniswhite"
    )
    for name, expected in (("rgb.tif", luma), ("planar.tif", luma), ("white.tif", [luma[0]] * 3)):
        got = [f for _, f in open_frames(tmp_path / name, file=name, fps=100.0).frames()]
        assert all(np.array_equal(g, e) for g, e in zip(got, expected, strict=True)), name
    # LZW (OpenCV's own TIFF compression), which tifffile decodes only with imagecodecs
    cv2.imwritemulti(str(tmp_path / "lzw.tif"), list(data))
    got = [f for _, f in open_frames(tmp_path / "lzw.tif", file="lzw.tif", fps=100.0).frames()]
    assert all(np.array_equal(g, e) for g, e in zip(got, data, strict=True))


def test_ome_delta_t_times_the_pages(tmp_path):
    data = np.zeros((5, 20, 30), np.uint8)
    tifffile.imwrite(
        tmp_path / "a.ome.tif",
        data,
        ome=True,
        metadata={
            "axes": "TYX",
            "Plane": {"DeltaT": [0.0, 10.0, 20.0, 40.0, 50.0], "DeltaTUnit": ["ms"] * 5},
        },
    )
    source = open_frames(tmp_path / "a.ome.tif", file="a.ome.tif", fps=100.0)
    assert list(source.indices) == [0, 1, 2, 4, 5] and source.flags == ["frames_dropped"]


def test_an_imagej_stack_reads_as_pages_and_a_multichannel_ome_is_refused(tmp_path):
    data = np.arange(4 * 20 * 30, dtype=np.uint16).reshape(4, 20, 30)
    tifffile.imwrite(
        tmp_path / "ij.tif", data, imagej=True, metadata={"axes": "TYX", "finterval": 0.01}
    )
    got = [f for _, f in open_frames(tmp_path / "ij.tif", file="ij.tif", fps=100.0).frames()]
    np.testing.assert_array_equal(np.stack(got), data)
    # two channels a time in separate pages: not one frame a page, so not guessed at
    planes = {"DeltaT": [0.0, 0.0, 0.01, 0.01], "DeltaTUnit": ["s"] * 4}
    tifffile.imwrite(
        tmp_path / "c.ome.tif",
        np.zeros((2, 2, 20, 30), np.uint8),
        ome=True,
        metadata={"axes": "TCYX", "Plane": planes},
    )
    with pytest.raises(InputError, match="c.ome.tif: page 0: OME-XML .* one T plane a page"):
        open_frames(tmp_path / "c.ome.tif", file="c.ome.tif", fps=100.0)


@pytest.mark.parametrize(
    "times, page",
    [
        ([0.0, 0.01, 0.02, 0.02, 0.04, 0.05], "page 3"),
        ([0.0, 0.01, 0.008, 0.03, 0.04, 0.05], "page 2"),
        ([0.0, 0.01, 0.012, 0.03, 0.04, 0.05], "page 2"),
    ],
)
def test_times_that_do_not_advance_are_refused_naming_the_page(tmp_path, times, page):
    _small_stack(tmp_path / "a.tif", description=lambda k: json.dumps({"t_s": times[k]}))
    with pytest.raises(InputError, match=f"R1/a.tif: {page}: frame time .* does not advance"):
        open_frames(tmp_path / "a.tif", file="R1/a.tif", fps=100.0)


def test_a_page_without_a_time_among_timed_ones_is_refused(tmp_path):
    _small_stack(
        tmp_path / "a.tif", description=lambda k: "" if k == 4 else json.dumps({"t_s": k / 100})
    )
    with pytest.raises(InputError, match="a.tif: page 4: no frame time"):
        open_frames(tmp_path / "a.tif", file="a.tif", fps=100.0)


def test_stack_pages_must_agree_in_size_and_depth(tmp_path):
    with tifffile.TiffWriter(tmp_path / "a.tif") as tif:
        for k in range(4):
            tif.write(np.zeros((20, 30 if k != 2 else 31), np.uint8), metadata=None)
    with pytest.raises(
        InputError, match=r"a.tif: page 2: 31x20 uint8 .* in a stack of 30x20 uint8"
    ):
        open_frames(tmp_path / "a.tif", file="a.tif")
    tifffile.imwrite(
        tmp_path / "f.tif", np.zeros((3, 20, 30), np.float32), photometric="minisblack"
    )
    with pytest.raises(InputError, match="f.tif: page 0: unsupported pixels: float32"):
        open_frames(tmp_path / "f.tif", file="f.tif")


def test_max_frames_holds_for_stacks(tmp_path, monkeypatch):
    _small_stack(tmp_path / "a.tif", n=3)
    monkeypatch.setattr(native, "MAX_FRAMES", 2)
    with pytest.raises(InputError, match="3 pages; at most 2 frames"):
        open_frames(tmp_path / "a.tif", file="a.tif")


@pytest.mark.parametrize(
    "damage", ["cut at 60 %", "cut in the last page", "garbage", "empty", "header only"]
)
def test_a_corrupt_or_truncated_stack_is_an_input_error(tmp_path, damage):
    _small_stack(tmp_path / "a.tif", n=8, shape=(40, 50))
    data = (tmp_path / "a.tif").read_bytes()
    damaged = {
        "cut at 60 %": data[: int(0.6 * len(data))],
        "cut in the last page": data[:-3000],
        "garbage": b"II*\x00" + bytes(range(256)) * 10,
        "empty": b"",
        "header only": data[:7],
    }[damage]
    (tmp_path / "a.tif").write_bytes(damaged)
    with pytest.raises(InputError, match="R1/a.tif: "):
        source = open_frames(tmp_path / "a.tif", file="R1/a.tif", fps=100.0)
        for _ in source.frames():
            pass


def test_a_truncated_stack_fails_the_video_only(written, tmp_path, capsys):
    root, run_dir, _, _ = _copy(written, PNG_RUN, tmp_path)
    plan = stacks.run_plan(PNG_RUN[1], PNG_RUN[0])
    stacks.write_tiff_stack(run_dir / "side.tif", stacks.run_frames(plan, PNG_RUN[0]))
    data = (run_dir / "side.tif").read_bytes()
    (run_dir / "side.tif").write_bytes(data[: len(data) // 2])
    _use(run_dir, "side.tif")
    code = main(["ingest", str(root), "--out", str(tmp_path / "out")])
    err = capsys.readouterr().err
    assert code == 1 and f"PARTLY DONE {PNG_RUN[1]}" in err and f"{PNG_RUN[1]}/side.tif" in err, err
    assert "internal error" not in err
    run = read_run(tmp_path / "out" / "runs" / f"{PNG_RUN[1]}.h5")
    assert "video_failed" in run.flags and run.channels


def test_cine_is_refused_with_how_to_export(tmp_path):
    (tmp_path / "side.cine").write_bytes(b"CI" + bytes(100))
    with pytest.raises(InputError, match="Phantom CINE is not read: export .* TIFF stack"):
        open_frames(tmp_path / "side.cine", file="side.cine")


# --------------------------------------------------------------------------------------------
# Photron MRAW
# --------------------------------------------------------------------------------------------

needs_pymraw = pytest.mark.skipif(
    importlib.util.find_spec("pyMRAW") is None, reason="pyMRAW (the camera extra) is not installed"
)


def _first(key, n=20, bit_depth=None):
    plan = stacks.run_plan(key[1], key[0])
    return list(itertools.islice(stacks.run_frames(plan, key[0], bit_depth=bit_depth), n))


@needs_pymraw
@pytest.mark.parametrize("key, bits", [(PNG_RUN, 8), (TIFF_RUN, 16)], ids=["8-bit", "16-bit"])
def test_an_mraw_written_by_pymraw_reads_to_the_same_frames(tmp_path, key, bits):
    frames = _first(key)
    cih, mraw = stacks.write_mraw(tmp_path / "side.mraw", frames, 125.0, bit_depth=bits)
    for named in (cih, mraw):  # the header or the data may be named
        source = open_frames(named, file=named.name, fps=125.0)
        assert (source.kind, source.bit_depth, len(source)) == ("mraw", bits, len(frames))
        got = [f for _, f in source.frames()]
        assert all(
            np.array_equal(g, f) and g.dtype == f.dtype for g, f in zip(got, frames, strict=True)
        )
    assert video_files(cih) == [cih, mraw] and video_files(mraw) == [cih, mraw]


@needs_pymraw
def test_a_12_bit_packed_mraw_and_a_cihx_header(tmp_path):
    import pyMRAW

    frames = _first(TIFF_RUN, n=6)
    rows, cols = frames[0].shape
    twelve = np.stack(frames) >> 4
    pairs = twelve.reshape(-1, 2).astype(np.uint32)  # two pixels in three bytes, high nibble first
    packed = np.stack(
        [pairs[:, 0] >> 4, ((pairs[:, 0] & 0xF) << 4) | (pairs[:, 1] >> 8), pairs[:, 1] & 0xFF], 1
    )
    (tmp_path / "side.mraw").write_bytes(packed.astype(np.uint8).tobytes())
    n = len(frames)
    (tmp_path / "side.cihx").write_text(
        "<cih><fileInfo><date>2026/03/14</date></fileInfo>"
        "<deviceInfo><deviceName>SA-Z</deviceName></deviceInfo>"
        "<recordInfo><recordRate>100</recordRate><shutterSpeed>1000</shutterSpeed></recordInfo>"
        f"<frameInfo><totalFrame>{n}</totalFrame><recordedFrame>{n}</recordedFrame></frameInfo>"
        f"<imageDataInfo><resolution><width>{cols}</width><height>{rows}</height></resolution>"
        "<effectiveBit><depth>12</depth><side>Lower</side></effectiveBit>"
        "<colorInfo><type>Mono</type><bit>12</bit></colorInfo></imageDataInfo>"
        "<imageFileInfo><fileFormat>MRaw</fileFormat></imageFileInfo>"
        "<basicInfo><comment>synthetic</comment></basicInfo></cih>\n"
    )
    source = open_frames(tmp_path / "side.cihx", file="side.cihx", fps=100.0)
    got = np.stack([f for _, f in source.frames()])
    np.testing.assert_array_equal(got, np.stack(frames))  # shifted back to the 16-bit scale
    images, _ = pyMRAW.load_video(str(tmp_path / "side.cihx"))  # pyMRAW's own unpacking agrees
    np.testing.assert_array_equal(got, np.asarray(images) << 4)


@needs_pymraw
def test_an_mraw_through_the_analysis(written, tmp_path):
    root, run_dir, truth, folder = _copy(written, PNG_RUN, tmp_path)
    frames = stacks.run_frames(stacks.run_plan(PNG_RUN[1], PNG_RUN[0]), PNG_RUN[0])
    stacks.write_mraw(run_dir / "side.mraw", frames, truth["video"]["fps_nominal"], bit_depth=8)
    _use(run_dir, "side.cih")
    result = _analyse(root, PNG_RUN[1])
    assert result.info["source"] == "mraw"
    _same(result, folder)


@needs_pymraw
def test_an_mraw_recorded_at_another_rate_is_refused_naming_both(tmp_path):
    cih, _ = stacks.write_mraw(tmp_path / "side.mraw", _first(PNG_RUN, n=3), 125.0)
    open_frames(cih, file="R1/side.cih", fps=125.1)  # within 0.1 %
    with pytest.raises(
        InputError,
        match=r"R1/side.cih: Record Rate\(fps\): the camera recorded at 125 frames/s "
        "but video.fps is 200",
    ):
        open_frames(cih, file="R1/side.cih", fps=200.0)


@needs_pymraw
def test_a_truncated_or_headless_mraw_is_refused(tmp_path):
    cih, mraw = stacks.write_mraw(tmp_path / "side.mraw", _first(PNG_RUN, n=3), 125.0)
    with open(mraw, "r+b") as f:
        f.truncate(1000)
    with pytest.raises(
        InputError, match=r"R1/side.mraw: 1000 bytes, but the header's 3 frames .* \(truncated\)"
    ):
        open_frames(cih, file="R1/side.cih", fps=125.0)
    cih.unlink()
    with pytest.raises(InputError, match="no .cihx or .cih header beside the .mraw"):
        open_frames(mraw, file="R1/side.mraw", fps=125.0)


@needs_pymraw
@pytest.mark.parametrize(
    "line, message",
    [
        ("Total Frame : 0", "implausible header: 0 frames"),
        ("Color Type : Color", "Color Type: colour MRAW is not read"),
        ("File Format : TIFF", "File Format: 'TIFF': only MRAW data are read"),
        ("EffectiveBit Side : Middle", "implausible header: .* middle side"),
    ],
)
def test_a_header_that_cannot_be_read_as_stated_is_refused(tmp_path, line, message):
    cih, _ = stacks.write_mraw(tmp_path / "side.mraw", _first(PNG_RUN, n=3), 125.0)
    key = line.split(" : ")[0]
    text = "".join(
        line + "\n" if old.startswith(key + " :") else old
        for old in cih.read_text().splitlines(keepends=True)
    )
    cih.write_text(text)
    with pytest.raises(InputError, match=f"R1/side.cih: {message}"):
        open_frames(cih, file="R1/side.cih", fps=125.0)


@needs_pymraw
def test_without_pymraw_the_message_says_what_to_install(tmp_path, monkeypatch):
    cih, _ = stacks.write_mraw(tmp_path / "side.mraw", _first(PNG_RUN, n=3), 125.0)
    monkeypatch.setitem(sys.modules, "pyMRAW", None)  # import pyMRAW now raises ImportError
    with pytest.raises(InputError, match=r"needs pyMRAW: pip install flume-pipeline\[camera\]"):
        open_frames(cih, file="side.cih", fps=125.0)


# --------------------------------------------------------------------------------------------
# Static mask
# --------------------------------------------------------------------------------------------

#: a saturated reflection on the glass at the bed, between the station and the barrier: it
#: does not follow the lamp's flicker, so the background model sees it come and go
BLOB_XZ_M = ((2.36, -0.002), (2.40, -0.002), (2.40, 0.008), (2.36, 0.008))


def test_a_mask_takes_a_static_reflection_out_of_the_flow(written, tmp_path):
    import cv2

    root, run_dir, truth, folder = _copy(written, PNG_RUN, tmp_path)
    plan = stacks.run_plan(PNG_RUN[1], PNG_RUN[0])
    xz = np.array(BLOB_XZ_M)
    px = np.stack(sv.apply_homography(plan.video.camera.matrix, xz[:, 0], xz[:, 1]), 1)

    def with_blob():
        for frame in stacks.run_frames(plan, PNG_RUN[0]):
            cv2.fillPoly(frame, [np.rint(px * 16).astype(np.int32)], 255, shift=4)
            yield frame

    stacks.write_tiff_stack(run_dir / "side.tif", with_blob())
    _use(run_dir, "side.tif")
    tripped = _analyse(root, PNG_RUN[1])  # without the mask the blob is "flow"
    assert "background_not_empty" in tripped.flags
    assert tripped.measurements.velocity_m_s != pytest.approx(truth["velocity_m_s"], rel=0.1)
    text = (run_dir / "run.toml").read_text()
    polygons = {
        "xz_m": ", ".join(f"[{x}, {z}]" for x, z in BLOB_XZ_M),
        "px": ", ".join(f"[{u:.2f}, {v:.2f}]" for u, v in px),
    }
    for key, vertices in polygons.items():
        (run_dir / "run.toml").write_text(
            text.replace("[video.sync]", f"mask = [{{ {key} = [{vertices}] }}]\n\n[video.sync]")
        )
        result = _analyse(root, PNG_RUN[1])
        assert result.flags == [], key
        m, clean = result.measurements, folder.measurements
        assert m.velocity_m_s == pytest.approx(clean.velocity_m_s, rel=0.01), key
        assert abs(m.depth_m - clean.depth_m) <= result.info["cell_m"], key
        assert m.runup_m == pytest.approx(clean.runup_m, rel=0.01), key
        _within_truth(result, truth)


def _grid():
    from pipeline.video.geometry import BedGeometry

    markers = [
        {"px": [10, 90], "xz_m": [0.0, 0.0]},
        {"px": [190, 90], "xz_m": [0.18, 0.0]},
        {"px": [190, 10], "xz_m": [0.18, 0.08]},
        {"px": [10, 10], "xz_m": [0.0, 0.08]},
    ]
    geometry = BedGeometry.from_markers(markers, (100, 200), file="run.toml")
    return BedGrid.covering(geometry, (0.0, 0.18), 0.08, 0.001), geometry


def test_mask_cells_in_pixels_and_in_bed_coordinates_agree():
    grid, geometry = _grid()
    by_bed = mask_cells(
        grid,
        [{"xz_m": [[0.05, 0.0], [0.08, 0.0], [0.08, 0.02], [0.05, 0.02]]}],
        (100, 200),
        file="run.toml",
    )
    by_px = mask_cells(
        grid, [{"px": [[60, 90], [90, 90], [90, 70], [60, 70]]}], (100, 200), file="run.toml"
    )
    inside = (grid.x_m[None, :] > 0.052) & (grid.x_m[None, :] < 0.078) & (grid.z_m[:, None] < 0.018)
    outside = (
        (grid.x_m[None, :] < 0.047) | (grid.x_m[None, :] > 0.083) | (grid.z_m[:, None] > 0.023)
    )
    for masked in (by_bed, by_px):
        assert masked[inside].all() and not masked[outside].any()


@pytest.mark.parametrize(
    "polygon, field, message",
    [
        (
            {"px": [[10, 10], [250, 10], [20, 40]]},
            "video.mask[1].px[1]",
            "outside the 200x100 frame",
        ),
        ({"px": [[10, 10], [20, 20], [30, 30]]}, "video.mask[1].px", "no area"),
        ({"px": [[10, 10], [20, 20]]}, "video.mask[1].px", "at least 3 vertices"),
        (
            {"xz_m": [[1.0, 0.0], [1.1, 0.0], [1.1, 0.1]]},
            "video.mask[1].xz_m",
            "outside the analysed view",
        ),
        (
            {"px": [[10, 10], [20, 10], [20, 20]], "xz_m": [[0, 0], [0.1, 0], [0.1, 0.1]]},
            "video.mask[1]",
            "not both",
        ),
    ],
)
def test_bad_mask_polygons_are_manifest_errors_naming_the_vertex(polygon, field, message):
    grid, _ = _grid()
    good = {"px": [[10, 10], [20, 10], [20, 20]]}
    with pytest.raises(ManifestError, match=f"run.toml: {re.escape(field)}: .*{message}"):
        mask_cells(grid, [good, polygon], (100, 200), file="run.toml")


def test_the_schema_takes_a_mask_and_refuses_a_short_polygon(written, tmp_path):
    root, run_dir, _, _ = _copy(written, PNG_RUN, tmp_path)
    original = (run_dir / "run.toml").read_text()
    _use(run_dir, "frames", extra="mask = [{ xz_m = [[2.36, 0.0], [2.40, 0.0], [2.40, 0.01]] }]")
    assert not load_run_manifest(run_dir, root).video_error
    (run_dir / "run.toml").write_text(original)
    _use(run_dir, "frames", extra="mask = [{ px = [[1, 2], [3, 4]] }]")
    manifest = load_run_manifest(run_dir, root)
    assert "video.mask[0].px" in manifest.video_error
