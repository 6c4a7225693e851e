"""The continuous, noise-free model of one synthetic flume run, and the sensor readings it gives.

Numerics only: parameters and arrays in, arrays out, no I/O. Times are the run's true
time t, s, with t = 0 at the gate opening (= the trigger step); positions x along the bed from
the gate, m; heights z normal to the bed, m.

The model, in the order the physics happens:

1. Front kinematics :class:`Front`: the front leaves the gate and decelerates at a constant
   rate until it hits the barrier face at ``t_a`` with the frontal velocity ``v`` (the README
   Reduction definition of v, which a quadratic fit of x_f(t) recovers exactly).
2. Approach depth at the depth station :class:`DepthHistory`: a surge that rises steeply after
   the front passes, peaks at ``h`` (README, Reduction: the maximum before the reflected shock
   arrives) and thins; then the shock reflected from the barrier, travelling upstream at the
   speed the mass balance across it gives (paper eq. 3), lifts the depth to the plateau ``h1``;
   at the end the deposit drains to a residual depth.
3. Material height at the barrier face :class:`FaceHeight`: 0 before ``t_a``, runs up to the
   runup ``R`` (README, Reduction: the maximum height at the face), then settles to the static
   deposit height.
4. Face pressure :class:`FaceLoad`: ``p(z, t) = p0(t) * max(0, 1 - z/eta(t))``, a linear profile
   that vanishes at the free surface, with ``p0`` = frontal spike + dynamic part + earth pressure
   of the material at the face. The amplitudes are solved (:func:`solve_face_load`) so that the
   lowest sensor's frontal peak is ``alpha1 rho v^2`` and the force per unit width peaks at
   ``alpha2 rho v^2 h`` (README, Reduction definitions of alpha1, alpha2).
5. Basal sensors at the depth station: ``sigma = rho g cos(theta) h(t)`` and ``u = lambda(t)
   sigma`` with a pore-pressure ratio :class:`PorePressureRatio`.

Fig. 3 of the reference paper sets the design coefficients: :func:`alpha1_design`,
:func:`alpha2_design`.
"""
from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, minimize_scalar

from pipeline.paper import BAND_HIGH_MIN, BAND_LOW_MAX
from pipeline.physics import G_M_S2

# --------------------------------------------------------------------------------------------
# Design coefficients (reference paper, Fig. 3)
# --------------------------------------------------------------------------------------------

#: Frontal dynamic pressure coefficient by solid fraction. Paper section 3.2: alpha1 does not
#: depend on b/Dmax and is larger for the inertial Cs = 0.4 flows than for the frictional 0.6.
ALPHA1_BY_CS = {0.4: 2.0, 0.6: 1.25}
#: Peak dynamic pressure coefficient for b/Dmax <= BAND_LOW_MAX (and check dams), by solid fraction.
#: (Cs = 0.6: 1.25 and 3.4 rather than 1.2 and 3.5: with the linear face profile the runup
#: must reach ~2.5 alpha2/alpha1 flow depths for the frontal spike to stay the lowest sensor's
#: maximum, and the ratio 2.7 keeps that runup under the 0.30 m barrier crest.)
ALPHA2_FLAT_BY_CS = {0.4: 4.5, 0.6: 3.4}
#: Relative drop of alpha2 between b/Dmax = BAND_LOW_MAX and BAND_HIGH_MIN, within the paper's
#: range (pipeline.paper.ALPHA2_DROP, section 3.3; for Cs = 0.6 its middle).
ALPHA2_DROP_BY_CS = {0.4: 0.23, 0.6: 0.35}


def _by_solid_fraction(table: dict[float, float], solid_fraction: float) -> float:
    for cs, value in table.items():
        if abs(cs - solid_fraction) < 1e-9:
            return value
    raise ValueError(f"no design value for solid fraction {solid_fraction!r}; known: {sorted(table)}")


def alpha1_design(solid_fraction: float) -> float:
    """Design frontal coefficient alpha1 = P_peak/(rho v^2) (paper Fig. 3(a)).

    Parameters
    ----------
    solid_fraction : float, -
        Cs, 0.4 or 0.6.

    Returns
    -------
    float, -
        Independent of b/Dmax (paper section 3.2).
    """
    return _by_solid_fraction(ALPHA1_BY_CS, solid_fraction)


def alpha2_design(solid_fraction: float, b_over_dmax: float) -> float:
    """Design coefficient alpha2 = F'_peak/(rho v^2 h) (paper Fig. 3(b), section 3.3).

    Flat for b/Dmax <= :data:`pipeline.paper.BAND_LOW_MAX` (slits too narrow to pass material: a
    check dam, b/Dmax = 0, is in this band), a linear drop of :data:`ALPHA2_DROP_BY_CS` up to
    :data:`pipeline.paper.BAND_HIGH_MIN`, flat beyond.

    Parameters
    ----------
    solid_fraction : float, -
        Cs, 0.4 or 0.6.
    b_over_dmax : float, -
        Relative post spacing b/Dmax; 0 for a check dam.

    Returns
    -------
    float, -
    """
    flat = _by_solid_fraction(ALPHA2_FLAT_BY_CS, solid_fraction)
    drop = _by_solid_fraction(ALPHA2_DROP_BY_CS, solid_fraction)
    return flat * (1.0 - drop * band_fraction(b_over_dmax))


def band_fraction(b_over_dmax: float) -> float:
    """Where b/Dmax lies in the transition band of Fig. 3(b): 0 up to
    :data:`pipeline.paper.BAND_LOW_MAX`, 1 from :data:`pipeline.paper.BAND_HIGH_MIN` on, linear
    between. Also drives the quantities that follow how much material the slits let through
    (deposit heights)."""
    return float(np.clip((b_over_dmax - BAND_LOW_MAX) / (BAND_HIGH_MIN - BAND_LOW_MAX), 0.0, 1.0))


# --------------------------------------------------------------------------------------------
# Smooth building blocks
# --------------------------------------------------------------------------------------------


def smoothstep(xi: np.ndarray) -> np.ndarray:
    """3 xi^2 - 2 xi^3 on [0, 1], 0 below and 1 above: a C1 transition."""
    x = np.clip(xi, 0.0, 1.0)
    return x * x * (3.0 - 2.0 * x)


def unit_pulse(xi: np.ndarray) -> np.ndarray:
    """(xi e^(1 - xi))^2 for xi >= 0, else 0: a one-sided pulse, peak 1 at xi = 1, zero slope at
    the start, exponential tail (about 4.4 % of the peak at xi = 4)."""
    x = np.maximum(xi, 0.0)
    return (x * np.exp(1.0 - x)) ** 2


def unit_hump(xi: np.ndarray) -> np.ndarray:
    """xi e^(1 - xi) for xi >= 0, else 0: peak 1 at xi = 1, slower tail than the pulse."""
    x = np.maximum(xi, 0.0)
    return x * np.exp(1.0 - x)


def refined_max(
    fn: Callable[[np.ndarray], np.ndarray], t_lo: float, t_hi: float, n: int = 4001
) -> tuple[float, float]:
    """Maximum of a continuous scalar function of time on [t_lo, t_hi].

    A fine grid finds the highest sample; a bounded scalar minimisation between its neighbours
    refines it (the truth is the continuous model's maximum, not a sampled one).

    Returns
    -------
    t_max : float, s
    value : float
        ``fn(t_max)``.
    """
    t = np.linspace(t_lo, t_hi, n)
    values = fn(t)
    i = int(np.argmax(values))
    best_t, best = float(t[i]), float(values[i])
    lo, hi = float(t[max(i - 1, 0)]), float(t[min(i + 1, n - 1)])
    if hi > lo:
        res = minimize_scalar(
            lambda s: -float(fn(np.array([s]))[0]), bounds=(lo, hi), method="bounded",
            options={"xatol": 1e-13 * max(1.0, abs(hi))},
        )
        if -res.fun > best:
            best_t, best = float(res.x), float(-res.fun)
    return best_t, best


# --------------------------------------------------------------------------------------------
# 1. Front kinematics
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Front:
    """Front position x_f(t) = u0 t - d t^2 / 2 for 0 <= t <= t_a, x_b afterwards.

    A constant deceleration d (basal friction exceeding the downslope gravity) from the gate
    (x = 0) to the barrier face x_b. Before the gate opens the front is at the gate.

    Parameters
    ----------
    barrier_x_m : float, m
        x_b, the barrier face.
    velocity_m_s : float, m/s
        v, the frontal velocity at impact (the truth's ``velocity_m_s``).
    deceleration_m_s2 : float, m/s^2
        d > 0.
    """

    barrier_x_m: float
    velocity_m_s: float
    deceleration_m_s2: float

    @property
    def arrival_time_s(self) -> float:
        """t_a, s: the root of x_b = v t_a + d t_a^2 / 2 (the motion read backwards from impact)."""
        v, d, xb = self.velocity_m_s, self.deceleration_m_s2, self.barrier_x_m
        return 2.0 * xb / (v + np.sqrt(v * v + 2.0 * d * xb))  # cancellation-free root

    @property
    def initial_velocity_m_s(self) -> float:
        """u0 = v + d t_a, m/s: the front speed at the gate."""
        return self.velocity_m_s + self.deceleration_m_s2 * self.arrival_time_s


def front_position(t: np.ndarray, front: Front) -> np.ndarray:
    """x_f(t), m (see :class:`Front`)."""
    tc = np.clip(t, 0.0, front.arrival_time_s)
    return front.initial_velocity_m_s * tc - 0.5 * front.deceleration_m_s2 * tc * tc


def front_velocity(t: np.ndarray, front: Front) -> np.ndarray:
    """dx_f/dt, m/s: u0 - d t while the front runs, 0 before the gate opens and after impact."""
    t = np.asarray(t, dtype=float)
    running = (t >= 0.0) & (t <= front.arrival_time_s)
    return np.where(running, front.initial_velocity_m_s - front.deceleration_m_s2 * t, 0.0)


def passage_time(x_m: float, front: Front) -> float:
    """Time the front passes x (0 <= x <= x_b), s: the root of x_f(t) = x."""
    u0, d = front.initial_velocity_m_s, front.deceleration_m_s2
    return 2.0 * x_m / (u0 + np.sqrt(u0 * u0 - 2.0 * d * x_m))


# --------------------------------------------------------------------------------------------
# 2. Approach depth at the depth station
# --------------------------------------------------------------------------------------------


def shock_speed(
    velocity_m_s: float, depth_m: float, shock_depth_m: float, open_fraction: float, outflow_ratio: float
) -> float:
    """Upstream speed s of the reflected shock, m/s, from the mass balance across it.

    Reference paper eq. 3 with rho1 = rho2 = rho0, h2 = h1, u1 = 0 (dead zone) and
    u2 = alpha_u u0: ``h0 (u0 + s) = h1 s + B h1 alpha_u u0``, so
    ``s = u0 (h0 - B alpha_u h1) / (h1 - h0)``; B = 0 is the check dam. Positive only when
    A B alpha_u < 1 (README, Reduction: the shock travels upstream).

    Parameters
    ----------
    velocity_m_s : float, m/s
        u0 = v.
    depth_m, shock_depth_m : float, m
        h0 = h and h1 (> h0).
    open_fraction : float, -
        B = n_slits b / w.
    outflow_ratio : float, -
        alpha_u = u2/u0, the speed of the flow through the slits relative to the incoming flow.
    """
    if shock_depth_m <= depth_m:
        raise ValueError("the depth behind the shock must exceed the approach depth")
    s = velocity_m_s * (depth_m - open_fraction * outflow_ratio * shock_depth_m) / (shock_depth_m - depth_m)
    if s <= 0:
        raise ValueError("no upstream shock: A B alpha_u >= 1")
    return float(s)


@dataclass(frozen=True)
class DepthHistory:
    """Flow depth h(t) at the depth station.

    ``h(t) = h f((t - t_s)/tau)`` with the surge shape ``f(xi) = (xi e^(1-xi))^q`` (steep rise,
    maximum exactly h at ``t_s + tau``, thinning tail) until the reflected shock arrives at
    ``t_sh``; across the shock it rises (C1 smoothstep over ``shock_rise_s``) to the plateau h1;
    from ``drain_start_s`` it falls (smoothstep over ``drain_time_s``) to the residual deposit.

    Parameters
    ----------
    depth_m : float, m
        h, the maximum before the shock (the truth's ``depth_m``).
    front_passage_s : float, s
        t_s, when the front passes the station.
    peak_delay_s : float, s
        tau; the surge peaks at t_s + tau, which must come before t_sh.
    surge_exponent : float, -
        q in (0, 1]; smaller is a blunter surge.
    shock_arrival_s : float, s
        t_sh = t_a + (x_b - x_station)/s.
    shock_depth_m : float, m
        h1, the depth behind the shock (the truth's ``shock_depth_m``).
    shock_rise_s : float, s
    residual_depth_m : float, m
    drain_start_s, drain_time_s : float, s
    """

    depth_m: float
    front_passage_s: float
    peak_delay_s: float
    surge_exponent: float
    shock_arrival_s: float
    shock_depth_m: float
    shock_rise_s: float
    residual_depth_m: float
    drain_start_s: float
    drain_time_s: float

    @property
    def peak_time_s(self) -> float:
        """When the surge peaks at h, s."""
        return self.front_passage_s + self.peak_delay_s


def surge_depth(t: np.ndarray, depth: DepthHistory) -> np.ndarray:
    """The surge part of h(t), m, as if no shock came."""
    xi = (np.asarray(t, dtype=float) - depth.front_passage_s) / depth.peak_delay_s
    return depth.depth_m * unit_hump(xi) ** depth.surge_exponent


def approach_depth(t: np.ndarray, depth: DepthHistory) -> np.ndarray:
    """h(t) at the depth station, m (see :class:`DepthHistory`)."""
    t = np.asarray(t, dtype=float)
    surge = surge_depth(t, depth)
    jump = smoothstep((t - depth.shock_arrival_s) / depth.shock_rise_s)
    drain = smoothstep((t - depth.drain_start_s) / depth.drain_time_s)
    held = depth.shock_depth_m - (depth.shock_depth_m - depth.residual_depth_m) * drain
    return surge + (held - surge) * jump


# --------------------------------------------------------------------------------------------
# 3. Material height at the barrier face
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FaceHeight:
    """Height eta(t) of material at the barrier face, m.

    With u = t - t_a: 0 for u < 0; ``R (1 - (1 - u/T_R)^m)`` up to the runup time T_R (a jet
    that climbs fast, then the pile-up slowing to the maximum R with zero slope); then a
    Gaussian settling ``eta_s + (R - eta_s) exp(-((u - T_R)/T_s)^2)`` to the static deposit
    height eta_s.

    Parameters
    ----------
    arrival_time_s : float, s
        t_a.
    runup_m : float, m
        R = max eta (the truth's ``runup_m``).
    runup_time_s : float, s
        T_R.
    rise_exponent : float, -
        m >= 1; sets how high the material already stands at the frontal spike.
    deposit_m : float, m
        eta_s < R.
    settle_time_s : float, s
        T_s.
    """

    arrival_time_s: float
    runup_m: float
    runup_time_s: float
    rise_exponent: float
    deposit_m: float
    settle_time_s: float


def face_height(t: np.ndarray, face: FaceHeight) -> np.ndarray:
    """eta(t), m (see :class:`FaceHeight`)."""
    u = np.asarray(t, dtype=float) - face.arrival_time_s
    xi = np.clip(u / face.runup_time_s, 0.0, 1.0)
    rising = face.runup_m * (1.0 - (1.0 - xi) ** face.rise_exponent)
    after = np.maximum(u - face.runup_time_s, 0.0) / face.settle_time_s
    settling = face.deposit_m + (face.runup_m - face.deposit_m) * np.exp(-after * after)
    return np.where(u < 0.0, 0.0, np.where(u <= face.runup_time_s, rising, settling))


def rise_exponent_for(front_height_m: float, spike_time_s: float, runup_m: float, runup_time_s: float) -> float:
    """The exponent m for which eta(t_a + spike_time) = front_height: the face is already
    covered to about the flow depth when the frontal spike peaks (the front arrives with its
    depth), so the lowest sensor sees the spike."""
    return float(np.log1p(-front_height_m / runup_m) / np.log1p(-spike_time_s / runup_time_s))


# --------------------------------------------------------------------------------------------
# 4. Pressure on the barrier face
# --------------------------------------------------------------------------------------------

#: The pressure profile rule, stated in truth.json.
PRESSURE_PROFILE_RULE = (
    "p(z, t) = p0(t) * max(0, 1 - z / eta(t)), z the height on the face, eta(t) the material "
    "height at the face (0 before impact); a sensor reads p at its centre height; "
    "F'(t) = integral_0^H p dz = p0 * (eta/2 if eta <= H else H - H^2/(2 eta)), H = barrier height"
)


@dataclass(frozen=True)
class FaceLoad:
    """Pressure on the barrier face.

    ``p0(t) = A_s pulse((t - t_a)/tau_s) + A_d hump((t - t_a)/T_d) + k_s eta(t)`` is the pressure
    at the bed: the frontal spike (momentum of the arriving front), the dynamic load of the
    following flow, and the earth pressure of the material standing at the face
    (``k_s = K rho g cos(theta)``). The profile over the face is :data:`PRESSURE_PROFILE_RULE`.

    Parameters
    ----------
    face : FaceHeight
    spike_pa : float, Pa
        A_s.
    spike_time_s : float, s
        tau_s, time from impact to the spike's peak (the spike is ~1.5 tau_s wide at half height).
    dynamic_pa : float, Pa
        A_d.
    dynamic_time_s : float, s
        T_d, time from impact to the dynamic load's peak.
    static_gradient_pa_m : float, Pa/m
        k_s = K rho g cos(theta).
    """

    face: FaceHeight
    spike_pa: float
    spike_time_s: float
    dynamic_pa: float
    dynamic_time_s: float
    static_gradient_pa_m: float


def base_pressure(t: np.ndarray, load: FaceLoad) -> np.ndarray:
    """p0(t), Pa: the face pressure at the bed (see :class:`FaceLoad`)."""
    u = np.asarray(t, dtype=float) - load.face.arrival_time_s
    spike = load.spike_pa * unit_pulse(u / load.spike_time_s)
    dynamic = load.dynamic_pa * unit_hump(u / load.dynamic_time_s)
    return spike + dynamic + load.static_gradient_pa_m * face_height(t, load.face)


def profile_factor(z_m: float | np.ndarray, eta_m: np.ndarray) -> np.ndarray:
    """max(0, 1 - z/eta), with 0 where eta = 0."""
    eta = np.asarray(eta_m, dtype=float)
    safe = np.where(eta > 0.0, eta, 1.0)
    return np.where(eta > 0.0, np.maximum(0.0, 1.0 - z_m / safe), 0.0)


def face_pressure(z_m: float | np.ndarray, t: np.ndarray, load: FaceLoad) -> np.ndarray:
    """p(z, t), Pa (:data:`PRESSURE_PROFILE_RULE`); ``z_m`` and ``t`` broadcast."""
    return base_pressure(t, load) * profile_factor(z_m, face_height(t, load.face))


def force_per_width(t: np.ndarray, load: FaceLoad, barrier_height_m: float) -> np.ndarray:
    """F'(t) = integral_0^H p(z, t) dz, N/m, in closed form (:data:`PRESSURE_PROFILE_RULE`).

    The linear profile integrates to the triangle p0 eta/2 while the material is below the crest
    H, and to the trapezium p0 (H - H^2/(2 eta)) when it stands higher.
    """
    eta = face_height(t, load.face)
    H = barrier_height_m
    safe = np.where(eta > 0.0, eta, 1.0)
    lever = np.where(eta <= H, 0.5 * eta, H - H * H / (2.0 * safe))
    return base_pressure(t, load) * lever


def spike_window(load: FaceLoad) -> tuple[float, float]:
    """The interval holding the frontal spike, s: from impact to 6 tau_s after it (the pulse is
    below 0.2 % of its peak by then). P_peak is the maximum of the lowest sensor in it."""
    t_a = load.face.arrival_time_s
    return t_a, t_a + 6.0 * load.spike_time_s


def frontal_peak(load: FaceLoad, z_m: float) -> tuple[float, float]:
    """Time, s, and value, Pa, of the frontal-impact peak of p(z, t) (in :func:`spike_window`)."""
    lo, hi = spike_window(load)
    return refined_max(lambda t: face_pressure(z_m, t, load), lo, hi, n=2001)


def sustained_peak(load: FaceLoad, z_m: float, t_end_s: float) -> tuple[float, float]:
    """Time, s, and value, Pa, of the largest p(z, t) after the spike window, up to t_end."""
    _, lo = spike_window(load)
    return refined_max(lambda t: face_pressure(z_m, t, load), lo, t_end_s, n=8001)


def force_peak(load: FaceLoad, barrier_height_m: float, t_end_s: float) -> tuple[float, float]:
    """Time, s, and value, N/m, of the maximum of F'(t) after impact."""
    t_a = load.face.arrival_time_s
    return refined_max(lambda t: force_per_width(t, load, barrier_height_m), t_a, t_end_s, n=8001)


def solve_face_load(
    face: FaceHeight,
    *,
    p_peak_pa: float,
    f_peak_n_per_m: float,
    lowest_sensor_m: float,
    barrier_height_m: float,
    spike_time_s: float,
    dynamic_time_s: float,
    static_gradient_pa_m: float,
    t_end_s: float,
    max_sustained_ratio: float = 0.85,
    iterations: int = 30,
) -> FaceLoad:
    """The spike and dynamic amplitudes that give the target peaks.

    ``max_t p(z1, t)`` in the spike window equals ``p_peak_pa`` and ``max_t F'(t)`` equals
    ``f_peak_n_per_m``. Each peak is monotonic in its own amplitude, so each is a root found
    with Brent's method; the two couple weakly (the spike adds a little to F' and the dynamic
    part to the spike's peak), so they are solved alternately until both stop changing.

    Parameters
    ----------
    face : FaceHeight
    p_peak_pa : float, Pa
        alpha1 rho v^2.
    f_peak_n_per_m : float, N/m
        alpha2 rho v^2 h.
    lowest_sensor_m : float, m
        z1, the centre height of the lowest barrier sensor.
    barrier_height_m : float, m
    spike_time_s, dynamic_time_s : float, s
    static_gradient_pa_m : float, Pa/m
    t_end_s : float, s
        End of the record; maxima are searched up to it.
    max_sustained_ratio : float, -
        The lowest sensor's largest reading after the spike must stay below this fraction of
        P_peak, so that P_peak is unambiguously the frontal peak (README, Reduction).

    Raises
    ------
    ValueError
        If no amplitudes reach the targets, or the frontal peak would not dominate.
    """

    def build(spike: float, dynamic: float) -> FaceLoad:
        return FaceLoad(face, spike, spike_time_s, dynamic, dynamic_time_s, static_gradient_pa_m)

    def force_error(dynamic: float, spike: float) -> float:
        return force_peak(build(spike, dynamic), barrier_height_m, t_end_s)[1] - f_peak_n_per_m

    def spike_error(spike: float, dynamic: float) -> float:
        return frontal_peak(build(spike, dynamic), lowest_sensor_m)[1] - p_peak_pa

    spike, dynamic = p_peak_pa, 0.0
    for _ in range(iterations):
        dynamic_new = brentq(force_error, 0.0, 50.0 * f_peak_n_per_m / face.runup_m, args=(spike,),
                             xtol=1e-12, rtol=1e-15)
        spike_new = brentq(spike_error, 0.0, 200.0 * p_peak_pa, args=(dynamic_new,), xtol=1e-12, rtol=1e-15)
        converged = abs(spike_new - spike) <= 1e-12 * spike_new and abs(dynamic_new - dynamic) <= 1e-12 * max(dynamic_new, 1.0)
        spike, dynamic = spike_new, dynamic_new
        if converged:
            break
    load = build(spike, dynamic)
    ratio = sustained_peak(load, lowest_sensor_m, t_end_s)[1] / p_peak_pa
    if ratio > max_sustained_ratio:
        raise ValueError(
            f"the lowest sensor's sustained load reaches {ratio:.2f} of P_peak (limit "
            f"{max_sustained_ratio}); the runup is too low for alpha2/alpha1 with this profile"
        )
    return load


# --------------------------------------------------------------------------------------------
# 5. Basal sensors at the depth station
# --------------------------------------------------------------------------------------------


def basal_normal_stress(depth_m: np.ndarray, density_kg_m3: float, inclination_deg: float) -> np.ndarray:
    """sigma = rho g cos(theta) h, Pa: the weight of the column normal to the bed."""
    return density_kg_m3 * G_M_S2 * np.cos(np.radians(inclination_deg)) * np.asarray(depth_m, dtype=float)


@dataclass(frozen=True)
class PorePressureRatio:
    """lambda(t) = u/sigma at the basal station.

    From the front passage t_s, ``lambda`` rises from the drier, coarser front's value to the
    body's (``1 - exp(-(t - t_s)/tau_r)``); from ``dissipation_start_s`` the excess pore pressure
    of the deposit dissipates (``exp(-(t - t_d)/tau_d)``) toward hydrostatic, ``rho_f / rho``.

    Parameters
    ----------
    front, body, hydrostatic : float, -
    front_passage_s, rise_time_s, dissipation_start_s, dissipation_time_s : float, s
    """

    front: float
    body: float
    hydrostatic: float
    front_passage_s: float
    rise_time_s: float
    dissipation_start_s: float
    dissipation_time_s: float


def pore_pressure_ratio(t: np.ndarray, ratio: PorePressureRatio) -> np.ndarray:
    """lambda(t), - (see :class:`PorePressureRatio`); 0 before the front passes."""
    t = np.asarray(t, dtype=float)
    since_front = np.maximum(t - ratio.front_passage_s, 0.0)
    flowing = ratio.front + (ratio.body - ratio.front) * -np.expm1(-since_front / ratio.rise_time_s)
    since_stop = np.maximum(t - ratio.dissipation_start_s, 0.0)
    decay = np.exp(-since_stop / ratio.dissipation_time_s)
    value = ratio.hydrostatic + (flowing - ratio.hydrostatic) * decay
    return np.where(t < ratio.front_passage_s, 0.0, value)


def pore_pressure(normal_stress_pa: np.ndarray, ratio_t: np.ndarray) -> np.ndarray:
    """u = lambda sigma, Pa."""
    return np.asarray(ratio_t, dtype=float) * np.asarray(normal_stress_pa, dtype=float)


# --------------------------------------------------------------------------------------------
# Trigger and sensor readings
# --------------------------------------------------------------------------------------------


def trigger_voltage(t: np.ndarray, level_v: float, fall_s: float | None = None) -> np.ndarray:
    """The gate's trigger line, V: ``level_v`` from t = 0 (the gate opening) until ``fall_s``,
    0 otherwise.

    Parameters
    ----------
    t : ndarray, s
    level_v : float, V
    fall_s : float, s, optional
        End of the pulse (> 0); without it the line stays high. A pulse gives a camera LED
        wired to the line two sync events, its rising and falling edge.
    """
    t = np.asarray(t, dtype=float)
    high = t >= 0.0 if fall_s is None else (t >= 0.0) & (t < fall_s)
    return np.where(high, level_v, 0.0)


def raw_reading(
    engineering: np.ndarray,
    *,
    gain: float,
    offset: float,
    baseline_drift: float = 0.0,
    noise_std: float = 0.0,
    rng: np.random.Generator | None = None,
) -> np.ndarray:
    """What the DAQ stores for a sensor: raw = (value + drift - offset)/gain + noise/gain.

    The manifest calibration is ``engineering = gain * raw + offset`` (README, input contract);
    the sensor's zero-load reading sits ``baseline_drift`` (engineering units) away from the
    manifest offset, which the pipeline removes from the pre-trigger window. The noise is
    Gaussian with ``noise_std`` in engineering units.

    Parameters
    ----------
    engineering : ndarray
        The true physical value in the manifest's unit.
    gain, offset : float
        Manifest calibration.
    baseline_drift, noise_std : float
        In the manifest's unit.
    rng : numpy.random.Generator, optional
        Required when ``noise_std > 0``.
    """
    value = np.asarray(engineering, dtype=float) + baseline_drift
    if noise_std > 0.0:
        if rng is None:
            raise ValueError("noise_std > 0 needs a random generator")
        value = value + rng.normal(0.0, noise_std, value.shape)
    return (value - offset) / gain
