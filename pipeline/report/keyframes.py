"""Key frames of a run's video with the detected front drawn on them.

The video is read from the campaign folder (read-only) through
:func:`pipeline.video.frames.open_frames`; the bed <-> pixel map comes from the run file's
manifest markers (:meth:`pipeline.video.geometry.BedGeometry.from_markers`). The frames shown
are those nearest three moments of the tracks: the middle of the velocity fit window (the
approach), the impact, and the runup maximum. Frame ``k`` of the stream is row ``k`` of the
run's tracks (the video analysis tracks every frame in order).

When the campaign folder is not given or the video is gone, :func:`key_frames` returns no
frames and a reason; the report says so instead of failing.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.report.figures import legend_outside, new_figure
from pipeline.report.inputs import RunInputs

#: (label, video measurement giving the time) of the key frames, in order.
MOMENTS = (("approach", "fit_window_s"), ("impact", "impact_time_s"), ("runup maximum", "runup_time_s"))


@dataclass
class KeyFrames:
    """Frames picked from a run's video, or why there are none.

    Attributes
    ----------
    frames : list of (str, float, ndarray)
        (label, DAQ time in s, grey frame) per key frame.
    rows : list of int
        Track row of each frame.
    geometry : BedGeometry or None
    reason : str
        Why there are no frames ("" when there are).
    """

    frames: list[tuple[str, float, np.ndarray]] = field(default_factory=list)
    rows: list[int] = field(default_factory=list)
    geometry: object | None = None
    reason: str = ""


def _moment_time(measurements: dict, key: str) -> float:
    value = measurements.get(key)
    if isinstance(value, list | tuple):
        value = 0.5 * (float(value[0]) + float(value[1])) if len(value) == 2 else np.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return np.nan


def video_path(run: RunInputs, campaign_dir: Path | None) -> tuple[Path | None, str]:
    """The run's video in the campaign folder, or None and why not."""
    video = (run.run.manifest.get("video") if run.run else None) or {}
    if not video.get("file"):
        return None, "the run has no [video]"
    if campaign_dir is None:
        return None, "key frames need the campaign folder: give “--campaign CAMPAIGN”"
    path = Path(campaign_dir) / run.run_id / video["file"]
    if not path.exists():
        return None, f"the video {run.run_id}/{video['file']} is not reachable in {campaign_dir}"
    source = run.run.sources.get("video")
    if source is not None and path.is_file() and path.stat().st_size != source.size_bytes:
        return None, f"the video {run.run_id}/{video['file']} changed since ingest (size differs): not shown"
    return path, ""


def key_frames(run: RunInputs, campaign_dir: Path | None) -> KeyFrames:
    """Read the key frames of a run (never raises for a missing or unreadable video)."""
    from pipeline.errors import InputError, ManifestError

    path, reason = video_path(run, campaign_dir)
    if path is None:
        return KeyFrames(reason=reason)
    tracks = run.run.tracks
    t = tracks.get("t_s")
    video_attrs = run.run.attrs.get("video") or {}
    measurements = video_attrs.get("measurements", {}) if isinstance(video_attrs, dict) else {}
    if t is None or not len(t):
        return KeyFrames(reason="the run file has no video tracks")
    wanted = []
    for label, key in MOMENTS:
        moment = _moment_time(measurements, key)
        if np.isfinite(moment):
            wanted.append((label, moment, int(np.nanargmin(np.abs(t - moment)))))
    if not wanted:
        return KeyFrames(reason="the video measurements give no approach, impact or runup time")
    video = run.run.manifest["video"]
    try:
        from pipeline.video.frames import open_frames
        from pipeline.video.geometry import BedGeometry

        source = open_frames(path, file=f"{run.run_id}/{video['file']}")
        geometry = BedGeometry.from_markers(video["markers"], source.shape, file=f"{run.run_id}/run.toml",
                                            camera_matrix=video.get("camera_matrix"),
                                            distortion=video.get("distortion"))
        rows = {row for _, _, row in wanted}
        picked: dict[int, np.ndarray] = {}
        for position, (_, frame) in enumerate(source.frames()):
            if position in rows:
                picked[position] = frame
            if position >= max(rows):
                break
    except (InputError, ManifestError, OSError, ValueError) as exc:
        return KeyFrames(reason=f"the video could not be read: {exc}")
    frames = [(label, float(t[row]), picked[row]) for label, _, row in wanted if row in picked]
    if not frames:
        return KeyFrames(reason="the video has fewer frames than its tracks")
    return KeyFrames(frames=frames, rows=[row for _, _, row in wanted if row in picked], geometry=geometry)


def key_frames_figure(run: RunInputs, frames: KeyFrames):
    """The key frames side by side, with the bed, depth station, barrier face and front drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = len(frames.frames)
    fig = new_figure(3.0, 10.0)
    axes = np.atleast_1d(fig.subplots(1, n))
    video = run.run.attrs.get("video") or {}
    x_station, x_barrier = video.get("x_station_m"), video.get("x_barrier_m")
    z_top = float(video.get("z_top_m", 0.3) or 0.3)
    x_view = video.get("x_view_m") or [np.nan, np.nan]
    front = run.run.tracks.get("front_x_m")
    geometry = frames.geometry
    for ax, (label, time_s, image), row in zip(axes, frames.frames, frames.rows, strict=True):
        scale = 255.0 / max(float(image.max()), 1.0) if image.dtype != np.uint8 else 1.0
        ax.imshow(np.clip(image * scale, 0, 255).astype(np.uint8), cmap="gray", vmin=0, vmax=255)

        def line(a, b, colour, text, style="-", ax=ax):
            (u0, u1), (v0, v1) = geometry.to_pixel(np.array([a[0], b[0]]), np.array([a[1], b[1]]))
            ax.plot([u0, u1], [v0, v1], style, color=colour, lw=1.2, label=text)

        if np.isfinite(x_view[0]) and x_barrier is not None:
            line((x_view[0], 0.0), (x_barrier, 0.0), "white", "bed")
        if x_station is not None:
            line((x_station, 0.0), (x_station, z_top), "#56B4E9", "depth station", "--")
        if x_barrier is not None:
            line((x_barrier, 0.0), (x_barrier, z_top), "#E69F00", "barrier face")
        x_front = float(front[row]) if front is not None and row < len(front) else np.nan
        title = f"{label}, t = {time_s:.3f} s"
        if np.isfinite(x_front):
            line((x_front, 0.0), (x_front, z_top), "#00FF66", "detected front")
            title += f"\nfront x_f = {x_front:.3f} m"
        ax.set_title(title, fontsize=8)
        ax.set_xlabel("pixel u (px)")
        ax.set_ylabel("pixel v (px)")
        ax.grid(False)
    # one legend right of the frames, not over the image
    handles = {text: handle for ax in axes for handle, text in zip(*ax.get_legend_handles_labels(), strict=True)}
    if handles:
        legend_outside(axes[-1], handles=list(handles.values()), labels=list(handles), fontsize=7)
    return fig
