"""Flowing material vs background, on a grid rectified to bed coordinates.

Method (chosen because the camera is fixed and the flume is empty before the flow arrives):

1. **Rectify** each frame onto a regular (z, x) grid of the flume's side-wall plane with the
   marker homography (:func:`cv2.remap`), one cell about one source pixel, so that heights and
   positions are read in metres directly and the camera's perspective drops out.
2. **Background model**: the per-cell median of the first frames (before the flow enters the
   view) and, from the same frames, the noise as 1.4826 x the median absolute deviation (a
   robust sigma: Rousseeuw & Croux 1993), smoothed by a local median over neighbouring cells. Thresholds therefore adapt to each video
   and each part of the image; no grey-level constant is tuned to one file.
3. **Illumination**: a global gain per frame, the median ratio frame / background over the
   cells that look like background (two passes), absorbs mains flicker and slow drifts of the
   lighting before differencing.
4. **Foreground**: |frame - gain x background| > ``K_SIGMA`` x sigma (the material may be darker or
   brighter than the wall); or, for a faint flow (a wet or dim flow a few sigmas from the wall),
   the 3x3 mean of the signed difference beyond half that threshold (nine cells average to
   about half a cell's noise) with the cell itself beyond ``WEAK_K`` sigma on the same side,
   where no clearly seen flow is beside it. For a shaking camera each threshold is raised by
   ``JITTER_PX`` x the first frame's gradient in pixels, rectified like a frame (the
   difference a residual misregistration of that much makes at an edge, such as the bed line
   just below the grid's first row: registration, :mod:`pipeline.video.register`, leaves up
   to a few tenths of a pixel on compressed frames), and a cell where that allowance exceeds
   half the noise threshold (an edge's cell) cannot tell material from jitter: it is treated
   as a masked cell (step 5). Then a morphological closing (gaps in the grain texture); in
   each x column only the foreground that reaches down unbroken to the bed is kept: seen from
   the side, a flow on a bed stands on the bed, and noise or splashes above a gap do not.
5. **Static mask** (``video.mask``, :func:`mask_cells`): cells of polygons the user drew over
   the barrier, a reflection or a ruler are never foreground and are left out of the
   illumination gain. A masked band does not cut a column, though: a masked cell takes the
   state of the cell above it, so material seen above a ruler on the bed still stands on the
   bed, and material hidden by the mask alone is not counted.

The result per frame is the height of material above the bed in each x column.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.ndimage import median_filter

from pipeline.errors import ManifestError
from pipeline.video.geometry import BedGeometry

#: a cell is foreground when it differs from the background by more than this many sigmas
K_SIGMA = 5.0
#: a faint flow's cell (step 4) differs from the background by more than this many sigmas
WEAK_K = 3.0
#: sigma floor, grey levels (8-bit scale): a perfectly quiet camera still quantises
SIGMA_FLOOR = 0.75
#: cells over which the per-cell noise estimate is smoothed (a local median)
NOISE_WINDOW = 9
#: residual misregistration of a shaking camera's frames allowed for at edges, px
JITTER_PX = 0.6
#: a cell whose jitter allowance exceeds this share of its noise threshold cannot tell material
#: from jitter (an edge's cell): it takes the state of the nearest cell above that can
UNDECIDED = 0.5
#: cells sampled (evenly) for a frame's illumination gain
GAIN_SAMPLES = 2000


@dataclass
class BedGrid:
    """Cells of the side-wall plane: row i at height ``z_m[i]`` (row 0 on the bed), column j at
    ``x_m[j]``; ``map_u``/``map_v`` hold the source pixel of every cell."""

    x_m: np.ndarray
    z_m: np.ndarray
    step_m: float
    map_u: np.ndarray
    map_v: np.ndarray
    valid: np.ndarray  # cells whose source pixel lies inside the frame
    _fixed_maps: tuple | None = None

    @classmethod
    def covering(cls, geometry: BedGeometry, x_range: tuple[float, float], z_top_m: float, step_m: float) -> BedGrid:
        x = np.arange(x_range[0] + step_m / 2, x_range[1], step_m)
        z = np.arange(step_m / 2, z_top_m, step_m)
        xx, zz = np.meshgrid(x, z)
        u, v = geometry.to_pixel(xx, zz)
        rows, cols = geometry.frame_shape
        valid = (u >= 0) & (u <= cols - 1) & (v >= 0) & (v <= rows - 1)
        return cls(x_m=x, z_m=z, step_m=step_m, map_u=u.astype(np.float32), map_v=v.astype(np.float32), valid=valid)

    def rectify(self, frame: np.ndarray, shift_px: tuple[float, float] = (0.0, 0.0)) -> np.ndarray:
        """The frame resampled on the grid (bilinear), float32; ``shift_px`` (du, dv): where the
        frame's content moved (a shaking camera, :mod:`pipeline.video.register`)."""
        import cv2

        du, dv = shift_px
        if du or dv:
            rect = cv2.remap(frame, self.map_u + np.float32(du), self.map_v + np.float32(dv),
                             interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            return rect.astype(np.float32, copy=False)
        if self._fixed_maps is None:  # OpenCV's fixed-point maps remap about twice as fast
            self._fixed_maps = cv2.convertMaps(self.map_u, self.map_v, cv2.CV_16SC2)
        rect = cv2.remap(frame, *self._fixed_maps, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        return rect.astype(np.float32, copy=False)


class BackgroundModel:
    """Median background and robust per-cell noise from frames showing no flow.

    Parameters
    ----------
    frames : sequence of ndarray
        Rectified frames before the flow arrives (at least 3).
    grey_scale : float
        Grey levels per 8-bit level (256 for 16-bit frames), for the noise floor.
    """

    def __init__(self, frames: list[np.ndarray], valid: np.ndarray, grey_scale: float = 1.0,
                 masked: np.ndarray | None = None):
        self._mask_rows, self._masked = np.array([], dtype=int), None
        if masked is not None and masked.any():
            valid = valid & ~masked  # never foreground, never in the gain
            self._set_masked(masked)
        stack = np.stack(frames)
        self.median = np.median(stack, axis=0)
        mad = np.median(np.abs(stack - self.median), axis=0)
        # a MAD from ~15 frames scatters by ~30 % cell to cell; noise varies slowly across the
        # image, so a local median of the per-cell estimates is both robust and steady
        mad = median_filter(mad, size=NOISE_WINDOW, mode="nearest")
        self.sigma = np.maximum(1.4826 * mad, SIGMA_FLOOR * grey_scale).astype(np.float32)
        self.median = self.median.astype(np.float32)
        # cells outside the frame never count: their threshold is infinite
        self.threshold = np.where(valid, K_SIGMA * self.sigma, np.inf).astype(np.float32)
        self._jitter_threshold = None  # the threshold for registered frames (made when needed)
        self._jitter = np.float32(0.0)  # its allowance for misregistration
        self.valid = valid
        self._valid_count = int(np.count_nonzero(valid))
        self._closing = None
        # the gain is a median: a regular sub-grid of the usable cells gives it as well
        stride = max(1, int(np.sqrt(valid.size / GAIN_SAMPLES)))
        self._sub = (slice(None, None, stride), slice(None, None, stride))
        usable = valid[self._sub] & (self.median[self._sub] > 4 * self.sigma[self._sub])
        self._sub_median = self.median[self._sub][usable]
        self._sub_threshold = self.threshold[self._sub][usable]
        self._sub_usable = usable

    def _set_masked(self, masked: np.ndarray) -> None:
        # rows holding masked cells, top down, below the sentinel row (see foreground)
        self._mask_rows = np.flatnonzero(masked[:-1].any(axis=1))[::-1]
        self._masked = masked

    def gain(self, rect: np.ndarray) -> float:
        """Global illumination factor of a frame relative to the background (robust, 2 passes)."""
        frame = rect[self._sub][self._sub_usable]
        ratio = frame / self._sub_median
        g = float(np.median(ratio))
        quiet = np.abs(frame - g * self._sub_median) < self._sub_threshold
        return float(np.median(ratio[quiet])) if quiet.any() else g

    def allow_jitter(self, edges: np.ndarray) -> None:
        """From now on, frames are registered: allow for their residual misregistration at
        edges (module docstring, step 4). ``edges``: the first frame's gradient magnitude in
        grey levels per pixel, rectified on the grid (:func:`pixel_gradient`)."""
        jitter = (np.float32(JITTER_PX) * edges).astype(np.float32)
        self._jitter, self._jitter_threshold = jitter, (self.threshold + jitter).astype(np.float32)
        undecided = self.valid & (jitter > UNDECIDED * self.threshold)  # an edge's cell: it takes the state above
        self._set_masked(undecided if self._masked is None else (self._masked | undecided))

    @property
    def jitter_allowed(self) -> bool:
        return self._jitter_threshold is not None

    def foreground(self, rect: np.ndarray) -> tuple[np.ndarray, float, float]:
        """Bed material of a rectified frame: per column, the number of cells of material
        reaching down unbroken to the bed; the frame's illumination gain; and a quality in
        [0, 1] (1 minus the share of foreground that is not bed material)."""
        import cv2

        g = self.gain(rect)
        threshold = self.threshold if self._jitter_threshold is None else self._jitter_threshold
        difference = rect - g * self.median
        size = np.abs(difference)
        raw = (size > threshold).view(np.uint8)
        # a faint flow (step 4): the 3x3 mean of the signed difference beyond half the threshold
        # (plus the jitter allowance: a shifted edge's difference does not average out), only
        # where the neighbourhood is faint (beside a clearly seen flow the mean is large, and
        # pooling there would move its edge into the background)
        mean = cv2.blur(difference, (3, 3))
        pooled, base, jitter = np.abs(mean), self.threshold, self._jitter
        faint = ((pooled > 0.5 * base + jitter) & (pooled <= base + jitter) & (mean * difference > 0)
                 & (size > (WEAK_K / K_SIGMA) * base + jitter))
        raw |= faint.view(np.uint8)
        # closing fills the gaps of the grain texture; no opening: it would erase the thin jet
        # that runs up the face, and isolated noise is dropped below by the bed-contact rule
        if self._closing is None:
            self._closing = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (5, 5))
        # top down, a masked cell is what the cell above it is: before the closing (whose gaps
        # it fills should not open at a masked band) and after it
        for i in self._mask_rows:
            np.copyto(raw[i], raw[i + 1], where=self._masked[i])
        closed = cv2.morphologyEx(raw, cv2.MORPH_CLOSE, self._closing)
        closed[-1] = 0  # a sentinel: every column has a first empty cell
        for i in self._mask_rows:
            np.copyto(closed[i], closed[i + 1], where=self._masked[i])
        # bed material: in each column, the foreground that reaches down, unbroken, to the bed
        # (a side view of a flow on a bed); anything above a gap is a splash or noise
        rows = np.argmin(closed, axis=0)
        # quality: 1 minus the share of the foreground area that is not bed material, relative
        # to all foreground or, for an empty view, to 1 % of the region
        total, kept = cv2.countNonZero(closed), int(rows.sum())
        reference = max(total, 0.01 * self._valid_count)
        return rows, g, float(1.0 - (total - kept) / reference)


def pixel_gradient(frame: np.ndarray) -> np.ndarray:
    """Gradient magnitude of a frame, grey levels per pixel (Sobel, float32)."""
    import cv2

    image = frame.astype(np.float32)
    gu = cv2.Sobel(image, cv2.CV_32F, 1, 0, ksize=3) / 8.0
    gv = cv2.Sobel(image, cv2.CV_32F, 0, 1, ksize=3) / 8.0
    return cv2.magnitude(gu, gv)


def mask_cells(grid: BedGrid, polygons: list[dict], frame_shape: tuple[int, int], *,
               file: str, field: str = "video.mask") -> np.ndarray:
    """The grid cells a static mask covers (module docstring, step 5).

    Each polygon is ``{"px": [[u, v], ...]}`` in pixels (every vertex inside the frame, as a
    marker's) or ``{"xz_m": [[x, z], ...]}`` in bed coordinates (it may reach past the view, but
    must overlap it). Cells whose bilinear lookup touches a covered pixel are masked too, so no
    masked pixel leaks into its neighbours.

    Raises
    ------
    ManifestError
        Naming ``field[i]`` (``video.mask[2].px[0]``): a vertex outside the frame, a polygon of
        fewer than 3 vertices, not finite, without area, or wholly outside the view.
    """
    import cv2

    rows, cols = frame_shape
    nz, nx = grid.valid.shape
    in_pixels = np.zeros((rows, cols), np.uint8)
    in_cells = np.zeros((nz, nx), np.uint8)
    for i, polygon in enumerate(polygons):
        keys = [k for k in ("px", "xz_m") if k in polygon]
        if len(keys) != 1:
            raise ManifestError(file, f"{field}[{i}]", "give the polygon as px or as xz_m, not "
                                "both")
        key = keys[0]
        where = f"{field}[{i}].{key}"
        points = np.asarray(polygon[key], dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or len(points) < 3:
            raise ManifestError(file, where, "a polygon needs at least 3 vertices [a, b]")
        if not np.isfinite(points).all():
            raise ManifestError(file, where, "vertices must be finite numbers")
        a, b = points[:, 0], points[:, 1]
        twice_area = abs(np.dot(a, np.roll(b, 1)) - np.dot(b, np.roll(a, 1)))  # the shoelace
        if not twice_area > 1e-9 * np.ptp(a) * np.ptp(b):
            raise ManifestError(file, where, "the polygon has no area (its vertices are on a line)")
        if key == "px":
            outside = np.flatnonzero(~((a >= 0) & (a <= cols - 1) & (b >= 0) & (b <= rows - 1)))
            if outside.size:
                j = int(outside[0])
                raise ManifestError(file, f"{where}[{j}]", f"({a[j]:g}, {b[j]:g}) lies outside "
                                    f"the {cols}x{rows} frame")
            target, uv = in_pixels, points
        else:
            x0, x1 = grid.x_m[0] - grid.step_m / 2, grid.x_m[-1] + grid.step_m / 2
            z0, z1 = grid.z_m[0] - grid.step_m / 2, grid.z_m[-1] + grid.step_m / 2
            if a.max() < x0 or a.min() > x1 or b.max() < z0 or b.min() > z1:
                raise ManifestError(file, where, f"the polygon lies outside the analysed view "
                                    f"(x {x0:.3f}..{x1:.3f} m, z {z0:.3f}..{z1:.3f} m)")
            # the grid is the homography's image of the bed: cell (i, j) is at (x_m[j], z_m[i])
            uv = np.stack([(a - grid.x_m[0]) / grid.step_m, (b - grid.z_m[0]) / grid.step_m], 1)
            target = in_cells
        # sub-pixel vertices (4 fractional bits); integer coordinates are cell centres
        cv2.fillPoly(target, [np.rint(uv * 16).astype(np.int32)], 1, lineType=cv2.LINE_8, shift=4)
    touching = np.ones((3, 3), np.uint8)
    masked = cv2.dilate(in_cells, touching).astype(bool)
    if in_pixels.any():
        in_pixels = cv2.dilate(in_pixels, touching)
        u = np.clip(np.rint(grid.map_u), 0, cols - 1).astype(int)
        v = np.clip(np.rint(grid.map_v), 0, rows - 1).astype(int)
        masked |= in_pixels[v, u].astype(bool)
    return masked


def material_mask(rows: np.ndarray, n_rows: int) -> np.ndarray:
    """The (z, x) mask of the bed material that :meth:`BackgroundModel.foreground` counted."""
    return np.arange(n_rows)[:, None] < rows[None, :]


def column_heights(rows: np.ndarray, step_m: float) -> np.ndarray:
    """Height of the material surface in each column, m, from its count of material cells; 0
    where there is none.

    The surface is put at the centre of the highest material cell: that cell is only partly
    covered (it is foreground once a small part of it is material), so its top edge would
    overestimate the height by about half a cell and its bottom edge underestimate it.
    """
    return np.where(rows > 0, (rows - 0.5) * step_m, 0.0)


def surface_heights(rect: np.ndarray, background: np.ndarray, rows: np.ndarray, step_m: float,
                    columns: np.ndarray) -> np.ndarray:
    """Sub-cell surface heights of the material in ``columns``, m.

    The two cells around the surface (the highest material cell and the one above it) are
    partly covered; their grey levels lie between the background's and the material's, in
    proportion to the covered fraction (a box-filtered edge). The material's level is the
    median of the cells a few rows below the surface, the background's the illumination-
    corrected model. Columns with fewer than ``3`` material cells keep the cell-centre rule.

    Parameters
    ----------
    rect, background : ndarray (z, x)
        The rectified frame and ``gain x`` background median.
    rows : ndarray (x,)
        Bed-connected material cells per column (:meth:`BackgroundModel.foreground`).
    """
    out = column_heights(rows[columns], step_m)
    n_rows = rect.shape[0]
    for i, j in enumerate(columns):
        k = int(rows[j])
        if k < 3 or k >= n_rows - 1:
            continue
        material = float(np.median(rect[max(0, k - 8):k - 1, j]))
        covered = 0.0
        for cell in (k - 1, k):  # the top material cell and the cell above it
            contrast = material - background[cell, j]
            if abs(contrast) > 1e-6:
                covered += float(np.clip((rect[cell, j] - background[cell, j]) / contrast, 0.0, 1.0))
        out[i] = (k - 1 + covered) * step_m
    return out
