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
* ``shift_u_px``, ``shift_v_px``: the camera's shake, where the scene lies in the frame relative
  to the first frame (:class:`ShakeRegistration`); every frame is rectified through the marker
  homography moved by it, so the flow is measured against the bed, not the image.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from pipeline.errors import InputError
from pipeline.video.frames import FrameSource
from pipeline.video.geometry import BedGeometry
from pipeline.video.segment import (
    BackgroundModel,
    BedGrid,
    column_heights,
    material_mask,
    surface_heights,
)

BACKGROUND_FRAMES = 15
MIN_CELL_M = 1.5e-3
MIN_FRONT_RUN_M = 0.01
STATION_HALF_WIDTH_M = 0.003
FACE_BAND_M = 0.012
#: Camera shake: half size of the patch around each marker that is found again in every frame, px
SHAKE_PATCH_PX = 7
#: ... the largest shake searched, px ...
SHAKE_SEARCH_PX = 6
#: ... the normalised correlation a marker's patch must keep to count (a covered marker does not) ...
SHAKE_MIN_SCORE = 0.7
#: ... and a correlation peak at least this sharp along a direction to fix the shift along it ...
SHAKE_MIN_CURVATURE = 0.02
#: ... and shifts smaller than this are the estimate's own scatter, not shake, px.
SHAKE_DEADBAND_PX = 0.1
#: A video whose scene moved by more than this is flagged ``camera_shake`` (registered), px.
SHAKE_FLAG_PX = 0.5


class ShakeRegistration:
    """Where the scene lies in a frame relative to the first frame, from the painted markers.

    Each marker's neighbourhood (a patch of ``2 SHAKE_PATCH_PX + 1`` px) in the first frame is
    found again in every frame by normalised cross-correlation within ``SHAKE_SEARCH_PX``, to a
    fraction of a pixel (a parabola through the correlation's peak and its neighbours, along u
    and v). Along each direction the frame's shift is the mean of the markers that agree (within
    1 px) with their median, over the markers that still look like themselves (correlation >=
    ``SHAKE_MIN_SCORE``: a marker the flow covers drops out) and fix that direction (a peak
    inside the search and sharp along it: a marker on the bed line fixes v only); with fewer
    than two such markers the last shift is kept. The markers are static and exactly what the geometry
    rests on, so the grid follows the bed whatever the camera does; the flow never reaches most
    of them (the top corners, the ones beyond the barrier).
    """

    def __init__(self, first_frame: np.ndarray, markers_px: list[tuple[float, float]]):
        frame = np.asarray(first_frame, dtype=np.float32)
        rows, cols = frame.shape
        r, s = SHAKE_PATCH_PX, SHAKE_SEARCH_PX
        self.patches: list[tuple[int, int, np.ndarray]] = []
        for u, v in markers_px:
            iu, iv = int(round(u)), int(round(v))
            if iu - r - s < 0 or iv - r - s < 0 or iu + r + s >= cols or iv + r + s >= rows:
                continue
            patch = frame[iv - r:iv + r + 1, iu - r:iu + r + 1].copy()
            if float(patch.std()) > 0:  # a flat patch cannot be found again
                self.patches.append((iu, iv, patch))
        self.last = (0.0, 0.0)

    def shift(self, frame: np.ndarray) -> tuple[float, float]:
        """(du, dv) of the scene in ``frame``, px (0 within :data:`SHAKE_DEADBAND_PX`)."""
        import cv2

        image = np.asarray(frame, dtype=np.float32)
        r, s = SHAKE_PATCH_PX, SHAKE_SEARCH_PX
        along: tuple[list[float], list[float]] = ([], [])
        for iu, iv, patch in self.patches:
            window = image[iv - r - s:iv + r + s + 1, iu - r - s:iu + r + s + 1]
            score = cv2.matchTemplate(window, patch, cv2.TM_CCOEFF_NORMED)
            _, best, _, (bu, bv) = cv2.minMaxLoc(score)
            if not best >= SHAKE_MIN_SCORE:
                continue
            # each direction on its own: a marker on the bed line fixes v, not u (the line slides)
            for axis, (peak, three) in enumerate(((bu, score[bv, bu - 1:bu + 2]), (bv, score[bv - 1:bv + 2, bu]))):
                if 0 < peak < 2 * s and three[0] - 2 * three[1] + three[2] < -SHAKE_MIN_CURVATURE:
                    along[axis].append(peak - s + _vertex(three))
        shift = list(self.last)
        for axis, values in enumerate(along):
            if values:  # the median, then the mean of the markers that agree with it
                values = np.array(values)
                middle = float(np.median(values))
                shift[axis] = float(values[np.abs(values - middle) <= 1.0].mean())
        du, dv = shift
        self.last = (du, dv) if np.hypot(du, dv) > SHAKE_DEADBAND_PX else (0.0, 0.0)
        return self.last


def _vertex(three: np.ndarray) -> float:
    """Offset of a correlation peak from its highest sample, in (-0.5, 0.5), from the samples
    either side: the vertex of a Gaussian through the three (a parabola through their logs;
    less biased than a parabola for a peak a few pixels wide). 0 at a flat top or where a value
    is not positive."""
    if len(three) != 3 or not np.all(np.asarray(three) > 0):
        return 0.0
    a, b, c = (float(np.log(x)) for x in three)
    curvature = a - 2.0 * b + c
    return float(np.clip(0.5 * (a - c) / curvature, -0.5, 0.5)) if curvature < 0 else 0.0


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
    shift_u_px: np.ndarray | None = None
    shift_v_px: np.ndarray | None = None
    flags: list[str] = field(default_factory=list)
    grid: BedGrid | None = None


def analyse(
    source: FrameSource,
    geometry: BedGeometry,
    *,
    x_view: tuple[float, float],
    z_top_m: float,
    x_barrier_m: float,
    x_station_m: float,
    led_roi_px: list[int] | None = None,
    markers_px: list[tuple[float, float]] | None = None,
    file: str = "video",
    on_frame: Callable[..., None] | None = None,
) -> Tracks:
    """Track the flow through every frame of ``source``.

    Parameters
    ----------
    x_view : (float, float), m
        The stretch of bed to analyse (the markers' x range, cut at the barrier face).
    z_top_m : float, m
        Height of the analysed region above the bed.
    markers_px : list of (float, float), optional
        The markers' pixels at the geometry's pose: camera shake is registered on them
        (:class:`ShakeRegistration`); without them frames are taken as still.
    on_frame : callable, optional
        Called as ``on_frame(index, frame, grid, mask, front_x_m)`` for every analysed frame
        after the background frames (debug overlays); ``mask`` is on the rectified ``grid``.
    """
    # one cell per pixel, but none finer than MIN_CELL_M: finer cells tell nothing more about a
    # flow centimetres deep and cost time on large frames
    step = max(1.0 / geometry.pixels_per_metre(x_station_m, 0.5 * z_top_m), MIN_CELL_M)
    grid = BedGrid.covering(geometry, (x_view[0], min(x_view[1], x_barrier_m)), z_top_m, step)
    station = np.abs(grid.x_m - x_station_m) <= max(STATION_HALF_WIDTH_M, step)
    station_columns = np.flatnonzero(station)
    face = (grid.x_m >= x_barrier_m - FACE_BAND_M) & (grid.x_m < x_barrier_m)
    min_run = max(2, int(round(MIN_FRONT_RUN_M / step)))
    grey_scale = 256.0 if source.bit_depth == 16 else 1.0
    led_slice = None if led_roi_px is None else (slice(led_roi_px[1], led_roi_px[1] + led_roi_px[3]),
                                                 slice(led_roi_px[0], led_roi_px[0] + led_roi_px[2]))

    rows: list[tuple[float, ...]] = []
    buffered: list[tuple[int, np.ndarray, float, tuple[float, float]]] = []
    model = None
    shake = None
    for index, frame in source.frames():
        if frame.shape != source.shape:
            raise InputError(file, "", f"frame {index} is {frame.shape[1]}x{frame.shape[0]}, not {source.shape[1]}x{source.shape[0]}")
        led = float(frame[led_slice].mean()) if led_slice else np.nan
        if shake is None and markers_px:
            shake = ShakeRegistration(frame, markers_px)
        shift = shake.shift(frame) if shake is not None else (0.0, 0.0)
        rect = grid.rectify(frame, shift)
        if model is None:
            buffered.append((index, rect, led, shift))
            if len(buffered) < BACKGROUND_FRAMES:
                continue
            model = BackgroundModel([r for _, r, _, _ in buffered], grid.valid, grey_scale)
            pending, buffered = buffered, []
        else:
            pending = [(index, rect, led, shift)]
        for i, r, lv, (du, dv) in pending:
            rows_of_material, gain, quality = model.foreground(r)
            heights = column_heights(rows_of_material, step)
            front = _front(grid.x_m, heights, min_run, step)
            depth = float(np.median(surface_heights(r, gain * model.median, rows_of_material, step, station_columns)))
            rows.append((i, front, depth, float(heights[face].max()), quality, gain, lv, du, dv))
            if on_frame is not None and i == index:  # buffered background frames are not kept
                on_frame(i, frame, grid, material_mask(rows_of_material, len(grid.z_m)), front)
    if model is None:
        raise InputError(file, "", f"only {len(buffered)} frames; at least {BACKGROUND_FRAMES} are needed for the background")
    data = np.array(rows, dtype=float)
    tracks = Tracks(
        index=data[:, 0].astype(int), front_x_m=data[:, 1], depth_station_m=data[:, 2], face_height_m=data[:, 3],
        quality=data[:, 4], gain=data[:, 5], led=None if led_slice is None else data[:, 6], cell_m=step,
        shift_u_px=data[:, 7], shift_v_px=data[:, 8], flags=list(source.flags), grid=grid,
    )
    if np.any(np.hypot(data[:, 7], data[:, 8]) > SHAKE_FLAG_PX):
        tracks.flags.append("camera_shake")
    # material in the background frames (more than a stray cell or two) means the model is wrong
    if np.any(np.isfinite(tracks.front_x_m[:BACKGROUND_FRAMES])) or np.any(tracks.face_height_m[:BACKGROUND_FRAMES] > 2 * step):
        tracks.flags.append("background_not_empty")
    return tracks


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
