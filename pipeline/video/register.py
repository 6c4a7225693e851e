"""Camera shake: each frame registered to the first by a translation found on static pixels.

A camera on a tripod beside a flume shakes a little while the flow passes (the floor and the
flume vibrate). A pixel or two is enough to break the fixed-camera assumption of the
background model: the bed line and the markers' edges then show as "material", and heights
and positions lose their scale. Each frame's shift relative to the first frame (the one the
markers' pixels were measured on, see the README's Video section) is the peak of a
partly whitened cross-correlation of the first frame and this one (the cross-power spectrum
divided by its magnitude to the power :data:`WHITENING`: between plain correlation, whose
broad peak the window's own shape biases towards zero, and phase correlation, Kuglin & Hines
1975, whose sharp peak locks to whole pixels), located to a fraction of a pixel by a
parabola through the logarithms of the peak and its neighbours (a Gaussian peak's exact
centre). Both frames are seen through the same window of static pixels: those the flow
cannot have reached (see :class:`Stabiliser`), feathered and times a Hann window. A global
peak does not depend on the previous frame's shift; OpenCV's iterative ECC alignment, tried
first, settled up to 0.8 px off once the flow covered the bed line, and
:func:`cv2.phaseCorrelate`'s centroid up to 0.5 px on MJPG frames. The frame is then
rectified at the shifted positions
(:meth:`pipeline.video.segment.BedGrid.rectify`), and the LED is read where it moved.

Shifts below :data:`MIN_SHIFT_PX` are left uncorrected: they move a height by less than a
fifth of a cell, and a still camera keeps its exact rectification. Until a frame has shifted
that much, only every :data:`PROBE_EVERY`-th frame after the background frames is
probed (a shake of a few hertz shows within a few of them), and a probe works on frames
halved in size (a quarter of the pixels): only a probe that finds such a shift is followed
by the full registration. A still camera thus costs a thirty-second of a registration per
frame; a shaking one a registration per frame.
"""
from __future__ import annotations

import numpy as np

from pipeline.video.geometry import BedGeometry

#: Shifts smaller than this are not corrected, px.
MIN_SHIFT_PX = 0.2
#: A run whose largest shift reaches this is flagged ``camera_shake``, px.
FLAG_SHIFT_PX = 0.5
#: Static pixels keep this far from any pixel that can change, px: the smoothing and the
#: feathering reach a pixel or two, and an edge next to the flow (the bed line under it)
#: changes its look.
CLEARANCE_PX = 3
#: Room left around the material seen in the previous frame, m: the surface may rise and the
#: front advance this much in one frame.
SURFACE_MARGIN_M, FRONT_MARGIN_M = 0.01, 0.05
#: Beside the view's upstream end and downstream of the barrier the flow is not tracked (it
#: enters, or passes a slit dam's slits): those pixels above the bed are never used, m.
EDGE_M = 0.02
#: Fewest static pixels for a registration (fewer: the previous frame's shift is kept).
MIN_STATIC_PIXELS = 2000
#: Feathering of the static window's edges, px (Gaussian sigma).
FEATHER_PX = 2.0
#: Smoothing of both frames before correlating, px (Gaussian sigma): sensor noise and JPEG
#: block edges, which are fixed on the sensor, out.
SMOOTH_PX = 1.0
#: The exponent of the spectrum's magnitude the cross-power spectrum is divided by.
WHITENING = 0.8
#: While no frame has shifted by MIN_SHIFT_PX, frames are registered at this interval.
PROBE_EVERY = 8
#: Largest shift searched, px.
MAX_SHIFT_PX = 20


class Stabiliser:
    """The shift of each frame against the first (module docstring).

    Static pixels: all but those that can change, with ``CLEARANCE_PX`` to spare: the material
    the previous frame showed (``SURFACE_MARGIN_M`` above its surface, ``FRONT_MARGIN_M``
    either side along x; up to ``SURFACE_MARGIN_M`` wherever material has been), the strips
    above the bed beside the view's upstream end and downstream of the barrier (``EDGE_M``),
    the sync LED and the static mask.

    Parameters
    ----------
    first : ndarray
        The first frame (2-D, 8 or 16 bit).
    geometry : BedGeometry
    x_view : (float, float), m
        The analysed stretch of bed.
    x_barrier_m : float, m
    led_roi_px : list of int, optional
    masked_px : ndarray of bool, optional
        The user's static mask in pixels (never used: a reflection may flicker).
    every_first : int
        Frames registered whatever their shift (those the background model is built from).
    """

    def __init__(self, first: np.ndarray, geometry: BedGeometry, x_view: tuple[float, float],
                 x_barrier_m: float, led_roi_px: list[int] | None = None, masked_px: np.ndarray | None = None,
                 every_first: int = 0):
        import cv2

        self._cv2 = cv2
        rows, cols = geometry.frame_shape
        changing = np.zeros((rows, cols), bool)
        if led_roi_px is not None:
            lu, lv, lw, lh = led_roi_px
            changing[lv:lv + lh, lu:lu + lw] = True
        if masked_px is not None:
            changing |= masked_px
        template = cv2.GaussianBlur(first.astype(np.float32), (0, 0), SMOOTH_PX)
        self._full = _Level(geometry, x_view, x_barrier_m, changing, template, 1)
        self._half = _Level(geometry, x_view, x_barrier_m, changing, template, 2)  # the probes'
        self._shift = (0.0, 0.0)
        self._seen, self._every_first = 0, every_first  # frames offered; registered in any case
        self.shaking = False  # a frame has shifted by MIN_SHIFT_PX: register every frame
        self._reached = -np.inf  # the most downstream x material has reached, m

    def static(self, x_m: np.ndarray | None = None, heights_m: np.ndarray | None = None, *,
               half: bool = False) -> np.ndarray:
        """The static pixels (uint8) given the material heights of the previous frame (of the
        frame halved in size, for a probe, with ``half``)."""
        level = self._half if half else self._full
        changing = level.changing
        if heights_m is not None and heights_m.size and heights_m.max() > 0:
            from scipy.ndimage import maximum_filter1d

            # where the flow has passed, a film too thin to be seen may be left on the bed
            self._reached = max(self._reached, float(x_m[np.flatnonzero(heights_m > 0)[-1]]))
            step = float(x_m[1] - x_m[0]) if x_m.size > 1 else FRONT_MARGIN_M
            reach = maximum_filter1d(heights_m, size=2 * int(FRONT_MARGIN_M / step) + 1, mode="nearest")
            reach = np.where((reach > 0) | (x_m <= self._reached), reach + SURFACE_MARGIN_M, 0.0)
            surface = np.interp(level.x, x_m, reach, left=reach[0], right=reach[-1])
            changing = changing | (level.above & (level.z < surface))
        return (self._cv2.dilate(changing.view(np.uint8), level.kernel) == 0).view(np.uint8)

    def shift(self, frame: np.ndarray, x_m: np.ndarray | None = None,
              heights_m: np.ndarray | None = None) -> tuple[float, float]:
        """(du, dv), px: the frame shows the first frame's content moved by this much; (0, 0)
        when the shift is below :data:`MIN_SHIFT_PX`. Where no shift can be found (too few
        static pixels, a peak at the search's edge) the previous frame's is kept.

        ``x_m``, ``heights_m``: the previous frame's material heights on the grid's columns
        (:meth:`static`), used only when the frame is probed or registered."""
        cv2 = self._cv2
        self._seen += 1
        if not self.shaking:
            if self._seen > self._every_first and (self._seen - 1) % PROBE_EVERY:
                return 0.0, 0.0
            half = self._half
            image = cv2.GaussianBlur(cv2.resize(frame.astype(np.float32), half.size, interpolation=cv2.INTER_AREA),
                                     (0, 0), SMOOTH_PX / 2)
            probe = half.estimate(image, self.static(x_m, heights_m, half=True))
            if probe is None or np.hypot(*probe) < MIN_SHIFT_PX:
                return 0.0, 0.0
        image = cv2.GaussianBlur(frame.astype(np.float32), (0, 0), SMOOTH_PX)
        found = self._full.estimate(image, self.static(x_m, heights_m))
        if found is not None:
            self._shift = found
        du, dv = self._shift
        if np.hypot(du, dv) < MIN_SHIFT_PX:
            return 0.0, 0.0
        self.shaking = True
        return du, dv


class _Level:
    """The frames at one size (``scale`` full-size pixels per pixel): each pixel's bed
    coordinates, the pixels that always change, the template and the windows."""

    def __init__(self, geometry: BedGeometry, x_view: tuple[float, float], x_barrier_m: float,
                 changing: np.ndarray, template: np.ndarray, scale: int):
        import cv2

        self._cv2, self.scale = cv2, scale
        rows, cols = geometry.frame_shape
        self.size = (max(cols // scale, 1), max(rows // scale, 1))  # (width, height)
        v, u = np.mgrid[0:self.size[1], 0:self.size[0]] * scale + 0.5 * (scale - 1)  # pixel centres
        x, z = geometry.to_bed(u, v)
        self.x, self.z = x.astype(np.float32), z.astype(np.float32)
        self.above = z > 0.0
        if scale > 1:  # a pixel changes when any full-size pixel in it does
            changing = cv2.resize(changing.astype(np.float32), self.size, interpolation=cv2.INTER_AREA) > 0
            template = cv2.resize(template, self.size, interpolation=cv2.INTER_AREA)
        self.changing = changing | (self.above & ((x < x_view[0] + EDGE_M) | (x > x_barrier_m + EDGE_M)))
        clearance = int(np.ceil(CLEARANCE_PX / scale))
        self.kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * clearance + 1,) * 2)
        self.template = template
        self.hann = cv2.createHanningWindow(self.size, cv2.CV_32F)

    def estimate(self, image: np.ndarray, static: np.ndarray) -> tuple[float, float] | None:
        """The shift of ``image`` (smoothed, this size) against the template seen through
        ``static``, in full-size pixels; None when too few pixels are static or no peak."""
        usable = static.view(bool)
        if int(np.count_nonzero(usable)) < MIN_STATIC_PIXELS / self.scale**2:
            return None
        window = self._cv2.GaussianBlur(static.astype(np.float32), (0, 0), FEATHER_PX / self.scale) * self.hann
        a = (self.template - float(self.template[usable].mean())) * window
        b = (image - float(image[usable].mean())) * window
        found = _correlation_peak(a, b, MAX_SHIFT_PX // self.scale)
        return None if found is None else (found[0] * self.scale, found[1] * self.scale)


def _correlation_peak(a: np.ndarray, b: np.ndarray, max_shift: int = MAX_SHIFT_PX) -> tuple[float, float] | None:
    """The shift of ``b`` against ``a`` at the whitened cross-correlation's peak (module
    docstring), or None when the peak lies beyond ``max_shift`` or is not a peak."""
    spectrum = np.fft.rfft2(b) * np.conj(np.fft.rfft2(a))
    spectrum /= np.abs(spectrum) ** WHITENING + 1e-12
    c = np.fft.irfft2(spectrum, s=a.shape)
    c = np.fft.fftshift(c)  # zero shift at the centre
    rows, cols = c.shape
    r0, c0 = rows // 2, cols // 2
    lo_r, lo_c = max(r0 - max_shift, 1), max(c0 - max_shift, 1)
    part = c[lo_r:min(r0 + max_shift + 1, rows - 1), lo_c:min(c0 + max_shift + 1, cols - 1)]
    i, j = np.unravel_index(int(np.argmax(part)), part.shape)
    i, j = i + lo_r, j + lo_c
    if i in (lo_r, lo_r + part.shape[0] - 1) or j in (lo_c, lo_c + part.shape[1] - 1):
        return None  # at the edge of the search: no match within it
    peak = c[i - 1:i + 2, j - 1:j + 2]
    if not peak[1, 1] > 0 or not (peak > 0).all():
        return None
    ln = np.log(peak)
    offsets = []
    for minus, centre, plus in ((ln[1, 0], ln[1, 1], ln[1, 2]), (ln[0, 1], ln[1, 1], ln[2, 1])):
        curvature = minus - 2.0 * centre + plus
        offsets.append(0.5 * (minus - plus) / curvature if curvature < 0 else 0.0)
    return float(j - c0 + offsets[0]), float(i - r0 + offsets[1])
