"""Per-frame tracks of a side-view video: front position, depth at the station, face height.

One streaming pass over the frames (memory independent of the video's length): the first
``BACKGROUND_FRAMES`` frames are buffered to build the background model, then every frame is
rectified, segmented (:mod:`pipeline.video.segment`) and reduced to

* ``front_x_m``: the downstream end of the most downstream run of material columns at least
  ``MIN_FRONT_RUN_M`` long (the most downstream material on the bed; shorter runs are splashes
  or noise), NaN before the flow enters the view;
* ``depth_station_m``: the median material height over columns within ``STATION_HALF_WIDTH_M``
  of the depth station;
* ``face_height_m``: the largest material height within ``FACE_BAND_M`` upstream of the face;
* ``quality``: 1 minus the share of foreground that is isolated noise (1 clean);
* ``led``: the mean grey level of the sync LED's region, when one is given;
* ``shift_px``: the frame's shift against the first (camera shake,
  :mod:`pipeline.video.register`), by which it is rectified and its LED read.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import InputError
from pipeline.video.frames import FrameSource
from pipeline.video.geometry import BedGeometry
from pipeline.video.register import FLAG_SHIFT_PX, Stabiliser
from pipeline.video.segment import (
    BackgroundModel,
    BedGrid,
    column_heights,
    mask_cells,
    material_mask,
    pixel_gradient,
    surface_heights,
)

BACKGROUND_FRAMES = 15
MIN_CELL_M = 1.5e-3
MIN_FRONT_RUN_M = 0.01
STATION_HALF_WIDTH_M = 0.003
FACE_BAND_M = 0.012


@dataclass
class Tracks:
    """Per-frame video tracks on the camera clock (``index / fps``)."""

    index: np.ndarray
    front_x_m: np.ndarray
    depth_station_m: np.ndarray
    face_height_m: np.ndarray
    quality: np.ndarray
    gain: np.ndarray
    led: np.ndarray | None
    cell_m: float
    shift_px: np.ndarray | None = None  # (frames, 2): du, dv
    flags: list[str] = field(default_factory=list)
    grid: BedGrid | None = None


def analysis_grid(geometry: BedGeometry, x_view: tuple[float, float], z_top_m: float,
                  x_barrier_m: float, x_station_m: float) -> BedGrid:
    """The rectified grid :func:`analyse` tracks on: the view up to the barrier face, one cell
    per pixel at the station, but none finer than MIN_CELL_M (finer cells tell nothing more
    about a flow centimetres deep and cost time on large frames)."""
    step = max(1.0 / geometry.pixels_per_metre(x_station_m, 0.5 * z_top_m), MIN_CELL_M)
    return BedGrid.covering(geometry, (x_view[0], min(x_view[1], x_barrier_m)), z_top_m, step)


def analyse(
    source: FrameSource,
    geometry: BedGeometry,
    *,
    x_view: tuple[float, float],
    z_top_m: float,
    x_barrier_m: float,
    x_station_m: float,
    led_roi_px: list[int] | None = None,
    file: str = "video",
    on_frame: Callable[..., None] | None = None,
    mask: list[dict] | None = None,
    manifest_file: str = "run.toml",
) -> Tracks:
    """Track the flow through every frame of ``source``.

    Parameters
    ----------
    x_view : (float, float), m
        The stretch of bed to analyse (the markers' x range, cut at the barrier face).
    z_top_m : float, m
        Height of the analysed region above the bed.
    on_frame : callable, optional
        Called as ``on_frame(index, frame, grid, mask, front_x_m)`` for every analysed frame
        after the background frames (debug overlays); ``mask`` is on the rectified ``grid``.
    mask : list of dict, optional
        The manifest's ``video.mask`` polygons (:func:`~pipeline.video.segment.mask_cells`);
        its errors name ``manifest_file``.
    """
    grid = analysis_grid(geometry, x_view, z_top_m, x_barrier_m, x_station_m)
    step = grid.step_m
    masked = mask_cells(grid, mask, geometry.frame_shape, file=manifest_file) if mask else None
    station = np.abs(grid.x_m - x_station_m) <= max(STATION_HALF_WIDTH_M, step)
    station_columns = np.flatnonzero(station)
    face = (grid.x_m >= x_barrier_m - FACE_BAND_M) & (grid.x_m < x_barrier_m)
    min_run = max(2, int(round(MIN_FRONT_RUN_M / step)))
    grey_scale = 256.0 if source.bit_depth == 16 else 1.0
    led_slice = None if led_roi_px is None else (slice(led_roi_px[1], led_roi_px[1] + led_roi_px[3]),
                                                 slice(led_roi_px[0], led_roi_px[0] + led_roi_px[2]))

    rows: list[tuple[float, ...]] = []
    buffered: list[tuple[int, np.ndarray, float]] = []
    shifts: list[tuple[float, float]] = []
    model = stabiliser = previous = None  # previous: the last frame's material heights
    for index, frame in source.frames():  # every frame checked by the source: size and depth
        if stabiliser is None:
            first = frame
            stabiliser = Stabiliser(frame, geometry, x_view, x_barrier_m, led_roi_px,
                                    _mask_pixels(mask, geometry) if mask else None, BACKGROUND_FRAMES)
        shift = stabiliser.shift(frame, grid.x_m, previous)
        shifts.append(shift)
        led = _led_level(frame, led_slice, shift) if led_slice else np.nan
        rect = grid.rectify(frame, shift)
        if model is None:
            buffered.append((index, rect, led))
            if len(buffered) < BACKGROUND_FRAMES:
                continue
            model = BackgroundModel([r for _, r, _ in buffered], grid.valid, grey_scale, masked)
            pending, buffered = buffered, []
        else:
            pending = [(index, rect, led)]
        for i, r, lv in pending:
            if stabiliser.shaking and not model.jitter_allowed:
                model.allow_jitter(grid.rectify(pixel_gradient(first)))
            rows_of_material, gain, quality = model.foreground(r)
            heights = column_heights(rows_of_material, step)
            previous = heights
            front = _front(grid.x_m, heights, min_run, step)
            depth = float(np.median(surface_heights(r, gain * model.median, rows_of_material, step, station_columns)))
            rows.append((i, front, depth, float(heights[face].max()), quality, gain, lv))
            if on_frame is not None and i == index:  # buffered background frames are not kept
                on_frame(i, frame, grid, material_mask(rows_of_material, len(grid.z_m)), front)
    if model is None:
        raise InputError(file, "", f"only {len(buffered)} frames; at least {BACKGROUND_FRAMES} are needed for the background")
    data = np.array(rows, dtype=float)
    tracks = Tracks(
        index=data[:, 0].astype(int), front_x_m=data[:, 1], depth_station_m=data[:, 2], face_height_m=data[:, 3],
        quality=data[:, 4], gain=data[:, 5], led=None if led_slice is None else data[:, 6], cell_m=step,
        flags=list(source.flags), grid=grid, shift_px=np.array(shifts, dtype=float).reshape(-1, 2),
    )
    if np.hypot(*tracks.shift_px.T).max(initial=0.0) >= FLAG_SHIFT_PX:
        tracks.flags.append("camera_shake")  # registered; the flag says the frames were moved
    # material in the background frames (more than a stray cell or two) means the model is wrong
    if np.any(np.isfinite(tracks.front_x_m[:BACKGROUND_FRAMES])) or np.any(tracks.face_height_m[:BACKGROUND_FRAMES] > 2 * step):
        tracks.flags.append("background_not_empty")
    return tracks


def _led_level(frame: np.ndarray, roi: tuple[slice, slice], shift: tuple[float, float]) -> float:
    """Mean grey level of the LED's region, moved with the frame (to the nearest pixel)."""
    du, dv = (int(round(s)) for s in shift)
    rows, cols = roi
    height, width = rows.stop - rows.start, cols.stop - cols.start
    v0 = min(max(rows.start + dv, 0), frame.shape[0] - height)  # kept inside the frame
    u0 = min(max(cols.start + du, 0), frame.shape[1] - width)
    return float(frame[v0:v0 + height, u0:u0 + width].mean())


def _mask_pixels(mask: list[dict], geometry: BedGeometry) -> np.ndarray:
    """The static mask's polygons as pixels (vertices in bed coordinates mapped to pixels)."""
    import cv2

    rows, cols = geometry.frame_shape
    out = np.zeros((rows, cols), np.uint8)
    for polygon in mask:
        if "px" in polygon:
            uv = np.asarray(polygon["px"], float)
        else:
            xz = np.asarray(polygon["xz_m"], float)
            uv = geometry.to_pixel(xz[:, 0], xz[:, 1]).T
        if uv.ndim == 2 and len(uv) >= 3 and np.isfinite(uv).all():
            cv2.fillPoly(out, [np.rint(np.clip(uv, -1e5, 1e5)).astype(np.int32)], 1)
    return cv2.dilate(out, np.ones((5, 5), np.uint8)).astype(bool)


def _front(x: np.ndarray, heights: np.ndarray, min_run: int, step: float) -> float:
    """Downstream end of the most downstream run of >= min_run material columns, m (NaN if none)."""
    material = heights >= 1.5 * step  # at least two cells
    if not material.any():
        return np.nan
    edges = np.diff(np.concatenate(([0], material.view(np.int8), [0])))
    starts, stops = np.flatnonzero(edges == 1), np.flatnonzero(edges == -1)
    long_runs = stops - starts >= min_run
    if not long_runs.any():
        return np.nan
    last = stops[long_runs][-1] - 1
    return float(x[last])  # the centre of the last, partly covered, material column
