"""Impact quantities from the barrier and basal sensor records: arrival, P_peak, p(z, t), F'(t),
F'_peak, the static load and the pore-pressure ratio.

Numerics only: arrays in, numbers and arrays out; this module never opens a file.
Pressures in Pa, heights in m (normal to the bed, from the bed), times in s, F' in N/m.

Rules (README, Reduction)
--------------------------------------------
* **Arrival** :func:`arrival_time`: the first time after the trigger (t >= 0) that the filtered
  lowest barrier sensor exceeds ``max(ARRIVAL_SIGMAS * noise, ARRIVAL_FRACTION * its maximum)``
  (5 sigma of its pre-trigger noise, 2 % of its maximum), interpolated linearly between the
  two samples that straddle the threshold. It is the arrival *at that sensor*: on the example
  1-2 ms after the front reaches the face, the time the material takes to cover it.
* **P_peak** :func:`frontal_peak`: "the frontal-impact peak of the lowest barrier pressure
  sensor" (README, Reduction; paper section 3.1: "P_peak can be detected by force sensors
  positioned at the bottom of the dam"): the maximum of the filtered lowest sensor within
  ``FRONTAL_WINDOW_S`` (20 ms) after the arrival, refined by a parabola through the highest
  sample and its neighbours (uniform sampling only). The frontal spike of a flume-scale surge
  rises in a few ms; 20 ms holds it with margin but not the following flow's load, which
  peaks ~0.1 s later. Flags: ``no_clear_frontal_peak`` when the maximum sits at the window's
  end (still rising) or the record's maximum after the window is higher;
  ``sensor_saturated`` when the raw record's maximum in the window is a flat top (at least
  ``SATURATION_SAMPLES`` consecutive samples, and ``SATURATION_MIN_S`` = 1 ms, equal to it);
  every other barrier sensor is checked likewise over its record after the trigger.
* **Pressure profile** p(z, t) :func:`force_per_width` over the sensors' centre heights
  z_1 < ... < z_n, at every sample. A sensor whose filtered reading is below its load
  threshold (``LOAD_SIGMAS`` times its filtered noise, at least ``LOAD_FLOOR_FRACTION`` of the
  largest pressure on the face) is *not loaded* and counts as zero. With k the highest loaded
  sensor:

  - between sensors: linear (trapezoid) up to z_k;
  - below z_1: the line through the two lowest sensors extended to the bed, clipped at >= 0;
  - above z_k: the line through sensors k-1 and k extended down to zero, cut at z_(k+1)
    (that sensor reads below its threshold, so what acts above it is negligible; cutting
    rather than forcing the line to zero there keeps a load just below the threshold, e.g.
    a low deposit's, from being lost); if the pressure does not fall from k-1 to k it falls
    linearly to zero at z_(k+1); if k is the top sensor and the pressure does not fall, to
    zero at the video's face height eta(t) when known, else one sensor spacing above z_k
    (rule ``top_assumed``, flag ``profile_top_assumed`` at the peak);
  - everything is clipped at the barrier height H (nothing acts above the crest).
  - only the lowest sensor loaded (k = 1): a linear profile through p_1 vanishing at the
    video's face height eta(t) (kept within [min(2 z_1, z_2), z_2]: a face just above the
    sensor would extrapolate to an unbounded bed pressure) when known; otherwise at the midpoint
    (z_1 + z_2)/2 (rule ``single_assumed``); a run with a single barrier sensor and no face
    height has no F'. F'_peak resting on these is flagged ``profile_single_sensor``.

  The rule is exact for a profile that is linear in z and vanishes at the free surface, as
  the example campaign's p = p0 max(0, 1 - z/eta) (truth.json ``pressure_profile``), whenever
  two sensors are loaded.
* **F'(t)** = integral_0^H p(z, t) dz (README, Reduction; paper section 3.1: "calculated by
  integrating the impact pressure along the dam height"); **F'_peak** its maximum in time
  after the arrival :func:`force_peak`: the vertex of a least-squares parabola through F'(t)
  within ``FORCE_FIT_HALF_WIDTH_S`` (10 ms) of its highest sample, the half-width halved
  until the parabola falls by less than ``FORCE_FIT_MAX_DROP`` (5 %) across it (a narrow
  peak keeps a narrow fit; at 3 samples it is the 3-point parabola). Why: the extrapolation
  above the highest sensor amplifies sensor noise, and the plain maximum of a noisy broad
  peak is biased upward by about two noise standard deviations (+0.3 to +2.3 % on the noisy
  example campaign); the fit removes that bias (within +-0.5 %) and changes a noise-free
  peak by < 0.01 %.
* **Static load** :func:`static_load`: F' of the sensors' mean readings over the last
  ``STATIC_WINDOW_S`` (0.5 s) of the record (the profile rule applied to the means, with load
  thresholds for the means' noise), when that window starts at least ``STATIC_MIN_DELAY_S``
  (1 s) after the arrival (else none, flag ``static_not_settled``); also flagged when the
  loads of the window's two halves differ by more than ``STATIC_DRIFT_REL`` (5 %). The
  example's deposits have settled to < 1e-6 of their final load 1.5 s after impact; its
  records run 2.3-2.8 s after impact.
* **Pore-pressure ratio** :func:`pore_pressure_ratio`: u/sigma of a pore-pressure and a
  basal-normal sensor at the same x (the paper's basal pore-fluid pressure and total basal
  normal stress), where sigma exceeds its threshold (5 sigma of noise, 5 % of its maximum);
  reported at the time of the peak normal stress.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

ARRIVAL_SIGMAS = 5.0
ARRIVAL_FRACTION = 0.02
FRONTAL_WINDOW_S = 0.020
SATURATION_SAMPLES = 3
SATURATION_MIN_S = 0.001
LOAD_SIGMAS = 5.0
LOAD_FLOOR_FRACTION = 0.002
FORCE_FIT_HALF_WIDTH_S = 0.010
FORCE_FIT_MAX_DROP = 0.05
STATIC_WINDOW_S = 0.5
STATIC_MIN_DELAY_S = 1.0
STATIC_DRIFT_REL = 0.05
STATIC_FLOOR_FRACTION = 1e-5
BASAL_SIGMAS = 5.0
BASAL_FRACTION = 0.05

#: Profile rule codes of :func:`force_per_width`, per sample.
RULE_NONE, RULE_SENSORS, RULE_SINGLE_VIDEO, RULE_SINGLE_ASSUMED, RULE_TOP_ASSUMED, RULE_UNDEFINED = range(6)
RULE_NAMES = {
    RULE_NONE: "no_load", RULE_SENSORS: "sensors", RULE_SINGLE_VIDEO: "single_video_face_height",
    RULE_SINGLE_ASSUMED: "single_assumed", RULE_TOP_ASSUMED: "top_assumed", RULE_UNDEFINED: "undefined",
}


# --------------------------------------------------------------------------------------------
# Arrival and the frontal peak
# --------------------------------------------------------------------------------------------


def arrival_time(t: np.ndarray, p: np.ndarray, noise_pa: float) -> tuple[float, int, float]:
    """Arrival of the flow at the barrier from its lowest sensor (module docstring rule).

    Parameters
    ----------
    t : ndarray, s
    p : ndarray, Pa
        Filtered lowest barrier sensor.
    noise_pa : float, Pa
        Its pre-trigger noise (standard deviation).

    Returns
    -------
    t_arrival : float, s
        NaN when the threshold is never exceeded after t = 0.
    index : int
        First sample above the threshold (-1 if none).
    threshold : float, Pa
    """
    after = t >= 0.0 if (t >= 0.0).any() else np.ones(len(t), bool)
    peak = float(np.nanmax(p[after])) if after.any() else np.nan
    threshold = max(ARRIVAL_SIGMAS * noise_pa, ARRIVAL_FRACTION * peak) if np.isfinite(peak) else np.nan
    above = np.flatnonzero(after & (p > threshold))
    if not above.size or not peak > 0:
        return np.nan, -1, threshold
    i = int(above[0])
    if i == 0 or not after[i - 1]:
        return float(t[i]), i, threshold
    frac = (threshold - p[i - 1]) / (p[i] - p[i - 1])
    return float(t[i - 1] + frac * (t[i] - t[i - 1])), i, threshold


def refine_peak(t: np.ndarray, y: np.ndarray, i: int) -> tuple[float, float]:
    """Time and value of a sampled maximum refined by the parabola through samples i-1, i, i+1.

    Only for uniform sampling around ``i``; elsewhere (ends, flat or irregular) the sample.
    """
    if 0 < i < len(y) - 1:
        y0, y1, y2 = y[i - 1], y[i], y[i + 1]
        dt = t[i + 1] - t[i]
        curvature = y0 - 2.0 * y1 + y2
        if curvature < 0 and abs((t[i] - t[i - 1]) - dt) <= 1e-6 * dt:
            shift = 0.5 * (y0 - y2) / curvature  # in samples, within (-0.5, 0.5)
            return float(t[i] + shift * dt), float(y1 - 0.25 * (y0 - y2) * shift)
    return float(t[i]), float(y[i])


def flat_top(values: np.ndarray, count: int = SATURATION_SAMPLES) -> bool:
    """Whether the maximum of a record is a plateau of at least ``count`` consecutive samples
    equal to it (a saturated sensor or an ADC at its full scale: identical raw values give
    identical calibrated ones; a rounded peak of a live signal does not sit still).

    Give ``count`` for at least :data:`SATURATION_MIN_S` of samples: a smooth broad peak stored
    with few digits (a noise-free text log) can repeat its top value for a fraction of a ms.
    """
    values = np.asarray(values, dtype=float)
    finite = values[np.isfinite(values)]
    if finite.size < count:
        return False
    top = finite.max()
    if not top > 0:
        return False
    at_top = np.concatenate(([0], (finite >= top - 1e-12 * abs(top)).astype(np.int8), [0]))
    edges = np.flatnonzero(np.diff(at_top))
    longest = int((edges[1::2] - edges[0::2]).max()) if edges.size else 0
    return longest >= count


def saturation_samples(t: np.ndarray) -> int:
    """Plateau length that counts as saturation: :data:`SATURATION_SAMPLES` samples and at
    least :data:`SATURATION_MIN_S`."""
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1.0
    return max(SATURATION_SAMPLES, int(np.ceil(SATURATION_MIN_S / dt)) if dt > 0 else SATURATION_SAMPLES)


@dataclass
class FrontalPeak:
    """P_peak of the lowest barrier sensor and how it was found (SI units).

    ``value`` and ``time`` are from the filtered record, refined by a parabola; ``raw_value``
    is the unfiltered record's maximum in the same window.
    """

    value: float = np.nan
    time: float = np.nan
    index: int = -1
    raw_value: float = np.nan
    raw_time: float = np.nan
    window: tuple[float, float] = (np.nan, np.nan)
    later_max: float = np.nan
    later_max_time: float = np.nan
    flags: list[str] = field(default_factory=list)


def frontal_peak(t: np.ndarray, filtered: np.ndarray, raw: np.ndarray, t_arrival: float,
                 window_s: float = FRONTAL_WINDOW_S) -> FrontalPeak:
    """The frontal-impact peak of the lowest barrier sensor (module docstring rule).

    Parameters
    ----------
    t : ndarray, s
    filtered, raw : ndarray, Pa
        The lowest sensor, low-passed and as recorded.
    t_arrival : float, s
    window_s : float, s
        Length of the search window after the arrival.

    Returns
    -------
    FrontalPeak
        Flags ``no_clear_frontal_peak``, ``sensor_saturated`` as found.
    """
    out = FrontalPeak()
    if not np.isfinite(t_arrival):
        return out
    out.window = (float(t_arrival), float(t_arrival + window_s))
    inside = np.flatnonzero((t >= t_arrival - 1e-12) & (t <= t_arrival + window_s))
    if not inside.size:
        return out
    i = int(inside[np.argmax(filtered[inside])])
    out.index = i
    out.time, out.value = refine_peak(t, filtered, i)
    j = int(inside[np.argmax(raw[inside])])
    out.raw_time, out.raw_value = float(t[j]), float(raw[j])
    later = np.flatnonzero(t > t_arrival + window_s)
    if later.size:
        k = int(later[np.argmax(filtered[later])])
        out.later_max, out.later_max_time = float(filtered[k]), float(t[k])
    if i == inside[-1] or (np.isfinite(out.later_max) and out.later_max > out.value):
        out.flags.append("no_clear_frontal_peak")
    if flat_top(raw[inside], saturation_samples(t)):
        out.flags.append("sensor_saturated")
    return out


# --------------------------------------------------------------------------------------------
# Pressure profile and force per unit width
# --------------------------------------------------------------------------------------------


def load_thresholds(noise_pa: np.ndarray, pressures: np.ndarray) -> np.ndarray:
    """Per-sensor load threshold, Pa: ``max(LOAD_SIGMAS * noise, LOAD_FLOOR_FRACTION * the
    largest filtered pressure on the face)``.

    Parameters
    ----------
    noise_pa : ndarray (n,), Pa
        Filtered noise of each sensor.
    pressures : ndarray (n, T), Pa
        Filtered sensor records on a common time base.
    """
    largest = float(np.nanmax(pressures)) if np.isfinite(pressures).any() else 0.0
    return np.maximum(LOAD_SIGMAS * np.asarray(noise_pa, dtype=float), LOAD_FLOOR_FRACTION * max(largest, 0.0))


def force_per_width(z_m: np.ndarray, pressures: np.ndarray, thresholds: np.ndarray, barrier_height_m: float,
                    face_height_m: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """F'(t) = integral_0^H p(z, t) dz with the profile rule of the module docstring.

    Parameters
    ----------
    z_m : ndarray (n,), m
        Sensor centre heights, strictly increasing, below ``barrier_height_m``.
    pressures : ndarray (n, T), Pa
        Filtered readings on a common time base (NaN where a sensor has no sample).
    thresholds : ndarray (n,), Pa
        Load thresholds (:func:`load_thresholds`).
    barrier_height_m : float, m
        H.
    face_height_m : ndarray (T,), m, optional
        Video face height eta(t) on the same time base (NaN where unknown).

    Returns
    -------
    force : ndarray (T,), N/m
        NaN where a sensor reading is NaN, or where the rule is undefined (a single sensor
        and no face height).
    rule : ndarray (T,) of int8
        :data:`RULE_NAMES` code per sample.
    """
    z = np.asarray(z_m, dtype=float)
    P = np.atleast_2d(np.asarray(pressures, dtype=float))
    n, T = P.shape
    H = float(barrier_height_m)
    eta = np.full(T, np.nan) if face_height_m is None else np.asarray(face_height_m, dtype=float)
    bad = ~np.isfinite(P).all(axis=0)
    loaded = np.nan_to_num(P, nan=-np.inf) > np.asarray(thresholds, dtype=float)[:, None]
    Pz = np.where(loaded, P, 0.0)
    any_loaded = loaded.any(axis=0)
    k = np.where(any_loaded, n - 1 - np.argmax(loaded[::-1], axis=0), -1)
    force = np.zeros(T)
    rule = np.full(T, RULE_NONE, dtype=np.int8)
    z_next = np.append(z, np.inf)

    # only the lowest sensor loaded (or a single sensor): linear profile vanishing at eta_s
    single = any_loaded & (k == 0)
    if single.any():
        p1 = Pz[0, single]
        cap = z_next[1] if n > 1 else np.inf
        e = eta[single]
        video = np.isfinite(e) & (e > z[0])
        if n > 1:
            eta_s = np.where(video, np.minimum(e, cap), 0.5 * (z[0] + z[1]))
            rule[single] = np.where(video, RULE_SINGLE_VIDEO, RULE_SINGLE_ASSUMED)
        else:
            eta_s = np.where(video, e, np.nan)
            rule[single] = np.where(video, RULE_SINGLE_VIDEO, RULE_UNDEFINED)
        # a face just above the sensor would extrapolate the line to an unbounded bed pressure
        # (p_bed = p1 eta / (eta - z1)): the line vanishes no lower than 2 z1 (p_bed <= 2 p1)
        eta_s = np.maximum(eta_s, min(2.0 * z[0], cap))
        force[single] = _line_to_zero_integral(p1, z[0], eta_s, 0.0, H)

    multi = any_loaded & (k >= 1)
    if multi.any():
        Pm, km = Pz[:, multi], k[multi]
        cols = np.arange(Pm.shape[1])
        # below the lowest sensor: the line through the two lowest, to the bed, clipped at >= 0
        p_bed = np.maximum(Pm[0] + (Pm[0] - Pm[1]) * z[0] / (z[1] - z[0]), 0.0)
        below = 0.5 * (p_bed + Pm[0]) * z[0]
        # between sensors up to the highest loaded one: trapezoids
        segments = 0.5 * (Pm[:-1] + Pm[1:]) * np.diff(z)[:, None]
        middle = np.cumsum(segments, axis=0)[km - 1, cols]
        # above it: the line through k-1 and k down to zero, cut at z_(k+1) (that sensor reads
        # below its threshold: what acts above it is negligible) and at the crest
        pk, pkm1, zk, zkm1 = Pm[km, cols], Pm[km - 1, cols], z[km], z[km - 1]
        z_cut = np.minimum(z_next[km + 1], H)
        falling = pkm1 > pk
        with np.errstate(divide="ignore", invalid="ignore"):
            z0 = np.where(falling, zk + pk * (zk - zkm1) / (pkm1 - pk), np.inf)
        # not falling: down to zero at z_(k+1); at the top sensor, at the video face height
        # (when known) or one sensor spacing higher
        below_top = ~falling & np.isfinite(z_next[km + 1])
        z0 = np.where(below_top, z_next[km + 1], z0)
        unknown_top = ~np.isfinite(z0)
        e = eta[multi]
        use_eta = unknown_top & np.isfinite(e) & (e > zk)
        z0 = np.where(use_eta, e, z0)
        z0 = np.where(unknown_top & ~use_eta, zk + (zk - zkm1), z0)
        above = _line_to_zero_integral(pk, zk, z0, zk, np.where(unknown_top, H, z_cut))
        force[multi] = below + middle + above
        rule[multi] = np.where(unknown_top & ~use_eta, RULE_TOP_ASSUMED, RULE_SENSORS)
    force[bad] = np.nan
    force[rule == RULE_UNDEFINED] = np.nan
    return force, rule


def _line_to_zero_integral(p_at: np.ndarray, z_at: float | np.ndarray, z_zero: np.ndarray,
                           z_from: float | np.ndarray, H: float | np.ndarray) -> np.ndarray:
    """Integral over [z_from, min(z_zero, H)] of the line through (z_at, p_at) and (z_zero, 0), N/m.

    ``z_from <= z_at < z_zero``; the line holds below z_at too (the extension to the bed);
    ``H`` is the height where it is cut (the crest, or a sensor reading no load).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        slope = p_at / (np.asarray(z_zero) - z_at)  # Pa/m, the fall per metre
        top = np.minimum(z_zero, H)
        # integral of slope (z_zero - z) dz from z_from to top
        integral = slope * ((z_zero - z_from) ** 2 - (z_zero - top) ** 2) / 2.0
    return np.where(np.isfinite(integral), np.maximum(integral, 0.0), np.where(np.isnan(z_zero), np.nan, 0.0))


def force_gradient(z_m: np.ndarray, pressures_at: np.ndarray, thresholds: np.ndarray, barrier_height_m: float,
                   face_height_m: float = np.nan) -> np.ndarray:
    """dF'/dp_i at one sample, m (central differences of :func:`force_per_width`).

    The integration weights of each sensor for linear uncertainty propagation; a sensor below
    its threshold keeps weight 0 (it counts as zero).

    Parameters
    ----------
    z_m : ndarray (n,), m
    pressures_at : ndarray (n,), Pa
        The readings at the sample (e.g. at F'_peak).
    thresholds : ndarray (n,), Pa
    barrier_height_m : float, m
    face_height_m : float, m, optional

    Returns
    -------
    ndarray (n,), m
    """
    p = np.asarray(pressures_at, dtype=float)
    n = len(p)
    step = np.maximum(1e-4 * np.abs(p), 1e-6 * max(float(np.nanmax(np.abs(p))), 1.0))
    columns = np.repeat(p[:, None], 2 * n, axis=1)
    for i in range(n):
        columns[i, 2 * i] += step[i]
        columns[i, 2 * i + 1] -= step[i]
    loaded = p > np.asarray(thresholds, dtype=float)
    # keep the loaded set of the sample itself while differentiating
    thr = np.where(loaded, -np.inf, np.inf)
    columns = np.where(loaded[:, None], columns, 0.0)
    f, _ = force_per_width(z_m, columns, thr, barrier_height_m, np.full(2 * n, face_height_m))
    grad = (f[0::2] - f[1::2]) / (2.0 * step)
    return np.where(loaded, grad, 0.0)


@dataclass
class ForcePeak:
    """F'_peak: value, N/m; time, s; sample index and the profile rule there."""

    value: float = np.nan
    time: float = np.nan
    index: int = -1
    rule: int = RULE_UNDEFINED


def force_peak(t: np.ndarray, force: np.ndarray, rule: np.ndarray, t_arrival: float,
               half_width_s: float = FORCE_FIT_HALF_WIDTH_S) -> ForcePeak:
    """F'_peak: the maximum of F'(t) at or after the arrival, refined by a local parabola
    (module docstring rule; NaN samples ignored).

    Parameters
    ----------
    t : ndarray, s
    force : ndarray, N/m
    rule : ndarray of int
        Profile rule per sample (reported at the peak).
    t_arrival : float, s
    half_width_s : float, s
        Initial half-width of the parabola fit.

    Returns
    -------
    ForcePeak
        ``index`` is the highest sample; ``value`` and ``time`` the fitted vertex (the sample
        itself when no fit holds).
    """
    after = (t >= t_arrival - 1e-12) & np.isfinite(force) if np.isfinite(t_arrival) else np.isfinite(force)
    if not after.any():
        return ForcePeak()
    idx = np.flatnonzero(after)
    i = int(idx[np.argmax(force[idx])])
    out = ForcePeak(value=float(force[i]), time=float(t[i]), index=i, rule=int(rule[i]))
    width = half_width_s
    while True:
        near = np.flatnonzero(after & (np.abs(t - t[i]) <= width + 1e-12))
        if near.size < 3:
            return out
        x = t[near] - t[i]
        c2, c1, c0 = np.polyfit(x, force[near], 2)
        if c2 < 0:
            vertex = -c1 / (2.0 * c2)
            peak = c0 - c1 * c1 / (4.0 * c2)
            drop = -c2 * max((x.max() - vertex) ** 2, (x.min() - vertex) ** 2) / max(peak, 1e-300)
            if x.min() <= vertex <= x.max() and drop <= FORCE_FIT_MAX_DROP:
                out.value, out.time = float(peak), float(t[i] + vertex)
                return out
        if near.size <= 3:
            return out
        width *= 0.5


# --------------------------------------------------------------------------------------------
# Static load
# --------------------------------------------------------------------------------------------


@dataclass
class StaticLoad:
    """Residual load of the deposit, N/m, over ``window`` (s).

    ``pressures`` are the sensors' mean readings in the window (Pa), ``thresholds`` the load
    thresholds of those means (Pa), ``independent`` the number of independent noise samples
    the mean holds; ``drift_rel`` the relative difference of the window halves' loads.
    """

    value: float = np.nan
    window: tuple[float, float] = (np.nan, np.nan)
    pressures: np.ndarray | None = None
    thresholds: np.ndarray | None = None
    independent: float = 1.0
    drift_rel: float = np.nan
    flags: list[str] = field(default_factory=list)


def static_load(t: np.ndarray, z_m: np.ndarray, pressures: np.ndarray, noise_pa: np.ndarray, t_arrival: float,
                barrier_height_m: float, cutoff_hz: float, face_height_m: np.ndarray | None = None,
                window_s: float = STATIC_WINDOW_S, min_delay_s: float = STATIC_MIN_DELAY_S) -> StaticLoad:
    """The static (residual) load after the flow has stopped (module docstring rule).

    The deposit is at rest, so the sensors' readings are averaged over the window first and
    the profile rule is applied to the means: their noise is ``sqrt(independent)`` times
    smaller than a sample's (``independent = 2 f_c T`` for noise low-passed at f_c over T), so
    a low deposit's upper sensor, a few noise sigmas above zero, does not flicker between
    loaded and not loaded as it would sample by sample.

    Parameters
    ----------
    t : ndarray (T,), s
    z_m : ndarray (n,), m
    pressures : ndarray (n, T), Pa
        Filtered readings on the common time base.
    noise_pa : ndarray (n,), Pa
        Filtered noise per sensor.
    t_arrival : float, s
    barrier_height_m : float, m
    cutoff_hz : float, Hz
        Low-pass cutoff of the readings (sets the independent samples).
    face_height_m : ndarray (T,), m, optional
    window_s, min_delay_s : float, s

    Returns
    -------
    StaticLoad
        Flag ``static_not_settled`` as found.
    """
    out = StaticLoad()
    finite = np.isfinite(pressures).all(axis=0)
    if not finite.any() or not np.isfinite(t_arrival):
        out.flags.append("static_not_settled")
        return out
    t_end = float(t[finite][-1])
    start = t_end - window_s
    out.window = (start, t_end)
    if start < t_arrival + min_delay_s:
        out.flags.append("static_not_settled")
        return out
    inside = np.flatnonzero(finite & (t >= start))
    out.independent = max(1.0, 2.0 * cutoff_hz * window_s) if np.isfinite(cutoff_hz) else float(inside.size)
    largest = float(np.nanmax(pressures)) if np.isfinite(pressures).any() else 0.0
    out.thresholds = np.maximum(LOAD_SIGMAS * np.asarray(noise_pa, float) / np.sqrt(out.independent),
                                STATIC_FLOOR_FRACTION * max(largest, 0.0))
    eta = None if face_height_m is None else face_height_m[inside]

    def load(columns: np.ndarray) -> tuple[float, np.ndarray]:
        mean = columns.mean(axis=1)
        e = None if eta is None or not np.isfinite(eta).any() else np.array([np.nanmean(eta)])
        return float(force_per_width(z_m, mean[:, None], out.thresholds, barrier_height_m, e)[0][0]), mean

    out.value, out.pressures = load(pressures[:, inside])
    half = inside.size // 2
    if half >= 2:
        first, _ = load(pressures[:, inside[:half]])
        second, _ = load(pressures[:, inside[half:]])
        out.drift_rel = float(abs(second - first) / max(abs(out.value), 1e-12))
        if out.drift_rel > STATIC_DRIFT_REL:
            out.flags.append("static_not_settled")
    return out


# --------------------------------------------------------------------------------------------
# Pore-pressure ratio at the basal sensors
# --------------------------------------------------------------------------------------------


@dataclass
class PoreRatio:
    """u/sigma at one basal station.

    ``ratio`` is the series on ``t`` (NaN where sigma is below its threshold); ``value`` the
    ratio at ``time``, the peak of the normal stress; ``sigma_peak`` and ``u_at_peak`` in Pa.
    """

    t: np.ndarray
    ratio: np.ndarray
    value: float = np.nan
    time: float = np.nan
    sigma_peak: float = np.nan
    u_at_peak: float = np.nan


def pore_pressure_ratio(t_sigma: np.ndarray, sigma: np.ndarray, sigma_noise: float,
                        t_u: np.ndarray, u: np.ndarray) -> PoreRatio:
    """Pore-pressure ratio u/sigma (module docstring rule).

    Parameters
    ----------
    t_sigma : ndarray, s
    sigma : ndarray, Pa
        Filtered basal normal stress.
    sigma_noise : float, Pa
    t_u : ndarray, s
    u : ndarray, Pa
        Filtered pore pressure at the same x (interpolated onto ``t_sigma``).

    Returns
    -------
    PoreRatio
    """
    u_on = np.interp(t_sigma, t_u, u, left=np.nan, right=np.nan)
    peak = float(np.nanmax(sigma)) if np.isfinite(sigma).any() else np.nan
    out = PoreRatio(t=np.asarray(t_sigma, dtype=float), ratio=np.full(len(t_sigma), np.nan))
    if not peak > 0:
        return out
    threshold = max(BASAL_SIGMAS * sigma_noise, BASAL_FRACTION * peak)
    ok = np.isfinite(u_on) & (sigma > threshold)
    out.ratio[ok] = u_on[ok] / sigma[ok]
    i = int(np.nanargmax(np.where(np.isfinite(sigma), sigma, -np.inf)))
    out.time, out.sigma_peak, out.u_at_peak = float(t_sigma[i]), float(sigma[i]), float(u_on[i])
    out.value = float(out.ratio[i])
    return out
