"""A run's synthetic footage in camera-native containers: multi-page TIFF stacks and Photron MRAW.

The frames are the example campaign's (:func:`pipeline.synthetic.campaign.video_renderer`), so a
stack or an MRAW of a run holds exactly the pixels of its frame folder: 8-bit for the MJPG and
PNG runs, 16-bit (12 significant bits, MSB-aligned) for the TIFF-folder run.
"""
from __future__ import annotations

import json
from collections.abc import Iterable, Iterator
from pathlib import Path

import numpy as np

from pipeline.synthetic.campaign import RunPlan, plan_campaign, video_renderer


def run_plan(run_id: str, seed: int) -> RunPlan:
    """The plan of one example run (as :func:`write_example_campaign` writes it)."""
    (plan,) = plan_campaign(seed, runs=[run_id])
    return plan


def run_frames(plan: RunPlan, seed: int, *, video_noise_scale: float = 1.0,
               bit_depth: int | None = None) -> Iterator[np.ndarray]:
    """The run's frames in order, one at a time; ``bit_depth`` 8 or 16, by default that of the
    run's own video (16 for the TIFF-folder run)."""
    renderer = video_renderer(plan, seed, video_noise_scale)
    depth = bit_depth or (16 if plan.video.source == "tiff" else 8)
    for k in range(plan.video.camera.n_frames):
        yield renderer.frame_u16(k) if depth == 16 else renderer.frame_u8(k)


def write_tiff_stack(path: Path, frames: Iterable[np.ndarray], *,
                     times_s: Iterable[float] | None = None,
                     compression: str | None = "zlib") -> Path:
    """Write frames as the pages of one TIFF (streamed: one page at a time).

    ``times_s``: a frame time per page, written as the page's ImageDescription
    ``{"t_s": t}`` (the convention :mod:`pipeline.video.native` reads). ``compression`` is one
    tifffile writes without imagecodecs (``"zlib"``, ``"lzma"``) or ``None``.
    """
    import tifffile

    times = None if times_s is None else iter(times_s)
    with tifffile.TiffWriter(path, bigtiff=False) as tif:
        for frame in frames:
            description = None if times is None else json.dumps({"t_s": float(next(times))})
            tif.write(frame, photometric="rgb" if frame.ndim == 3 else "minisblack",
                      compression=compression, description=description, metadata=None)
    return path


def write_mraw(path: Path, frames: Iterable[np.ndarray], fps: float, *,
               bit_depth: int = 8) -> tuple[Path, Path]:
    """Write frames as a Photron MRAW with pyMRAW's own writer; returns (.cih, .mraw).

    16-bit frames MSB-aligned from 12 bits (the generator's) are stored as a Photron camera
    stores them, in the low 12 bits of each word (``value >> 4``; the header says 12 effective
    bits on the lower side).
    """
    import pyMRAW

    stack = np.stack(list(frames))
    if bit_depth == 16:
        stack = stack >> 4
    mraw, cih = pyMRAW.save_mraw(stack, str(path), bit_depth=bit_depth,
                                 info_dict={"Record Rate(fps)": f"{fps:g}"})
    return Path(cih), Path(mraw)
