"""Station series of a runup run and the rules that give h0, u0, h1, face runup and F'_peak.

Numerics only (arrays in, numbers out; no I/O). The rules, in order (``docs/dem_studies.md``
has them with figures):

1. **Station quantities** (:class:`StationRecorder`, each record): a station at x_s averages
   the grains with the triangular kernel w(x) = max(0, 1 - |x - x_s|/l)/l (half-width l, a
   whole number of inflow lattice rows; coarse-graining as in Weinhart et al. 2012, Granular
   Matter 14, 289) over the whole periodic width W, with sphere volumes V:
   solid content m = sum(V w)/W (solid volume per bed area, m), depth h = 2 sum(V w z) /
   sum(V w) (the **centroid rule**: the depth of a uniform column with the same solid
   centroid, exact for any uniform column and blind to its top roughness) and mean velocity
   u = sum(V w v_x) / sum(V w). The face bin (2 Dmax against the dam, the post's span for a
   slit dam) gives the face height by the same centroid rule. The dam load per unit width is
   the x-force of the grains on the dam walls (averaged over each record interval) over W.
2. **Front arrival** at a station: the first time m reaches half the conveyor's m_in (linear
   interpolation between records).
3. **Approach window** (h0, u0): from the front arrival plus 2 l/u_in (the kernel filled)
   until the smoothed depth or velocity (centred mean over ``SMOOTH_RECORDS`` records) first
   departs by more than ``APPROACH_TOLERANCE`` (10 %) from its median over the first 4 l/u_in
   of the window: the shock, or grains it throws upstream, have arrived. h0, u0, m0: means over
   the window at the approach station; Fr = u0 / sqrt(g h0) (horizontal bed).
4. **Shock arrival** at a station: the first time after the front arrival that its smoothed m
   reaches the level midway between m0 and the shock station's end-of-run value (mean of the
   last ``END_RECORDS`` records), the same level at both stations; no shock if that end value
   is not ``MIN_JUMP`` (10 %) above m0. The shock speed is the station spacing over the
   difference of the arrival times.
5. **Plateau** (h1): at the shock station, from the time midway between the two shock
   arrivals (the shock midpoint is then half a station spacing, 10 Dmax, upstream) until the
   bore's leading part reaches the inlet (the guard's smoothed velocity below 0.75 u_in) or the
   run ends: h1, m1, u1 are the means there; the drift is the fitted linear change over the
   window relative to h1 (flag ``plateau_drift`` beyond 10 %). Mass conservation across a
   steady travelling jump gives the shock speed s = (m0 u0 - m1 u1)/(m1 - m0), compared with
   the measured one (the DEM bore is broad and not quite steady: they differ).
6. **Face runup**: the maximum of the smoothed face height after impact (README, Reduction:
   the maximum height of material at the barrier face); **F'_peak** the maximum of the dam load.
   **Front velocity**: station spacing over the difference of the front arrival times.
7. **Mass-balance check** of the rules: the solid volume downstream of the approach station
   (boundary smoothed by the kernel's integral) grows by the time integral of the station's
   flux m u (:func:`mass_balance_error`).
"""
from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

from pipeline.physics import G_M_S2

#: Records of the centred moving mean that smooths the station series.
SMOOTH_RECORDS = 5
#: Relative departure of the smoothed depth or velocity that ends the approach window.
APPROACH_TOLERANCE = 0.10
#: Records averaged for a station's end-of-run value.
END_RECORDS = 5
#: Smallest relative rise of m that counts as a shock at a station.
MIN_JUMP = 0.10
#: Fewest records of an approach window or a plateau.
MIN_WINDOW_RECORDS = 3
#: Plateau drift beyond which the plateau is flagged.
MAX_PLATEAU_DRIFT = 0.10
#: The guard stops the run when its smoothed velocity falls below this fraction of u_in.
GUARD_VELOCITY_FRACTION = 0.5
#: The plateau ends when the guard's smoothed velocity falls below this fraction of u_in: the
#: bore's leading part has reached the inlet, where the conveyor pushes into slowed grains and
#: compresses the deposit (a trial showed h at the shock station rising by 25 % after that).
INLET_VELOCITY_FRACTION = 0.75


@dataclass
class StationSeries:
    """The recorded series of one run (record k at ``t[k]``).

    Attributes
    ----------
    t : (r,) float, s
    m : (r, 3) float, m
        Solid content of the guard, approach and shock stations.
    h : (r, 3) float, m
        Depth (centroid rule) of the stations.
    u : (r, 3) float, m/s
        Mean x-velocity of the stations.
    face_h : (r,) float, m
        Face height (centroid rule in the face bin).
    inventory : (r,) float, m
        Solid volume downstream of the approach station, over W, each grain weighted by the
        integral of the station's kernel (:func:`kernel_cdf`): the control volume of the
        mass-balance check (grains are never removed, so it grows at the flux through the
        approach station whatever B is).
    load : (r,) float, N/m
        x-force on the dam walls over the width, averaged over each record interval.
    x : (3,) float, m
        Station centres.
    half_width : float, m
        Kernel half-width l.
    h_in, m_in, u_in : float
        The conveyor's depth (m), solid content (m) and velocity (m/s).
    stopped_by_guard : bool
    """

    t: np.ndarray
    m: np.ndarray
    h: np.ndarray
    u: np.ndarray
    face_h: np.ndarray
    inventory: np.ndarray
    load: np.ndarray
    x: np.ndarray
    half_width: float
    h_in: float
    m_in: float
    u_in: float
    stopped_by_guard: bool = False


def kernel_cdf(s: np.ndarray) -> np.ndarray:
    """Integral of the hat kernel of half-width 1 from -inf to ``s``: 0 below -1, 1 above 1.

    Weighting grains by it puts the control volume's upstream boundary where the station's
    kernel is, so the control volume's content changes exactly at the station's flux m u.
    """
    s = np.clip(np.asarray(s, dtype=float), -1.0, 1.0)
    return np.where(s <= 0.0, 0.5 * (1.0 + s) ** 2, 1.0 - 0.5 * (1.0 - s) ** 2)


class StationRecorder:
    """A ``dem.simulate`` monitor recording the station series (rule 1 of the module notes).

    Parameters
    ----------
    runup : pipeline.studies.runup_scene.RunupScene
        The scene and its stations.
    stop_on_guard : bool
        Return True (stop the run) once the shock has reached the guard bin: its smoothed
        velocity below ``GUARD_VELOCITY_FRACTION`` u_in after the front arrived there.
    """

    def __init__(self, runup, stop_on_guard: bool = True):
        st = runup.stations
        self.x_stations = np.asarray(st.x, dtype=float)
        self.half = float(st.half_width)
        self.width = float(st.width)
        self.face = tuple(float(v) for v in st.face_bin)
        self.window = (self.x_stations.min() - self.half, st.x_dam)
        self.x_control = float(self.x_stations[1])  # the approach station
        self.h_in, self.m_in, self.u_in = runup.h_in, runup.m_in, runup.u_in
        self.stop_on_guard = stop_on_guard
        self.rows: list[np.ndarray] = []
        self.stopped_by_guard = False
        self._guard_reached = False

    def __call__(self, state) -> bool:
        x, v, r = state.x, state.v, state.radius
        near = (x[:, 0] >= self.window[0]) & (x[:, 0] <= self.window[1])
        xs, zs, vs = x[near, 0], x[near, 2], v[near, 0]
        ys = x[near, 1]
        vol = 4.0 / 3.0 * math.pi * r[near] ** 3
        row = [state.t]
        for xc in self.x_stations:
            w = np.maximum(0.0, 1.0 - np.abs(xs - xc) / self.half) / self.half * vol
            total = float(w.sum())
            row += [total / self.width,
                    2.0 * float(w @ zs) / total if total > 0 else 0.0,
                    float(w @ vs) / total if total > 0 else 0.0]
        lo, hi, y_lo, y_hi = self.face
        in_face = (xs >= lo) & (xs < hi) & (ys >= y_lo) & (ys < y_hi)
        face_vol = vol[in_face]
        row.append(2.0 * float(face_vol @ zs[in_face]) / face_vol.sum() if face_vol.size else 0.0)
        weight = kernel_cdf((x[:, 0] - self.x_control) / self.half)
        row.append(4.0 / 3.0 * math.pi * float(weight @ r**3) / self.width)
        self.rows.append(np.asarray(row))
        return self._guard_says_stop()

    def _guard_says_stop(self) -> bool:
        if not self.stop_on_guard:
            return False
        m_guard, u_guard = self.rows[-1][1], self.rows[-1][3]
        if not self._guard_reached:
            self._guard_reached = m_guard >= 0.5 * self.m_in
            return False
        recent = np.mean([row[3] for row in self.rows[-SMOOTH_RECORDS:]])
        if u_guard < GUARD_VELOCITY_FRACTION * self.u_in and recent < GUARD_VELOCITY_FRACTION * self.u_in:
            self.stopped_by_guard = True
        return self.stopped_by_guard

    def series(self, wall_forces: np.ndarray, wall_names: list, dam_walls: list) -> StationSeries:
        """The recorded series, with the dam load from ``dem`` ``wall_forces`` (r, nw, 3)."""
        data = np.asarray(self.rows)
        k = len(self.x_stations)
        cols = data[:, 1:1 + 3 * k].reshape(len(data), k, 3)
        index = [wall_names.index(name) for name in dam_walls]
        load = np.asarray(wall_forces)[:len(data), index, 0].sum(axis=1) / self.width
        return StationSeries(t=data[:, 0], m=cols[:, :, 0], h=cols[:, :, 1], u=cols[:, :, 2],
                             face_h=data[:, -2], inventory=data[:, -1], load=load,
                             x=self.x_stations.copy(),
                             half_width=self.half, h_in=self.h_in, m_in=self.m_in,
                             u_in=self.u_in, stopped_by_guard=self.stopped_by_guard)


@dataclass
class RunupMeasurement:
    """What the rules of the module notes give for one run (NaN where a rule found nothing).

    Attributes
    ----------
    h0_m, u0_m_s, m0_m, phi0 : float
        Approach depth, velocity, solid content and solid fraction m0/h0.
    froude : float
        u0 / sqrt(g h0).
    approach_window_s : tuple of float
        Start and end of the approach window.
    h1_m, u1_m_s, m1_m, phi1 : float
        Plateau depth, mean velocity, solid content and solid fraction at the shock station.
    plateau_window_s : tuple of float
    h1_drift : float
        Linear change of h over the plateau, relative to h1.
    shock_depth_ratio, mass_ratio, density_ratio : float
        h1/h0, A = m1/m0, phi1/phi0.
    shock_speed_m_s, shock_speed_mass_m_s : float
        Measured (station arrival times) and mass-balance shock speeds.
    t_shock_s : tuple of float
        Shock arrival at the approach and shock stations.
    front_velocity_m_s : float
    t_impact_s : float
        First record with a load on the dam.
    face_runup_m, face_runup_ratio : float
        Maximum smoothed face height, and over h0.
    f_peak_n_per_m : float
        Peak dam load per unit width.
    mass_balance_error : float
        Rule 7: |change of the inventory - time integral of m u at the approach station|
        over the change, from the approach window's start to the end of the run.
    flags : list of str
    """

    h0_m: float = math.nan
    u0_m_s: float = math.nan
    m0_m: float = math.nan
    phi0: float = math.nan
    froude: float = math.nan
    approach_window_s: tuple = (math.nan, math.nan)
    h1_m: float = math.nan
    u1_m_s: float = math.nan
    m1_m: float = math.nan
    phi1: float = math.nan
    plateau_window_s: tuple = (math.nan, math.nan)
    h1_drift: float = math.nan
    shock_depth_ratio: float = math.nan
    mass_ratio: float = math.nan
    density_ratio: float = math.nan
    shock_speed_m_s: float = math.nan
    shock_speed_mass_m_s: float = math.nan
    t_shock_s: tuple = (math.nan, math.nan)
    front_velocity_m_s: float = math.nan
    t_impact_s: float = math.nan
    face_runup_m: float = math.nan
    face_runup_ratio: float = math.nan
    f_peak_n_per_m: float = math.nan
    mass_balance_error: float = math.nan
    flags: list = field(default_factory=list)

    def to_dict(self) -> dict:
        return asdict(self)


def moving_mean(y: np.ndarray, window: int = SMOOTH_RECORDS) -> np.ndarray:
    """Centred moving mean over ``window`` records (shorter at the ends)."""
    y = np.asarray(y, dtype=float)
    if window <= 1 or y.size == 0:
        return y.copy()
    kernel = np.ones(window)
    total = np.convolve(y, kernel, mode="same")
    count = np.convolve(np.ones_like(y), kernel, mode="same")
    return total / count


def crossing_time(t: np.ndarray, y: np.ndarray, level: float, start: int = 0) -> float:
    """First time at or after index ``start`` that ``y`` reaches ``level`` (linear
    interpolation with the record before); NaN if it never does."""
    above = np.flatnonzero(np.asarray(y[start:]) >= level)
    if above.size == 0:
        return math.nan
    i = start + int(above[0])
    if i == 0 or i == start:
        return float(t[i])
    y0, y1 = float(y[i - 1]), float(y[i])
    frac = (level - y0) / (y1 - y0) if y1 != y0 else 1.0
    return float(t[i - 1] + frac * (t[i] - t[i - 1]))


def approach_window(t, h, u, t_front: float, half_width: float, u_in: float,
                    tolerance: float = APPROACH_TOLERANCE) -> tuple[int, int]:
    """Indices ``[i0, i1)`` of the approach window of one station (rule 3), (0, 0) if none."""
    if not math.isfinite(t_front):
        return 0, 0
    i0 = int(np.searchsorted(t, t_front + 2.0 * half_width / u_in))
    ref_end = max(i0 + MIN_WINDOW_RECORDS, int(np.searchsorted(t, t[min(i0, len(t) - 1)]
                                                                + 4.0 * half_width / u_in)))
    if ref_end > len(t):
        return 0, 0
    hs, us = moving_mean(h), moving_mean(u)
    h_ref, u_ref = float(np.median(hs[i0:ref_end])), float(np.median(us[i0:ref_end]))
    if not (h_ref > 0 and u_ref > 0):
        return 0, 0
    away = (np.abs(hs[i0:] / h_ref - 1.0) > tolerance) | (np.abs(us[i0:] / u_ref - 1.0) > tolerance)
    i1 = i0 + int(np.argmax(away)) if away.any() else len(t)
    return (i0, i1) if i1 - i0 >= MIN_WINDOW_RECORDS else (0, 0)


def shock_level(m_approach: float, m_end: float) -> float:
    """Rule 4's level: the midpoint of the approach and end-of-run solid contents, or NaN
    when the end value is not ``MIN_JUMP`` above the approach one (no shock)."""
    if not m_end > (1.0 + MIN_JUMP) * m_approach:
        return math.nan
    return 0.5 * (m_approach + m_end)


def inlet_reached(series: StationSeries, t_front_guard: float) -> int:
    """Index after the last record before the bore reaches the inlet: the first record, once
    the front has filled the guard's kernel, whose smoothed guard velocity is below
    ``INLET_VELOCITY_FRACTION`` u_in (``len(t)`` if none)."""
    t = series.t
    if not math.isfinite(t_front_guard):
        return len(t)
    # from when the front has filled the guard's kernel (before that the smoothing mixes in
    # the empty bin's zero velocity)
    start = int(np.searchsorted(t, t_front_guard + 2.0 * series.half_width / series.u_in))
    slow = np.flatnonzero(moving_mean(series.u[:, 0])[start:] < INLET_VELOCITY_FRACTION * series.u_in)
    return start + int(slow[0]) if slow.size else len(t)


def mass_balance_error(series: StationSeries, start: int) -> float:
    """Rule 7: relative mismatch of the inventory's change and the station flux's integral.

    With the kernel-integral weights of the inventory, d(inventory)/dt = sum(V w v_x)/W = m u
    exactly (the derivative of a grain's weight is the kernel at its position times its
    velocity), so the two differ only by the trapezoid rule over the records: a check that
    the station rules measure m and u as the flow carries them.
    """
    t, approach = series.t[start:], 1
    flux = series.m[start:, approach] * series.u[start:, approach]
    if t.size < 2:
        return math.nan
    carried = float(np.sum(0.5 * (flux[1:] + flux[:-1]) * np.diff(t)))
    gained = float(series.inventory[-1] - series.inventory[start])
    return abs(gained - carried) / gained if gained > 0 else math.nan


def measure_runup(series: StationSeries) -> RunupMeasurement:
    """Apply the rules of the module notes to one run's series.

    Parameters
    ----------
    series : StationSeries
        Stations in the order guard, approach, shock.

    Returns
    -------
    RunupMeasurement
    """
    t, out = series.t, RunupMeasurement()
    flags = out.flags
    _, approach, shock = 0, 1, 2
    spacing = float(series.x[shock] - series.x[approach])
    t_front = [crossing_time(t, series.m[:, k], 0.5 * series.m_in) for k in range(3)]
    if not math.isfinite(t_front[approach]):
        flags.append("no_front")
        return out
    out.front_velocity_m_s = spacing / (t_front[shock] - t_front[approach])

    loaded = np.flatnonzero(series.load > 0)
    if loaded.size:
        out.t_impact_s = float(t[loaded[0]])
        out.f_peak_n_per_m = float(series.load.max())
        out.face_runup_m = float(moving_mean(series.face_h)[loaded[0]:].max())
    else:
        flags.append("no_impact")

    i0, i1 = approach_window(t, series.h[:, approach], series.u[:, approach], t_front[approach],
                             series.half_width, series.u_in)
    if i1 <= i0:
        flags.append("no_approach_window")
        return out
    out.approach_window_s = (float(t[i0]), float(t[i1 - 1]))
    out.h0_m = float(np.mean(series.h[i0:i1, approach]))
    out.u0_m_s = float(np.mean(series.u[i0:i1, approach]))
    out.m0_m = float(np.mean(series.m[i0:i1, approach]))
    out.phi0 = out.m0_m / out.h0_m
    out.froude = out.u0_m_s / math.sqrt(G_M_S2 * out.h0_m)
    out.face_runup_ratio = out.face_runup_m / out.h0_m
    out.mass_balance_error = mass_balance_error(series, i0)

    # rule 4: one level for both stations, so the two crossings time the same part of the jump
    level = shock_level(out.m0_m, float(np.mean(series.m[-END_RECORDS:, shock])))
    starts = [int(np.searchsorted(t, t_front[k])) if math.isfinite(t_front[k]) else len(t)
              for k in (approach, shock)]
    arrivals = [crossing_time(t, moving_mean(series.m[:, k]), level, start=i)
                if math.isfinite(level) else math.nan for k, i in zip((approach, shock), starts, strict=True)]
    out.t_shock_s = (arrivals[0], arrivals[1])
    if not math.isfinite(arrivals[1]):
        flags.append("no_shock_at_shock_station")
        return out
    if not math.isfinite(arrivals[0]):
        flags.append("shock_not_through")  # never reached the approach station: no plateau
        return out
    out.shock_speed_m_s = spacing / (arrivals[0] - arrivals[1])

    # rule 5: from the midpoint half a station spacing upstream of the shock station until
    # the bore's leading part reaches the inlet (the conveyor then pushes into slowed grains)
    p0 = int(np.searchsorted(t, 0.5 * (arrivals[0] + arrivals[1])))
    p1 = inlet_reached(series, t_front[0])
    if p1 - p0 < MIN_WINDOW_RECORDS:
        flags.append("plateau_too_short")
        return out
    window = slice(p0, p1)
    out.plateau_window_s = (float(t[p0]), float(t[p1 - 1]))
    h_plateau = series.h[window, shock]
    out.h1_m = float(np.mean(h_plateau))
    out.m1_m = float(np.mean(series.m[window, shock]))
    out.u1_m_s = float(np.mean(series.u[window, shock]))
    out.phi1 = out.m1_m / out.h1_m
    slope = np.polyfit(t[window], h_plateau, 1)[0]
    out.h1_drift = float(slope * (t[p1 - 1] - t[p0]) / out.h1_m)
    if abs(out.h1_drift) > MAX_PLATEAU_DRIFT:
        flags.append("plateau_drift")
    out.shock_depth_ratio = out.h1_m / out.h0_m
    out.mass_ratio = out.m1_m / out.m0_m
    out.density_ratio = out.phi1 / out.phi0
    # mass across a jump travelling upstream at s: m0 (u0 + s) = m1 (u1 + s)
    out.shock_speed_mass_m_s = (out.m0_m * out.u0_m_s - out.m1_m * out.u1_m_s) / (out.m1_m - out.m0_m)
    return out
