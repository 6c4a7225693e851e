"""Seed files for the fuzz targets: the example campaign's logs and video, and the real
third-party files of ``../shared/data/external/`` (when present).

Seeds are kept small so that a case takes milliseconds: a text log keeps its header and its
first :data:`ROWS` data rows (an LVM's ``Samples`` set to match, so the seed is a clean file);
a TDMS log is rewritten by npTDMS with its groups, channels and properties and the first
:data:`ROWS` samples, in two segments; the video is the run's first frames, scaled down, as an
MJPG AVI (the example's codec); a frame folder keeps three frames. The real files are used
whole (the largest LVM cut as the example's are).
"""
from __future__ import annotations

import io
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

#: Data rows (samples) a seed keeps.
ROWS = 60
#: Runs of the example campaign written for seeds: between them every log format and
#: delimited-text variant, and a video file, PNG frames and TIFF frames.
EXAMPLE_RUNS = ("I20-C04-b12", "I20-C04-b20", "I20-C04-b30", "I25-C06-b20")
_VIDEO_FRAMES = 10


@dataclass
class Seed:
    target: str
    name: str
    data: bytes
    options: dict = field(default_factory=dict)


def example_seeds(folder: Path) -> list[Seed]:
    """Write the example campaign's :data:`EXAMPLE_RUNS` (logs only) under ``folder`` and make
    seeds of their logs, and of the first frames of their videos."""
    from pipeline.synthetic.campaign import DEFAULT_SEED, write_example_campaign

    write_example_campaign(folder, runs=list(EXAMPLE_RUNS), video=False)
    seeds = []
    for run in sorted(p for p in folder.iterdir() if p.is_dir()):
        manifest = tomllib.loads((run / "run.toml").read_text())
        for entry in manifest["logs"]:
            path = run / entry["file"]
            spec = {k: v for k, v in entry.items() if k not in ("name", "file")}
            seeds.append(log_seed(path, f"example/{run.name}/{path.name}", spec))
    seeds += example_video_seeds(DEFAULT_SEED)
    return seeds


def log_seed(path: Path, name: str, spec: dict | None = None) -> Seed:
    suffix = path.suffix.lower()
    raw = path.read_bytes()
    if suffix == ".tdms":
        return Seed("tdms", name, _small_tdms(raw))
    options = {"suffix": suffix, "spec": spec or {}}
    if suffix == ".lvm":
        return Seed("lvm", name, _small_lvm(raw), options)
    skip = (spec or {}).get("skip_rows", 0) + 1 + int((spec or {}).get("units_row", False))
    return Seed("delimited", name, b"".join(raw.splitlines(keepends=True)[:skip + ROWS]),
                options)


def _small_lvm(raw: bytes) -> bytes:
    """The file header, the first segment header (``Samples`` set to the rows kept), the names
    line and :data:`ROWS` rows."""
    lines = raw.splitlines(keepends=True)
    names = next(i for i, line in enumerate(lines) if line.startswith(b"X_Value"))
    head = [re.sub(rb"(?<=\t)\d+(?=\t|\r?\n)", str(ROWS).encode(), line)
            if line.startswith(b"Samples") else line for line in lines[:names + 1]]
    return b"".join(head + lines[names + 1:names + 1 + ROWS])


def _small_tdms(raw: bytes) -> bytes:
    import nptdms

    source = nptdms.TdmsFile.read(io.BytesIO(raw))
    buffer = io.BytesIO()
    with nptdms.TdmsWriter(buffer) as writer:
        writer.write_segment([nptdms.RootObject(source.properties)])
        for part in (slice(0, ROWS // 2), slice(ROWS // 2, ROWS)):
            objects = []
            for group in source.groups():
                objects.append(nptdms.GroupObject(group.name, group.properties))
                for channel in group.channels():
                    objects.append(nptdms.ChannelObject(group.name, channel.name,
                                                        channel.data[part],
                                                        properties=channel.properties))
            writer.write_segment(objects)
    return buffer.getvalue()


def example_video_seeds(seed: int) -> list[Seed]:
    """The first frames of an example run's video, scaled down: as an MJPG AVI, 8-bit PNG
    frames and 16-bit TIFF frames (the three sources the example campaign uses)."""
    import tempfile

    import cv2

    from pipeline.synthetic.campaign import plan_campaign, video_renderer

    plan = plan_campaign(seed, [EXAMPLE_RUNS[0]])[0]
    renderer = video_renderer(plan, seed)
    scale = 0.25
    u8 = [cv2.resize(renderer.frame_u8(k), None, fx=scale, fy=scale) for k in range(_VIDEO_FRAMES)]
    u16 = [cv2.resize(renderer.frame_u16(k), None, fx=scale, fy=scale) for k in range(3)]
    seeds = []
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "side.avi"
        height, width = u8[0].shape
        writer = cv2.VideoWriter(str(path), cv2.CAP_FFMPEG, cv2.VideoWriter_fourcc(*"MJPG"),
                                 plan.video.camera.fps_nominal, (width, height), False)
        if writer.isOpened():
            for frame in u8:
                writer.write(frame)
            writer.release()
            seeds.append(Seed("video", "example/side.avi", path.read_bytes()))
    for ext, frames, params in ((".png", u8[:3], []), (".tif", u16, [
            cv2.IMWRITE_TIFF_COMPRESSION, cv2.IMWRITE_TIFF_COMPRESSION_ADOBE_DEFLATE])):
        files = {f"frame_{k:05d}{ext}": cv2.imencode(ext, frame, params)[1].tobytes()
                 for k, frame in enumerate(frames)}
        seeds += frame_seeds(f"example/frames{ext}", files)
    return seeds


def frame_seeds(name: str, files: dict[str, bytes]) -> list[Seed]:
    """One seed per frame of a folder: that frame is mutated, the others kept."""
    return [Seed("frames", f"{name}/{frame}", data,
                 {"name": frame, "others": {k: v for k, v in files.items() if k != frame}})
            for frame, data in files.items()]


def real_seeds(external: Path) -> list[Seed]:
    """Seeds from the real files (``[]`` when the folder is absent)."""
    if not external.is_dir():
        return []
    seeds = []
    for path in sorted((external / "tdms").glob("*.tdms")):
        seeds.append(Seed("tdms", f"real/{path.name}", path.read_bytes()))
    for path in sorted((external / "lvm").glob("*.lvm")):
        raw = path.read_bytes()
        seeds.append(Seed("lvm", f"real/{path.name}",
                          raw if len(raw) < 8192 else _small_lvm(raw), {"suffix": ".lvm"}))
    gauges = external / "dambreak" / "building_gauges_h.txt"
    if gauges.is_file():
        seeds.append(log_seed(gauges, "real/building_gauges_h.txt",
                              {"units_row": True, "time_column": 0}))
    summary = external / "palagram" / "dataset_summary.csv"
    if summary.is_file():
        seeds.append(log_seed(summary, "real/dataset_summary.csv", {"sample_rate_hz": 1.0}))
    tiffs = sorted((external / "palagram" / "images").glob("*/*.tif"))
    if tiffs:
        small = min(tiffs, key=lambda p: p.stat().st_size)
        seeds += frame_seeds("real/palagram", {"img_0001.tif": small.read_bytes()})
    return seeds


def all_seeds(folder: Path, external: Path | None) -> list[Seed]:
    seeds = example_seeds(folder)
    if external is not None:
        seeds += real_seeds(external)
    return [s for s in seeds if np.size(s.data)]
