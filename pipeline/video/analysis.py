"""A run's video, end to end: frames -> geometry -> tracks -> DAQ clock -> measurements."""
from __future__ import annotations

from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from pipeline.errors import ManifestError
from pipeline.manifest import Manifest
from pipeline.run import Channel
from pipeline.video.debug import OverlayWriter
from pipeline.video.frames import open_frames
from pipeline.video.geometry import BedGeometry
from pipeline.video.measure import VideoMeasurements, measure
from pipeline.video.sync import VideoClock, video_clock
from pipeline.video.track import Tracks, analyse


@dataclass
class VideoResult:
    """Tracks on the DAQ clock, the measurements, and how they were obtained."""

    tracks: dict[str, np.ndarray]
    measurements: VideoMeasurements
    clock: VideoClock
    info: dict[str, Any]
    flags: list[str] = field(default_factory=list)

    def attrs(self) -> dict[str, Any]:
        """JSON-able summary for the run file."""
        return {
            "measurements": {k: v for k, v in asdict(self.measurements).items() if k != "flags"},
            "clock": {k: v for k, v in asdict(self.clock).items() if k != "flags"},
            **self.info,
            "flags": self.flags,
        }


def view_of(manifest: Manifest) -> tuple[tuple[float, float], float, float, float]:
    """The markers' x range and top z, the barrier's x and the depth station's x, m.

    Raises
    ------
    ManifestError
        The depth station is not inside the view upstream of the barrier.
    """
    video = manifest.data["video"]
    xz = np.array([m["xz_m"] for m in video["markers"]], dtype=float)
    x_view, z_top = (float(xz[:, 0].min()), float(xz[:, 0].max())), float(xz[:, 1].max())
    x_barrier = float(manifest.data["barrier"]["x_m"])
    x_station = float(video["depth_station_x_m"])
    upper = min(x_view[1], x_barrier)
    if not x_view[0] < x_station < upper:
        raise ManifestError(manifest.display_path, "video.depth_station_x_m",
                            f"{x_station:g} m is not inside the view ({x_view[0]:g}..{upper:g} m) "
                            "upstream of the barrier")
    return x_view, z_top, x_barrier, x_station


def analyse_run_video(manifest: Manifest, channels: dict[str, Channel], *, debug_dir: Path | None = None,
                      debug_every: int = 10) -> VideoResult:
    """Analyse the ``[video]`` of a run whose sensor channels are calibrated and aligned.

    ``debug_dir``: write overlay frames there (every ``debug_every``-th frame).

    Raises
    ------
    InputError, ManifestError
        Naming the video file or the manifest field at fault.
    """
    video = manifest.data["video"]
    shown = f"{manifest.run_dir.name}/{video['file']}"
    path = manifest.resolve(video["file"], "video.file")
    source = open_frames(path, file=shown, fps=float(video["fps"]))
    geometry = BedGeometry.from_markers(
        video["markers"], source.shape, file=manifest.display_path,
        camera_matrix=video.get("camera_matrix"), distortion=video.get("distortion"),
    )
    x_view, z_top, x_barrier, x_station = view_of(manifest)
    sync = video.get("sync", {})
    overlay = None if debug_dir is None else OverlayWriter(
        debug_dir, geometry, x_station=x_station, x_barrier=x_barrier, z_top=z_top, every=debug_every)
    tracks: Tracks = analyse(
        source, geometry, x_view=x_view, z_top_m=z_top, x_barrier_m=x_barrier, x_station_m=x_station,
        led_roi_px=sync.get("led_roi_px"), file=shown, on_frame=overlay,
        mask=video.get("mask"), manifest_file=manifest.display_path,
    )
    t_cam = tracks.index / float(video["fps"])
    trigger = channels.get(sync.get("trigger_sensor", ""))
    clock = video_clock(tracks.led, t_cam, None if trigger is None else trigger.t,
                        None if trigger is None else trigger.values)
    t = clock.to_daq(t_cam)
    px_per_m = geometry.pixels_per_metre(x_station, 0.5 * z_top)
    measurements = measure(
        t, tracks.front_x_m, tracks.depth_station_m, tracks.face_height_m, x_barrier=x_barrier,
        cell_m=tracks.cell_m, geometry_u_m=geometry.reprojection_px / px_per_m, clock_rel_u=clock.relative_u,
    )
    arrays = {
        "t_s": t, "front_x_m": tracks.front_x_m, "depth_station_m": tracks.depth_station_m,
        "face_height_m": tracks.face_height_m, "quality": tracks.quality, "gain": tracks.gain,
    }
    if tracks.led is not None:
        arrays["led"] = tracks.led
    arrays["shift_u_px"], arrays["shift_v_px"] = tracks.shift_px.T  # camera shake, as registered
    info = {
        "source": source.kind, "frames": int(len(t)), "fps": float(video["fps"]),
        "frame_shape": list(source.shape), "cell_m": tracks.cell_m, "px_per_m_station": px_per_m,
        "reprojection_px": geometry.reprojection_px, "x_view_m": list(x_view), "z_top_m": z_top,
        "x_station_m": x_station, "x_barrier_m": x_barrier,
    }
    flags = list(dict.fromkeys(tracks.flags + clock.flags + measurements.flags))
    return VideoResult(tracks=arrays, measurements=measurements, clock=clock, info=info, flags=flags)
