"""Synthetic side-view high-speed video of a run: the spatial flow field and the frames it gives.

Numerics only: parameters and arrays in, arrays out, no I/O (the files are written by
:mod:`pipeline.synthetic.campaign`). Times are DAQ times t, s (t = 0 at the trigger step); x is
along the bed from the gate, m; z is normal to the bed, m; pixels are (u, v) = (column, row) with
integer values at pixel centres (the OpenCV convention). ``cv2`` is imported inside the renderer
only, so the flow-field truths need numpy alone.

The flow field :func:`flow_height` extends the 1-D truths of :mod:`pipeline.synthetic.signals`
(front x_f(t), depth h(t) at the station, face height eta_face(t)) to a free surface eta(x, t)
between the gate and the barrier face x_b. With ``t_p(x)`` the front's passage time at x and
``t_sh(x) = t_a + (x_b - x)/s`` the reflected shock's (s the shock speed):

1. surge ``eta_surge(x, t) = h f((t - t_p(x))/tau)^q``, the station's surge shape
   (``f(xi) = xi e^(1-xi)``) carried along the bed by the passage time: 0 downstream of the
   front, a blunt nose (vertical tangent, q < 1) just behind it, the maximum h about
   ``u tau`` behind the front, thinning upstream;
2. reflected shock ``eta_ap = eta_surge + (held(t) - eta_surge) S((t - t_sh(x))/rise)``, S the
   C1 smoothstep, held(t) the plateau h1 draining to the residual deposit as at the station;
3. face blend ``eta = eta_ap(x, t) + w(x) (eta_face(t) - eta_ap(x_b, t))`` with
   ``w(x) = 1 - S((x_b - x)/L)`` (1 at the face, exactly 0 from L upstream on): the face
   excess over the plateau (the runup jet) is added over the last L (a few cm).

Since t_p(x_s) and t_sh(x_s) are the station's passage and shock times and w(x_s) = 0, eta at
the station is :func:`~pipeline.synthetic.signals.approach_depth` exactly; at x_b, w = 1 and eta
is :func:`~pipeline.synthetic.signals.face_height`; before impact eta_face = eta_ap(x_b) = 0, so
the blend leaves the approaching front untouched. The material moves as a plug at the front's
speed (``u0 - d t``, v after impact) and stops where the shock has passed
(:func:`material_speed`, :func:`material_displacement`): the grain texture of the frames is
advected with it.

The camera (:class:`Camera`): a homography from bed (x, z) to pixels, frames exposed at
``t_k = t_cam0 + k / (fps (1 + drift_ppm 1e-6))`` (mid-exposure), an LED lit while the trigger
is high. The renderer (:class:`FrameRenderer`) precomputes each pixel's (x, z) once through the
inverse homography; each frame is a lit backdrop (illumination gradient, wall texture, bed
line, barrier plate), darker textured material where 0 <= z < eta, motion blur over the
exposure, lamp flicker and a slow illumination drift, the LED, and Gaussian sensor noise.
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field

import numpy as np
from scipy import special

from pipeline.synthetic import signals as sg

#: Bed coordinates of the painted markers on the side wall, m: the corners of a rectangle from
#: x = 1.80 to 2.55 m and z = 0 to 0.30 m, and the ends of a line at the depth station.
MARKERS_XZ_M = ((1.80, 0.00), (2.55, 0.00), (2.55, 0.30), (1.80, 0.30), (2.30, 0.00), (2.30, 0.30))
#: Where the four rectangle corners land in a nominal view, as fractions of (width, height):
#: a slight roll (the bed line rises to the right) and keystone (the far end is smaller).
NOMINAL_CORNERS_FRAC = ((0.060, 0.850), (0.940, 0.800), (0.915, 0.135), (0.075, 0.140))

#: Barrier plate thickness drawn downstream of the face x_b, m.
PLATE_THICKNESS_M = 0.012
#: Thickness of the dark bed line below z = 0, m.
BED_LINE_M = 0.004


# --------------------------------------------------------------------------------------------
# Flow field
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FlowField:
    """The run's free surface eta(x, t) between the gate and the barrier face (module docstring).

    Parameters
    ----------
    front : signals.Front
        x_f(t); its ``barrier_x_m`` is the face x_b.
    depth : signals.DepthHistory
        h(t) at the station; its surge shape, shock rise and drainage apply along the bed.
    face : signals.FaceHeight
        Material height at the face.
    station_x_m : float, m
        x_s, where ``depth`` holds; its passage and shock times must be the front's and the
        shock's there.
    shock_speed_m_s : float, m/s
        s, the reflected shock's upstream speed.
    face_blend_m : float, m
        L, over which the face height blends into the approach flow; L < x_b - x_s.
    """

    front: sg.Front
    depth: sg.DepthHistory
    face: sg.FaceHeight
    station_x_m: float
    shock_speed_m_s: float
    face_blend_m: float = 0.04

    def __post_init__(self) -> None:
        if not 0.0 < self.face_blend_m < self.barrier_x_m - self.station_x_m:
            raise ValueError("the face blend must end upstream of the face and downstream of the station")

    @property
    def barrier_x_m(self) -> float:
        """x_b, m."""
        return self.front.barrier_x_m


def passage_times(x_m: np.ndarray, front: sg.Front) -> np.ndarray:
    """t_p(x), s: when the front passes x (0 <= x <= x_b); the vectorised
    :func:`signals.passage_time`, the same expression so the station's value is identical."""
    x = np.asarray(x_m, dtype=float)
    u0, d = front.initial_velocity_m_s, front.deceleration_m_s2
    return 2.0 * x / (u0 + np.sqrt(u0 * u0 - 2.0 * d * x))


def shock_times(x_m: np.ndarray, flow: FlowField) -> np.ndarray:
    """t_sh(x) = t_a + (x_b - x)/s, s: the reflected shock leaves the face at impact t_a (the
    same expression as the station's ``shock_arrival_s``)."""
    x = np.asarray(x_m, dtype=float)
    return flow.front.arrival_time_s + (flow.barrier_x_m - x) / flow.shock_speed_m_s


def _held_depth(t: np.ndarray, depth: sg.DepthHistory) -> np.ndarray:
    """The plateau behind the shock, draining to the residual deposit (as at the station)."""
    drain = sg.smoothstep((t - depth.drain_start_s) / depth.drain_time_s)
    return depth.shock_depth_m - (depth.shock_depth_m - depth.residual_depth_m) * drain


def approach_height(x_m: np.ndarray, t: np.ndarray, flow: FlowField) -> np.ndarray:
    """eta_ap(x, t), m: surge and reflected shock, without the face blend; ``x_m`` and ``t``
    broadcast. Equals :func:`signals.approach_depth` at the station."""
    x = np.asarray(x_m, dtype=float)
    t = np.asarray(t, dtype=float)
    depth = flow.depth
    xi = (t - passage_times(x, flow.front)) / depth.peak_delay_s
    surge = depth.depth_m * sg.unit_hump(xi) ** depth.surge_exponent
    jump = sg.smoothstep((t - shock_times(x, flow)) / depth.shock_rise_s)
    return surge + (_held_depth(t, depth) - surge) * jump


def face_weight(x_m: np.ndarray, flow: FlowField) -> np.ndarray:
    """w(x) = 1 - S((x_b - x)/L): 1 at the face, 0 from L upstream of it on."""
    x = np.asarray(x_m, dtype=float)
    return 1.0 - sg.smoothstep((flow.barrier_x_m - x) / flow.face_blend_m)


def flow_height(x_m: np.ndarray, t: np.ndarray, flow: FlowField) -> np.ndarray:
    """The free surface eta(x, t) normal to the bed, m (module docstring); ``x_m`` and ``t``
    broadcast.

    0 downstream of the front and at x > x_b (nothing is drawn behind the barrier); the
    station's value is :func:`signals.approach_depth`, the face's :func:`signals.face_height`.

    Parameters
    ----------
    x_m : ndarray, m
        Positions along the bed, 0 <= x (values beyond x_b give 0).
    t : ndarray, s
        DAQ times.
    flow : FlowField

    Returns
    -------
    ndarray, m
        >= 0.
    """
    x = np.asarray(x_m, dtype=float)
    t = np.asarray(t, dtype=float)
    xb = flow.barrier_x_m
    xc = np.minimum(x, xb)  # the passage time is not defined beyond the face
    blend = face_weight(xc, flow) * (sg.face_height(t, flow.face) - approach_height(xb, t, flow))
    eta = approach_height(xc, t, flow) + blend
    return np.where(x <= xb, np.maximum(eta, 0.0), 0.0)


def material_speed(x_m: np.ndarray, t: np.ndarray, flow: FlowField) -> np.ndarray:
    """Speed of the material along the bed, m/s: a plug at the front's speed ``u0 - d t``
    (v after impact, the incoming flow), brought to rest as the shock passes (the dead zone).
    0 before the gate opens."""
    x = np.asarray(x_m, dtype=float)
    t = np.asarray(t, dtype=float)
    jump = sg.smoothstep((t - shock_times(x, flow)) / flow.depth.shock_rise_s)
    return _incoming_speed(t, flow.front) * (1.0 - jump)


def _incoming_speed(t: np.ndarray, front: sg.Front) -> np.ndarray:
    tc = np.clip(t, 0.0, front.arrival_time_s)
    return np.where(t >= 0.0, front.initial_velocity_m_s - front.deceleration_m_s2 * tc, 0.0)


def _incoming_displacement(t: np.ndarray, front: sg.Front) -> np.ndarray:
    """D(t) = integral_0^t of the incoming speed: x_f(t), continued at v after impact."""
    t_a = front.arrival_time_s
    return sg.front_position(t, front) + front.velocity_m_s * np.maximum(t - t_a, 0.0)


def material_displacement(x_m: np.ndarray, t: np.ndarray, flow: FlowField) -> np.ndarray:
    """How far the material now at x has moved since the gate opened, m: the time integral of
    :func:`material_speed` along its path.

    Upstream of the shock it is D(t); the shock stops it within ``rise`` after t_sh(x). The
    smoothstep's integral, ``integral_0^y (1 - S) = y - y^3 + y^4/2``, is exact here because the
    incoming speed is constant (v) after impact, when every shock passage happens.
    """
    x = np.asarray(x_m, dtype=float)
    t = np.asarray(t, dtype=float)
    t_sh = shock_times(x, flow)
    rise = flow.depth.shock_rise_s
    y = np.clip((t - t_sh) / rise, 0.0, 1.0)
    t_moving = np.where(t <= t_sh, t, t_sh + rise * (y - y**3 + 0.5 * y**4))
    return _incoming_displacement(t_moving, flow.front)


def track_truth(flow: FlowField, t: np.ndarray) -> dict[str, np.ndarray]:
    """The video tracks' truth at DAQ times t (README, "Video": Tracks).

    Parameters
    ----------
    flow : FlowField
    t : ndarray, s

    Returns
    -------
    dict of str to ndarray
        ``front_x_m`` (x_f, the most downstream material on the bed), ``depth_at_station_m``
        (h(t) at the station) and ``face_height_m`` (material height at the barrier face).
    """
    t = np.asarray(t, dtype=float)
    return {
        "front_x_m": sg.front_position(t, flow.front),
        "depth_at_station_m": sg.approach_depth(t, flow.depth),
        "face_height_m": sg.face_height(t, flow.face),
    }


# --------------------------------------------------------------------------------------------
# Camera geometry and timing
# --------------------------------------------------------------------------------------------


def homography_from_points(xz_m: np.ndarray, px: np.ndarray) -> np.ndarray:
    """The 3x3 homography taking bed (x, z) to pixels (u, v) through four point pairs.

    The direct linear solve with h33 = 1 (an 8x8 system): numpy only, exact for four points.

    Parameters
    ----------
    xz_m : ndarray, shape (4, 2), m
    px : ndarray, shape (4, 2), px

    Returns
    -------
    ndarray, shape (3, 3)
        ``[u, v, 1] ~ H [x, z, 1]``.
    """
    a, b = [], []
    for (x, z), (u, v) in zip(np.asarray(xz_m, float), np.asarray(px, float), strict=True):
        a.append([x, z, 1.0, 0.0, 0.0, 0.0, -u * x, -u * z])
        a.append([0.0, 0.0, 0.0, x, z, 1.0, -v * x, -v * z])
        b += [u, v]
    h = np.linalg.solve(np.array(a), np.array(b))
    return np.append(h, 1.0).reshape(3, 3)


def apply_homography(homography: np.ndarray, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(a, b) mapped by a homography, with the projective division; arrays broadcast.

    ``apply_homography(H, x, z)`` gives pixels (u, v); ``apply_homography(inv(H), u, v)`` bed
    coordinates (x, z), m.
    """
    H = np.asarray(homography, dtype=float)
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    w = H[2, 0] * a + H[2, 1] * b + H[2, 2]
    return (H[0, 0] * a + H[0, 1] * b + H[0, 2]) / w, (H[1, 0] * a + H[1, 1] * b + H[1, 2]) / w


def local_scale_px_per_m(homography: np.ndarray, x_m: float, z_m: float) -> tuple[float, float]:
    """Pixels per metre along the bed (x) and normal to it (z) at a bed point: the lengths of
    the homography's Jacobian columns there (central differences over 1 mm)."""
    step = 5e-4
    u, v = apply_homography(homography, [x_m + step, x_m - step, x_m, x_m], [z_m, z_m, z_m + step, z_m - step])
    along_x = np.hypot(u[0] - u[1], v[0] - v[1]) / (2 * step)
    along_z = np.hypot(u[2] - u[3], v[2] - v[3]) / (2 * step)
    return float(along_x), float(along_z)


@dataclass(frozen=True)
class Camera:
    """The side-view camera of a run.

    Parameters
    ----------
    width_px, height_px : int, px
        Frame size.
    homography : tuple of tuple of float
        3x3, bed (x, z) in m -> pixel (u, v).
    fps_nominal : float, Hz
        The frame rate the camera is set to (the manifest's ``fps``).
    drift_ppm : float, 1e-6
        Its clock's error: the true rate is ``fps_nominal (1 + drift_ppm 1e-6)`` in DAQ time.
    t0_s : float, s
        DAQ time of frame 0 (mid-exposure); < 0, the camera is started before the trigger.
    n_frames : int
    exposure_s : float, s
        Shutter time; motion blur and the LED's partial frames follow from it.
    led_roi_px : tuple of int
        (u, v, w, h) of the LED housing; the LED is lit while the trigger is high.
    trigger_high_s : tuple of float, s
        (rise, fall) of the DAQ trigger pulse.
    flicker_amplitude : float, -
        Relative amplitude of the lamp's flicker (mains: twice the mains frequency).
    flicker_hz : float, Hz
    flicker_phase_rad : float, rad
    illumination_drift_per_s : float, 1/s
        Slow relative drift of the lamp brightness (warming up).
    noise_dn : float, DN
        Standard deviation of the Gaussian sensor noise on the 8-bit scale.
    shake_px : float, px
        Amplitude of a slow camera shake (:func:`shake_offsets`); 0 for a still camera.
    shake_hz : float, Hz
    shake_phase_rad : tuple of float, rad
        Phases of the shake's u and v components.
    """

    width_px: int
    height_px: int
    homography: tuple[tuple[float, float, float], ...]
    fps_nominal: float
    drift_ppm: float
    t0_s: float
    n_frames: int
    exposure_s: float
    led_roi_px: tuple[int, int, int, int]
    trigger_high_s: tuple[float, float]
    flicker_amplitude: float = 0.03
    flicker_hz: float = 100.0
    flicker_phase_rad: float = 0.0
    illumination_drift_per_s: float = 0.0
    noise_dn: float = 2.0
    shake_px: float = 0.0
    shake_hz: float = 0.0
    shake_phase_rad: tuple[float, float] = (0.0, 0.0)

    @property
    def fps_true(self) -> float:
        """The frame rate in DAQ time, Hz."""
        return self.fps_nominal * (1.0 + self.drift_ppm * 1e-6)

    @property
    def matrix(self) -> np.ndarray:
        """The homography as a 3x3 array."""
        return np.array(self.homography, dtype=float)

    def markers(self, xz_m=MARKERS_XZ_M) -> list[dict[str, list[float]]]:
        """Marker entries ``{"px": [u, v], "xz_m": [x, z]}`` (README, input contract): the bed
        points and their exact pixels, rounded to 0.01 px (sub-pixel centroids)."""
        xz = np.asarray(xz_m, dtype=float)
        u, v = apply_homography(self.matrix, xz[:, 0], xz[:, 1])
        return [{"px": [round(float(a), 2), round(float(b), 2)], "xz_m": [float(x), float(z)]}
                for a, b, (x, z) in zip(u, v, xz, strict=True)]


def frame_times(camera: Camera) -> np.ndarray:
    """DAQ time of each frame's mid-exposure, s: ``t0 + k / (fps (1 + drift))``."""
    return camera.t0_s + np.arange(camera.n_frames) / camera.fps_true


def shake_offsets(t: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray]:
    """Image shift of each exposure from a shaking camera, px (u, v): the whole scene moves by
    ``A (sin(w tau + p_u) - sin p_u)`` along u and ``0.6 A (sin(1.37 w tau + p_v) - sin p_v)``
    along v, tau = t - t0, w = 2 pi shake_hz. Frame 0 is unshifted: its pixels are where the
    markers were measured (as a lab clicks them on the first frame)."""
    tau = np.asarray(t, dtype=float) - camera.t0_s
    omega, (pu, pv), a = 2.0 * np.pi * camera.shake_hz, camera.shake_phase_rad, camera.shake_px
    return (a * (np.sin(omega * tau + pu) - np.sin(pu)),
            0.6 * a * (np.sin(1.37 * omega * tau + pv) - np.sin(pv)))


def led_fraction(t: np.ndarray, camera: Camera) -> np.ndarray:
    """Fraction of each exposure ``[t - T/2, t + T/2]`` during which the trigger is high, -:
    1 for frames wholly inside the pulse, 0 outside, between for the frame that straddles an
    edge."""
    t = np.asarray(t, dtype=float)
    rise, fall = camera.trigger_high_s
    start, end = t - 0.5 * camera.exposure_s, t + 0.5 * camera.exposure_s
    share = np.clip((np.minimum(end, fall) - np.maximum(start, rise)) / camera.exposure_s, 0.0, 1.0)
    return np.where((start >= rise) & (end <= fall), 1.0, share)  # exactly 1, free of rounding


def lamp_factor(t: np.ndarray, camera: Camera) -> np.ndarray:
    """Relative lamp brightness seen in each exposure, -: the flicker
    ``1 + a cos(2 pi f t + phi)`` averaged over the shutter time (a sinc factor), times the slow
    drift ``1 + r (t - t0)``."""
    t = np.asarray(t, dtype=float)
    omega = 2.0 * np.pi * camera.flicker_hz
    averaging = np.sinc(camera.flicker_hz * camera.exposure_s)  # numpy's sinc is sin(pi x)/(pi x)
    flicker = 1.0 + camera.flicker_amplitude * averaging * np.cos(omega * t + camera.flicker_phase_rad)
    return flicker * (1.0 + camera.illumination_drift_per_s * (t - camera.t0_s))


def view_x_range_m(camera: Camera) -> tuple[float, float]:
    """The x range of the bed line (z = 0) inside the frame, m (to 1 mm)."""
    x = np.linspace(0.5, 4.0, 3501)
    u, v = apply_homography(camera.matrix, x, np.zeros_like(x))
    inside = (u >= 0) & (u <= camera.width_px - 1) & (v >= 0) & (v <= camera.height_px - 1)
    return float(x[inside].min()), float(x[inside].max())


# --------------------------------------------------------------------------------------------
# Rendering
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Look:
    """Brightness levels of the scene on the 8-bit scale (DN) before noise, and texture scales.

    The backdrop is bright with a mild texture; the material is darker with a stronger grain
    texture; the flume structure below the bed is about as dark as the material, so a global
    threshold does not separate them but a background model does.
    """

    backdrop_dn: float = 200.0
    backdrop_texture: float = 0.03  # relative std of the wall texture
    backdrop_texture_m: float = 0.008  # its correlation length
    vignette: float = 0.22  # relative fall-off to the frame corners
    gradient: float = 0.12  # relative left-right illumination ramp (signed)
    structure_dn: float = 75.0  # the flume structure below the bed
    bed_line_dn: float = 35.0
    plate_dn: float = 45.0
    marker_dn: float = 60.0
    material_dn: float = 85.0
    grain_contrast_dn: float = 32.0
    grain_m: float = 0.0015  # correlation length of the grain texture (grains of a few mm)
    texel_m: float = 0.001
    led_off_dn: float = 30.0
    led_on_dn: float = 245.0


@dataclass
class FrameRenderer:
    """Renders the frames of a run (vectorised numpy; cv2 for the bilinear lookups).

    Construction precomputes, once: each pixel's bed (x, z) through the inverse homography and
    its footprint (for anti-aliased edges), the static lit scene, the grain texture canvas in
    bed coordinates (x - displacement, z), and each pixel's place on a 1-D grid in x on which
    the flow is evaluated per frame. A frame then looks the 1-D fields up at every pixel of
    the window that can hold material (the rows from the bed to the highest free surface, the
    columns up to the front), and mixes material and backdrop by the pixel's coverage.

    Parameters
    ----------
    flow : FlowField
    camera : Camera
    look : Look
    barrier_height_m : float, m
        Height of the barrier plate drawn at the face.
    seed : tuple of int
        Entropy of the run's appearance (``SeedSequence([*seed, 0])``) and of frame k's sensor
        noise (``SeedSequence([*seed, 1, k])``): a frame does not depend on which others were
        rendered before it.
    """

    flow: FlowField
    camera: Camera
    look: Look = field(default_factory=Look)
    barrier_height_m: float = 0.30
    seed: tuple[int, ...] = (0,)

    #: spacing of the 1-D grid in x on which the flow is evaluated, m (a few per pixel)
    GRID_STEP_M = 0.0005

    def __post_init__(self) -> None:
        import cv2  # the renderer needs OpenCV; the flow-field truths do not

        self._cv2 = cv2
        cam, look = self.camera, self.look
        v, u = np.mgrid[0:cam.height_px, 0:cam.width_px].astype(float)
        inverse = np.linalg.inv(cam.matrix)
        x, z = apply_homography(inverse, u, v)
        # a pixel's footprint on the bed axes, from half-pixel differences of the inverse map
        (xr, zr), (xl, zl) = apply_homography(inverse, u + 0.5, v), apply_homography(inverse, u - 0.5, v)
        (xd, zd), (xt, zt) = apply_homography(inverse, u, v + 0.5), apply_homography(inverse, u, v - 0.5)
        dx = np.abs(xr - xl) + np.abs(xd - xt)
        dz = np.abs(zr - zl) + np.abs(zd - zt)
        self._x, self._z = x.astype(np.float32), z.astype(np.float32)
        self._dx, self._dz = dx.astype(np.float32), dz.astype(np.float32)
        rng = np.random.default_rng(np.random.SeedSequence([*self.seed, 0]))

        xb = self.flow.barrier_x_m
        # where material can be: above the bed, upstream of the face (anti-aliased edges)
        self._flow_region = (_cover(z, dz) * _cover(xb - x, dx)).astype(np.float32)
        in_flow = self._flow_region > 0
        self._x_lo = float(x[in_flow].min()) if in_flow.any() else xb
        # per row and column bounds, for the window that can hold material at a given time
        self._row_zmin, self._row_zmax = (z - dz).min(axis=1), (z + dz).max(axis=1)
        self._col_xmin = (x - dx).min(axis=0)

        step = self.GRID_STEP_M
        self._grid_x = np.append(np.arange(self._x_lo - 4 * step, xb, step), xb)
        self._grid_map = ((np.clip(x, self._grid_x[0], xb) - self._grid_x[0]) / step).astype(np.float32)

        self._illumination = self._illumination_field(u, v, rng).astype(np.float32)
        self._background = (self._illumination * self._static_scene(x, z, dx, dz, rng)).astype(np.float32)

        # grain texture canvas over xi = x - displacement: the view less the largest
        # displacement of the record, 0 <= z <= 0.34 m
        times = frame_times(cam)
        t_end = float(times[-1]) if cam.n_frames else 0.0
        disp_max = float(_incoming_displacement(np.array(max(t_end, 0.0)), self.flow.front))
        self._xi0 = self._x_lo - disp_max - 0.05
        xi1 = float(x[in_flow].max()) + 0.05 if in_flow.any() else xb
        texel = look.texel_m
        canvas = rng.standard_normal((int(0.34 / texel) + 2, int((xi1 - self._xi0) / texel) + 2)).astype(np.float32)
        canvas = cv2.GaussianBlur(canvas, (0, 0), look.grain_m / texel)
        self._texture = np.tanh(1.5 * canvas / canvas.std()).astype(np.float32)  # bright and dark grains
        self._tex_y = (np.clip(z, 0.0, 0.34) / texel).astype(np.float32)
        # the deposit's own texture at rest: another stretch of the canvas, looked up at x
        self._deposit_texture = cv2.remap(self._texture, ((x - self._x_lo) / texel).astype(np.float32), self._tex_y,
                                          cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)

        self._times = times
        self._led = led_fraction(times, cam)
        self._lamp = lamp_factor(times, cam)
        lu, lv, lw, lh = cam.led_roi_px
        self._led_housing = (slice(lv, lv + lh), slice(lu, lu + lw))
        self._led_light = (slice(lv + 2, lv + lh - 2), slice(lu + 2, lu + lw - 2))
        self._front_entry_s = float(passage_times(np.array(self._x_lo), self.flow.front))

    # ----------------------------------------------------------------------------------------

    def _illumination_field(self, u: np.ndarray, v: np.ndarray, rng: np.random.Generator) -> np.ndarray:
        """A smooth relative illumination: vignetting about a seeded centre, a left-right ramp."""
        look, cam = self.look, self.camera
        cu, cv = cam.width_px * rng.uniform(0.35, 0.65), cam.height_px * rng.uniform(0.2, 0.8)
        r2 = ((u - cu) ** 2 + (v - cv) ** 2) / (0.5 * cam.width_px) ** 2
        ramp = look.gradient * rng.choice([-1.0, 1.0]) * (u / cam.width_px - 0.5)
        return (1.0 - look.vignette * r2) * (1.0 + ramp)

    def _static_scene(self, x, z, dx, dz, rng: np.random.Generator) -> np.ndarray:
        """The unlit static scene, DN: the textured backdrop, the flume structure below the bed,
        the bed line, the barrier plate and the marker dots, with anti-aliased edges."""
        cv2, look = self._cv2, self.look
        xb = self.flow.barrier_x_m
        wall = cv2.GaussianBlur(rng.standard_normal(x.shape).astype(np.float32), (0, 0),
                                look.backdrop_texture_m / float(np.median(dx)))
        wall *= look.backdrop_texture / max(float(wall.std()), 1e-12)
        structure = _cover(-BED_LINE_M - z, dz)
        bed_line = _cover(-z, dz) - structure
        scene = look.backdrop_dn * (1.0 + wall) * (1.0 - structure - bed_line)
        scene += structure * look.structure_dn * (1.0 + 0.5 * wall) + bed_line * look.bed_line_dn
        plate = _cover(x - xb, dx) * _cover(xb + PLATE_THICKNESS_M - x, dx) * _cover(self.barrier_height_m - z, dz)
        plate *= _cover(z, dz)
        scene += plate * (look.plate_dn - scene)
        for mx, mz in MARKERS_XZ_M:  # painted dots, 6 mm across, at the markers
            dot = _cover(0.003 - np.hypot(x - mx, z - mz), 0.5 * (dx + dz))
            scene += dot * (look.marker_dn - scene)
        return scene

    # ----------------------------------------------------------------------------------------

    @property
    def times(self) -> np.ndarray:
        """DAQ time of each frame, s (:func:`frame_times`)."""
        return self._times

    def material_window(self, t: float) -> tuple[slice, slice] | None:
        """The pixel window (rows, columns) that can hold material at DAQ time t: from the bed
        up to the highest free surface, up to the front; ``None`` while none is in view."""
        if t < self._front_entry_s:
            return None
        z_top = float(flow_height(self._grid_x, t, self.flow).max())
        x_front = float(sg.front_position(np.array(t), self.flow.front))
        rows = np.flatnonzero((self._row_zmin < z_top) & (self._row_zmax > 0.0))
        cols = np.flatnonzero(self._col_xmin < x_front)
        if z_top <= 0.0 or not rows.size or not cols.size:
            return None
        return slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1)

    def material_state(self, t: float) -> tuple[tuple[slice, slice], dict[str, np.ndarray]] | None:
        """Per-pixel material state in :meth:`material_window` at DAQ time t.

        Returns
        -------
        window : tuple of slice
        state : dict of str to ndarray
            ``coverage`` (share of the pixel covered by material, 0..1), ``displacement``
            (:func:`material_displacement`, m), ``speed`` (:func:`material_speed`, m/s),
            ``stopped`` (0 flowing .. 1 at rest behind the shock), over the window.
        """
        window = self.material_window(t)
        if window is None:
            return None
        cv2, grid, flow = self._cv2, self._grid_x, self.flow
        fields = np.stack([
            flow_height(grid, t, flow),
            material_displacement(grid, t, flow),
            material_speed(grid, t, flow),
            sg.smoothstep((t - shock_times(grid, flow)) / flow.depth.shock_rise_s),
        ], axis=-1).astype(np.float32)[None]
        grid_map = np.ascontiguousarray(self._grid_map[window])
        # bilinear lookup of the four 1-D fields at every pixel's x, in one call
        per_pixel = cv2.remap(fields, grid_map, np.zeros_like(grid_map), cv2.INTER_LINEAR,
                              borderMode=cv2.BORDER_REPLICATE)
        eta, displacement, speed, stopped = np.moveaxis(per_pixel, -1, 0)
        x, z = self._x[window], self._z[window]
        x_front = np.float32(sg.front_position(np.array(t), flow.front))
        coverage = _cover(eta - z, self._dz[window]) * _cover(x_front - x, self._dx[window])
        coverage *= self._flow_region[window]
        return window, {"coverage": coverage, "displacement": displacement, "speed": speed, "stopped": stopped}

    def render(self, k: int, noise: bool = True) -> np.ndarray:
        """Frame k as float32 DN on the 8-bit scale, before quantisation.

        Parameters
        ----------
        k : int
            Frame number, 0-based.
        noise : bool
            Add the Gaussian sensor noise.

        Returns
        -------
        ndarray, float32, shape (height_px, width_px)
        """
        cv2, look, cam = self._cv2, self.look, self.camera
        image = self._background.copy()
        material = self.material_state(float(self._times[k]))
        if material is not None:
            window, state = material
            map_x = (self._x[window] - state["displacement"] - np.float32(self._xi0)) / np.float32(look.texel_m)
            map_y = np.ascontiguousarray(self._tex_y[window])
            # motion blur: the texture averaged over the path of the exposure (three samples)
            path = state["speed"] * np.float32(cam.exposure_s / (3.0 * look.texel_m))
            texture = sum(cv2.remap(self._texture, map_x + s * path, map_y, cv2.INTER_LINEAR,
                                    borderMode=cv2.BORDER_REFLECT) for s in (-1.0, 0.0, 1.0)) / np.float32(3.0)
            # behind the shock the deposit shows a texture of its own, at rest (a cross-fade over
            # the shock's rise), rather than the incoming texture squeezed by 1 + v/s
            texture += state["stopped"] * (self._deposit_texture[window] - texture)
            grains = self._illumination[window] * (np.float32(look.material_dn) + np.float32(look.grain_contrast_dn) * texture)
            part = image[window]
            part += state["coverage"] * (grains - part)
        image *= np.float32(self._lamp[k])
        image[self._led_housing] = look.led_off_dn  # the LED is DC-driven: no lamp flicker
        image[self._led_light] = look.led_off_dn + (look.led_on_dn - look.led_off_dn) * self._led[k]
        if cam.shake_px > 0:  # the whole scene (LED included) moves on the sensor
            du, dv = shake_offsets(self._times[k], cam)
            image = cv2.warpAffine(image, np.float32([[1, 0, du], [0, 1, dv]]), (cam.width_px, cam.height_px),
                                   flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        if noise and cam.noise_dn > 0:
            rng = np.random.default_rng(np.random.SeedSequence([*self.seed, 1, k]))
            # Gaussian noise by table lookup of 16-bit uniform integers: a few times faster than
            # numpy's normal sampler, which would dominate the frame's cost
            draws = np.frombuffer(rng.bytes(2 * image.size), dtype=np.uint16).reshape(image.shape)
            image += np.float32(cam.noise_dn) * _normal_table()[draws]
        return image

    def frame_u8(self, k: int, noise: bool = True) -> np.ndarray:
        """Frame k, 8-bit grey."""
        image = self.render(k, noise)
        return np.clip(np.rint(image, out=image), 0, 255, out=image).astype(np.uint8)

    def frame_u16(self, k: int, noise: bool = True) -> np.ndarray:
        """Frame k, 16-bit grey from a 12-bit sensor, MSB-aligned: ``16 round(16 DN)`` (about
        256 times the 8-bit scale; the low 4 bits are 0, as in a 12-bit camera's 16-bit TIFFs)."""
        image = self.render(k, noise) * np.float32(16.0)
        return (np.clip(np.rint(image, out=image), 0, 4095, out=image) * 16).astype(np.uint16)


@functools.cache
def _normal_table() -> np.ndarray:
    """The standard normal's quantiles at the centres of 65536 equal-probability bins, scaled to
    unit variance: a 16-bit uniform integer looked up here is Gaussian (tails cut at 4.3 sigma)."""
    q = special.ndtri((np.arange(65536) + 0.5) / 65536.0)
    return (q / q.std()).astype(np.float32)


def _cover(distance: np.ndarray, size: np.ndarray) -> np.ndarray:
    """Share of a pixel inside an edge at a signed distance (positive inside) for a pixel of
    that size along the edge normal: a linear ramp over one pixel."""
    return np.clip(0.5 + distance / size, 0.0, 1.0)
