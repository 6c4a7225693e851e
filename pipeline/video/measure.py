"""Frontal velocity, approach depth, depth behind the shock and runup from video tracks.

Pure numerics on arrays (DESIGN.md section 6 definitions); times are DAQ seconds.

* **v** (window rule): the front positions with ``x_b - FIT_FAR_M <= x_f <= x_b - FIT_NEAR_M``
  (the last 0.40 m of the approach, stopping 2 cm short of the face, where the front starts to
  feel the barrier) are fitted by least squares with x_f = a + b t + c t^2; the impact time t_i
  solves x_f(t_i) = x_b and v = b + 2 c t_i, the velocity just before impact. A quadratic, not a
  line, because fronts decelerate on the approach and a line would return the window's mean.
  Frame-to-frame differences are never used. With fewer than ``MIN_FIT_FRAMES`` frames in the
  window v is not measured (flag ``no_velocity``).
* **h**: the maximum of the (5-frame median filtered) depth at the station before the reflected
  shock reaches it: the approach record from the front's passage to the shock's foot. For a
  surge whose head is deeper than its body this is the head's depth: P_peak and F'_peak, which
  alpha1 and alpha2 divide, are the loads of the frontal impact, which the head delivers, and
  the paper's approach depth is the depth of the flow arriving at the barrier.
* **Reflected shock** (a change point): nothing the barrier does can reach the station before
  the impact, so the *approach level* is the median filtered depth over the last
  ``LEVEL_WINDOW_S`` (50 ms) up to the impact (frames with material; at least 3). The shock
  has arrived at the first record after the impact from which the depth stays above that
  level by more than ``SHOCK_RISE`` (10 %) of it, ``SHOCK_SIGMAS`` (4) robust sigmas of the
  record's frame-to-frame scatter and two cells, for ``SUSTAIN_S`` (40 ms, at least
  ``SUSTAIN_FRAMES`` frames): a departure sustained over many frames, so an abrupt bore, a
  bore rising over tens of frames and a slow backwater (as behind a slit dam) are all found,
  and a noise burst or a passing grain is not. The level is the body's at impact, not the
  largest depth seen before, so a head deeper than the body does not hide a shock that rises
  from the body. Its arrival is the foot of that rise, the change point: the onset of the
  least-squares fit of a line continued by a rising parabola (a smooth rise starts with no
  extra slope) to the record from the impact to the departure. The line takes the body as it is (thinning, or still rising slowly behind
  a head), so the foot of an abrupt bore, of one rising over tens of frames, and of a backwater
  is found alike; the rise itself never counts as approach depth. Without such a departure (flag ``no_shock_detected``) h is the maximum over the record.
* **shock depth** h1: the largest filtered depth at the station after the shock arrived (the
  plateau behind the shock, which the momentum model predicts; DESIGN.md section 6).
* **runup**: the maximum of the (3-frame median filtered) material height at the face.

Standard uncertainties (linear propagation): v from the fit covariance (residual scatter, at
least the cell size / sqrt(12)) plus the clock's relative uncertainty; heights from the cell
size / sqrt(3) (the surface cell is partly covered: uniform over +-1 cell), the scatter of the
raw series about its filtered one and the markers' reprojection error converted to metres.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import median_filter

FIT_FAR_M = 0.40
FIT_NEAR_M = 0.02
MIN_FIT_FRAMES = 6
#: The reflected shock: a departure above the approach level by this fraction of it ...
SHOCK_RISE = 0.10
#: ... and by this many robust sigmas of the depth record's frame-to-frame scatter ...
SHOCK_SIGMAS = 4.0
#: ... held for this long, s, and at least SUSTAIN_FRAMES frames.
SUSTAIN_S = 0.04
SUSTAIN_FRAMES = 4
#: The approach level: the median depth over this long up to the impact, s (at least 3 frames).
LEVEL_WINDOW_S = 0.05


@dataclass
class VideoMeasurements:
    velocity_m_s: float = np.nan
    velocity_u: float = np.nan
    impact_time_s: float = np.nan
    fit_window_s: tuple[float, float] = (np.nan, np.nan)
    fit_frames: int = 0
    depth_m: float = np.nan
    depth_u: float = np.nan
    depth_time_s: float = np.nan
    shock_arrival_s: float = np.nan
    shock_depth_m: float = np.nan
    shock_depth_u: float = np.nan
    runup_m: float = np.nan
    runup_u: float = np.nan
    runup_time_s: float = np.nan
    flags: list[str] = field(default_factory=list)


def frontal_velocity(t: np.ndarray, x_front: np.ndarray, x_barrier: float, cell_m: float,
                     clock_rel_u: float = 0.0) -> tuple[float, float, float, tuple[float, float], int]:
    """v at impact from a quadratic fit over the window; returns (v, u_v, t_impact, window, n)."""
    ok = np.isfinite(x_front) & (x_front >= x_barrier - FIT_FAR_M) & (x_front <= x_barrier - FIT_NEAR_M)
    # only the approach: frames before the front first reaches the face
    reached = np.flatnonzero(np.isfinite(x_front) & (x_front > x_barrier - FIT_NEAR_M))
    if reached.size:
        ok[reached[0]:] = False
    n = int(ok.sum())
    if n < MIN_FIT_FRAMES:
        return np.nan, np.nan, np.nan, (np.nan, np.nan), n
    tt, xx = t[ok], x_front[ok]
    t_ref = tt[-1]  # centre the time axis for a well-conditioned fit
    with np.errstate(all="ignore"):
        design = np.vander(tt - t_ref, 3)  # columns: tau^2, tau, 1
    if not (np.isfinite(design).all() and np.ptp(tt) > 0):  # frame times no fit can use
        return np.nan, np.nan, np.nan, (np.nan, np.nan), n
    coef, *_ = np.linalg.lstsq(design, xx, rcond=None)
    resid = xx - design @ coef
    sigma2 = max(float(resid @ resid) / max(n - 3, 1), cell_m**2 / 12.0)
    cov = sigma2 * np.linalg.inv(design.T @ design)
    c, b, a = coef
    # impact: a + b tau + c tau^2 = x_b, the root just after the window's end
    roots = np.roots([c, b, a - x_barrier]) if c != 0 else np.array([(x_barrier - a) / b])
    roots = roots[np.isreal(roots)].real
    roots = roots[roots >= -1e-9]
    tau_i = float(roots.min()) if roots.size else 0.0
    v = b + 2 * c * tau_i
    grad = np.array([2 * tau_i, 1.0, 0.0])  # d v / d (c, b, a), at fixed tau_i
    u = float(np.sqrt(grad @ cov @ grad + (v * clock_rel_u) ** 2))
    return float(v), u, float(t_ref + tau_i), (float(tt[0]), float(tt[-1])), n


def measure(t: np.ndarray, x_front: np.ndarray, depth_station: np.ndarray, face_height: np.ndarray,
            *, x_barrier: float, cell_m: float, geometry_u_m: float = 0.0,
            clock_rel_u: float = 0.0) -> VideoMeasurements:
    """All video measurements of a run (see the module docstring for the rules)."""
    out = VideoMeasurements()
    out.velocity_m_s, out.velocity_u, out.impact_time_s, out.fit_window_s, out.fit_frames = frontal_velocity(
        t, x_front, x_barrier, cell_m, clock_rel_u)
    if not np.isfinite(out.velocity_m_s):
        out.flags.append("no_velocity")
    if not np.any(np.nan_to_num(x_front) > x_barrier - FIT_NEAR_M) and not np.any(np.nan_to_num(face_height) > 2 * cell_m):
        out.flags.append("video_ends_before_impact")  # or the flow stopped short of the barrier
    # the surface lies in a partly covered cell whose classification depends on blur and the
    # threshold: uniform over +-1 cell (sigma = cell/sqrt(3)), not just the cell's quantisation
    height_u = np.hypot(cell_m / np.sqrt(3.0), geometry_u_m)

    face = median_filter(np.nan_to_num(face_height), size=3, mode="nearest")
    impact = out.impact_time_s
    if not np.isfinite(impact):  # no front fit: the flow reached the face when material shows there
        at_face = np.flatnonzero(face > 2 * cell_m)
        impact = float(t[at_face[0]]) if at_face.size else np.nan
        out.flags.append("no_impact" if at_face.size == 0 else "impact_from_face")

    depth = median_filter(np.nan_to_num(depth_station), size=5, mode="nearest")
    scatter = _robust_sigma(np.nan_to_num(depth_station) - depth)
    k = _shock_foot(t, depth, impact, 2 * cell_m, scatter) if np.isfinite(impact) else None
    if k is not None:
        out.shock_arrival_s = float(t[k])
        out.depth_m = float(depth[: k + 1].max())
        out.depth_time_s = float(t[int(np.argmax(depth[: k + 1]))])
        out.shock_depth_m = float(depth[k:].max())
        out.shock_depth_u = float(np.hypot(height_u, scatter))
    else:
        out.flags.append("no_shock_detected")
        k = int(np.argmax(depth))
        out.depth_m, out.depth_time_s = float(depth[k]), float(t[k])
    out.depth_u = float(np.hypot(height_u, scatter))
    if not out.depth_m > 0:
        out.flags.append("no_depth")

    k = int(np.argmax(face))
    out.runup_m, out.runup_time_s = float(face[k]), float(t[k])
    out.runup_u = float(np.hypot(height_u, _robust_sigma(np.nan_to_num(face_height) - face)))
    return out


def _shock_foot(t: np.ndarray, depth: np.ndarray, impact: float, least_m: float, sigma: float) -> int | None:
    """Index of the foot of the reflected shock at the station, or None (module docstring).

    ``depth`` is the filtered record, ``least_m`` the smallest depth that counts as material and
    ``sigma`` the robust frame-to-frame scatter of the raw record.
    """
    before = np.flatnonzero(t <= impact)
    if not before.size or before[-1] == len(t) - 1:
        return None
    at_impact = int(before[-1])
    dt = float(np.median(np.diff(t)))
    recent = before[(t[before] >= impact - LEVEL_WINDOW_S) & (depth[before] > least_m)]
    if recent.size < 3:  # a low frame rate: the last three frames with material
        with_material = before[depth[before] > least_m]
        recent = with_material[-3:]
    level = float(np.median(depth[recent])) if recent.size else 0.0
    threshold = level + max(SHOCK_RISE * level, SHOCK_SIGMAS * sigma, least_m)
    sustain = max(SUSTAIN_FRAMES, int(np.ceil(SUSTAIN_S / dt))) if dt > 0 else SUSTAIN_FRAMES
    above = depth > threshold
    above[: at_impact + 1] = False
    # frames from which the depth stays above the threshold for `sustain` frames (near the
    # record's end: for every frame left, at least two)
    n = len(t)
    run = np.zeros(n + 1, dtype=int)
    for i in range(n - 1, at_impact, -1):
        run[i] = run[i + 1] + 1 if above[i] else 0
    need = np.minimum(sustain, n - np.arange(n))
    held = np.flatnonzero(above & (run[:-1] >= need) & (need >= 2))
    if not held.size:
        return None
    found = int(held[0])
    # where the depth left the approach level: the onset of the rise, from the impact to the
    # departure (the rise's early part: later, a bore levels off to its plateau)
    return _onset(t[at_impact:found + 1], depth[at_impact:found + 1], at_impact)


def _onset(t: np.ndarray, y: np.ndarray, offset: int) -> int:
    """Index (``offset`` + position) of the onset of the rise that ends y(t): the sample where a
    line fitted up to it, continued by a rising parabola after it (a smooth rise starts with no
    extra slope), misfits y least in squares; ``offset`` when y is too short to tell."""
    n = len(t)
    best, where = np.inf, offset
    for j in range(1, n - 1):
        tau = t - t[j]
        design = np.column_stack([np.ones(n), tau, np.maximum(tau, 0.0) ** 2])
        if not np.isfinite(design).all():  # frame times no fit can use
            return offset
        coef, _, rank, _ = np.linalg.lstsq(design, y, rcond=None)
        misfit = float(np.sum((design @ coef - y) ** 2))
        if rank == 3 and coef[2] > 0 and misfit < best:
            best, where = misfit, offset + j
    return where


def _robust_sigma(residual: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(residual - np.median(residual))))
