"""Frontal velocity, approach depth, depth behind the shock and runup from video tracks.

Pure numerics on arrays (README, Reduction definitions); times are DAQ seconds.

* **v** (window rule): the front positions with ``x_b - FIT_FAR_M <= x_f <= x_b - FIT_NEAR_M``
  (the last 0.40 m of the approach, stopping 2 cm short of the face, where the front starts to
  feel the barrier) are fitted by least squares with x_f = a + b t + c t^2; the impact time t_i
  solves x_f(t_i) = x_b and v = b + 2 c t_i, the velocity just before impact. A quadratic, not a
  line, because fronts decelerate on the approach and a line would return the window's mean.
  Frame-to-frame differences are never used. The approach ends where the front first stays
  at the face for ``REACHED_FRAMES`` frames, and frames whose front lies more than
  ``OUTLIER_SIGMAS`` robust sigmas (at least two cells) off the fitted curve are dropped and
  the curve fitted again: a single misread frame (a splash, a residual camera shake) neither
  ends the approach nor bends the fit. With fewer than ``MIN_FIT_FRAMES`` frames in the
  window v is not measured (flag ``no_velocity``).
* **h**: the maximum of the (5-frame median filtered) depth at the station before the reflected
  shock reaches it. The shock is the first record after impact that exceeds by ``SHOCK_RISE``
  (10 %) either everything seen before (an abrupt bore) or the largest depth the station saw up
  to the impact (a gradual backwater, as behind a slit dam, rises by less than 10 % from one
  record to the next; nothing the barrier does can reach the station before the impact); its
  arrival is the foot of that rise (followed back while the depth increases, and for a gradual
  rise back to the last record within ``FOOT_RISE`` (2 %) of the pre-impact depth), so the rise
  itself never counts as approach depth. Without such a rise (flag ``no_shock_detected``) h is
  the maximum over the record.
* **shock depth** h1: the largest filtered depth at the station after the shock arrived (the
  plateau behind the shock, which the momentum model predicts; README, Reduction).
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
#: The front has reached the face once it stays there this many frames.
REACHED_FRAMES = 3
#: A front this many robust sigmas off the fitted approach is a misread frame.
OUTLIER_SIGMAS = 4.0
SHOCK_RISE = 0.10
#: The foot of a slow rise: the last record at most this much above the pre-impact depth.
FOOT_RISE = 0.02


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
    # only the approach: frames before the front reaches the face and stays there
    at_face = np.isfinite(x_front) & (x_front > x_barrier - FIT_NEAR_M)
    stays = np.convolve(at_face.astype(int), np.ones(REACHED_FRAMES, int), mode="valid") == REACHED_FRAMES
    if stays.any():
        ok[int(np.argmax(stays)):] = False
    if int(ok.sum()) < MIN_FIT_FRAMES:
        return np.nan, np.nan, np.nan, (np.nan, np.nan), int(ok.sum())
    for attempt in range(4):  # fit; drop misread frames and fit again (at most three times)
        tt, xx = t[ok], x_front[ok]
        t_ref = tt[-1]  # centre the time axis for a well-conditioned fit
        design = np.vander(tt - t_ref, 3)  # columns: tau^2, tau, 1
        coef, *_ = np.linalg.lstsq(design, xx, rcond=None)
        resid = xx - design @ coef
        outliers = np.abs(resid) > max(OUTLIER_SIGMAS * _robust_sigma(resid), 2.0 * cell_m)
        if attempt == 3 or not outliers.any() or int(ok.sum() - outliers.sum()) < MIN_FIT_FRAMES:
            break
        ok[np.flatnonzero(ok)[outliers]] = False
    n = int(ok.sum())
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
    k = _shock_foot(t, depth, impact, 2 * cell_m) if np.isfinite(impact) else None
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


def _shock_foot(t: np.ndarray, depth: np.ndarray, impact: float, least_m: float) -> int | None:
    """Index of the foot of the reflected shock at the station, or None (module docstring)."""
    before = np.concatenate(([0.0], np.maximum.accumulate(depth)[:-1]))
    after = t > impact
    # an abrupt rise: above everything seen before
    rise = np.flatnonzero(after & (depth > (1 + SHOCK_RISE) * before) & (before > least_m))
    # a gradual one (a backwater): above the depth the station saw up to the impact
    level = float(depth[t <= impact].max()) if np.any(t <= impact) else 0.0
    slow = np.flatnonzero(after & (depth > (1 + SHOCK_RISE) * level)) if level > least_m else np.array([], int)
    if not rise.size and not slow.size:
        return None
    found = int(min(rise[0] if rise.size else len(t), slow[0] if slow.size else len(t)))
    k = found
    while k > 0 and depth[k - 1] < depth[k]:  # back down the rise to its foot
        k -= 1
    if slow.size and found == slow[0]:  # a slow rise is noisy: its foot is where it left the level
        below = np.flatnonzero(depth[:found] <= (1 + FOOT_RISE) * level)
        k = min(k, int(below[-1])) if below.size else k
    return k


def _robust_sigma(residual: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(residual - np.median(residual))))
