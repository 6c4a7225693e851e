r"""Momentum approach for the runup against a slit dam (reference paper, eqs. 1-5; definitions: README, "Analytical models").

Derivation of eq. 5
-------------------
A steady, uniform flow of depth h0, density rho0 and velocity u0 meets the dam; a shock forms
and travels upstream at speed s (s > 0 upstream). Behind it, a fraction 1 - B of the width is a
dead zone (velocity u1) and a fraction B flows on through the slits (velocity u2). Mass and
momentum across the shock (paper, eqs. 3 and 4; the check dam, eqs. 1 and 2, is B = 0):

.. math::

    \rho_0 h_0 (u_0 + s) &= (1 - B)\,\rho_1 h_1 (u_1 + s) + B\,\rho_2 h_2 (u_2 + s) \\
    \rho_0 h_0 u_0 (u_0 + s) + \int_0^{h_0}\!\sigma_{0xx}\,dz &=
        (1 - B)\Big[\rho_1 h_1 u_1 (u_1 + s) + \int_0^{h_1}\!\sigma_{1xx}\,dz\Big]
        + B\Big[\rho_2 h_2 u_2 (u_2 + s) + \int_0^{h_2}\!\sigma_{1xx}\,dz\Big]

With the paper's closures rho2 = rho1, h2 = h1, u1 = 0 (dead zone), u2 = alpha_u u0 (the
empirical outflow law, written ``a`` below) and the earth-pressure integral
int sigma_xx dz = k rho g h^2 / 2 on both sides, and with A = rho1 h1 / (rho0 h0),
H = h1/h0, Fr^2 = u0^2/(g h0):

* mass: u0 + s = A (s + B a u0), so the shock speed is

  .. math:: \sigma \equiv s/u_0 = \frac{1 - A B a}{A - 1};

* momentum, divided by rho0 h0 u0^2:
  (1 + sigma) + k/(2 Fr^2) = A B a (a + sigma) + k A H/(2 Fr^2). Substituting sigma,
  1 + sigma - A B a (a + sigma) = A [1 - 2Ba + Ba^2 - ABa^2 + AB^2a^2] / (A - 1), hence

  .. math:: Fr^2 \big[1 - 2Ba + Ba^2 - ABa^2 + AB^2a^2\big]
            = \tfrac{k}{2}\big[A H - H - 1 + A^{-1}\big]     \qquad \text{(eq. 5)}

Write c0 = 1 - 2Ba + Ba^2, beta = B(1 - B)a^2, F = 2 Fr^2/k and r = rho1/rho0 (so A = r H).
Eq. 5 times r A is the cubic

.. math:: G(A) = (A - 1)(A^2 - r) - r F A (c_0 - \beta A) = 0 ,

solved here in x = A - 1 (well conditioned as the jump vanishes, Fr -> 0):

.. math:: x^3 + (2 + rF\beta)\,x^2 + \big(1 - r - rF(e - \beta)\big)\,x - rFe = 0,
          \qquad e = c_0 - \beta = (1 - Ba)^2 .

Roots and admissibility
-----------------------
For F > 0 and Ba != 1: G(0) = r > 0, G(1) = -rF(1 - Ba)^2 < 0 and G(-inf) = -inf, so the
cubic has three real roots, one negative, one in (0, 1) and exactly one A > 1: the largest.
A shock travelling upstream needs A > 1 and A B a < 1 (then sigma > 0; definitions: README, "Analytical models").
Since G < 0 on (1, A+) and G > 0 beyond, A+ < A* = 1/(Ba) iff G(A*) > 0, and
G(A*) = (1 - Ba) A* [A*^2 - r - rF(1 - a)], so the model has a solution iff

.. math:: B a < 1 \quad\text{and}\quad r (B a)^2 \,[1 + F (1 - a)] < 1 .

For a < 1 this bounds the Froude number from above (the Froude limit, where the shock stops,
sigma -> 0, and H -> 1/(r B a)); for a > 1 and r (Ba)^2 >= 1 it bounds it from below.

Monotonicity (implicit differentiation of G at its largest root, where dG/dA > 0)
---------------------------------------------------------------------------------
* dA/dF has the sign of c0 - beta A; at the root (A - 1)(A^2 - r) = rFA(c0 - beta A), and A
  never crosses sqrt(r) as F varies unless c0 = beta sqrt(r). So H increases with Fr (and
  decreases with k) iff c0 > beta sqrt(r), which always holds where admissible when
  alpha_u <= 1 or rho1/rho0 <= 1; if c0 < beta sqrt(r) (only for alpha_u > 1 and
  rho1/rho0 > 1) H decreases with Fr, from 1/sqrt(r); if equal, H = 1/sqrt(r) for every Fr.
* dA/dB has the sign of a [a (1 - A) + 2 (A B a - 1)] < 0: H decreases with B (alpha_u > 0).
* dA/da has the sign of B [a (1 - A) + (A B a - 1)] < 0: H decreases with alpha_u (B > 0).

Limits: B = 0 is Faug's (2015) check-dam jump, Fr^2 = (k/2)(A - 1)(A H - 1)/A, i.e.
Fr^2 = (k/2)(H - 1)^2 (H + 1)/H for r = 1; as Fr -> 0, A -> max(1, sqrt(r)), so H -> 1 for
r = 1 (H - 1 ~ Fr (1 - Ba)/sqrt(k)). At Fr = 0 the functions return that limit.

The model is written for a horizontal channel; the pipeline feeds it the results' Froude
number Fr = v / sqrt(g h cos theta) (README, "Analytical models").

References: the reference paper (``../shared/reference/impact-dynamics-slit-dam.txt``), eqs. 1-5;
T. Faug (2015), Depth-averaged analytic solutions for free-surface granular flows impacting
rigid walls down inclines, Phys. Rev. E 92, 062310.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "MomentumSolution",
    "faug_froude",
    "momentum_admissible",
    "momentum_froude",
    "momentum_froude_range",
    "momentum_residual",
    "momentum_runup",
    "momentum_runup_froude_limit",
    "momentum_runup_gradient",
    "momentum_shock_speed",
    "solve_momentum",
]

#: Newton steps polishing the closed-form root (which is already correct to ~1e-15: one is a
#: safety margin; tests/benchmarks/bench_analytical.py measures 0, 1 and 2).
DEFAULT_NEWTON_STEPS = 1
#: Cases per block of the vectorised solver (a block's ~40 temporaries stay in the CPU cache).
_BLOCK = 16384


@dataclass(frozen=True)
class MomentumSolution:
    """Solution of eq. 5 for broadcast inputs (arrays of the broadcast shape).

    Attributes
    ----------
    H : ndarray, dimensionless
        h1/h0, the depth ratio behind the upstream shock; NaN where no admissible solution.
    shock_speed_over_u0 : ndarray, dimensionless
        s/u0, the upstream speed of the shock over the approach velocity; NaN where H is.
    admissible : ndarray of bool
        True where A > 1 and A B alpha_u < 1 (a shock travelling upstream exists).
    H_root : ndarray, dimensionless
        The root with A > 1 of the cubic, also where it is not admissible (continued smoothly
        across the admissibility boundary; used by the calibration); NaN only for NaN or
        non-finite inputs.
    """

    H: np.ndarray
    shock_speed_over_u0: np.ndarray
    admissible: np.ndarray
    H_root: np.ndarray


def _inputs(froude, B, alpha_u, k, density_ratio):
    """Broadcast float arrays, a mask of the finite cases, and domain checks (ValueError)."""
    fr, b, a, kk, r = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                            (froude, B, alpha_u, k, density_ratio)))
    finite = np.isfinite(fr) & np.isfinite(b) & np.isfinite(a) & np.isfinite(kk) & np.isfinite(r)
    for name, values, bad in (("froude", fr, fr < 0), ("B", b, (b < 0) | (b > 1)),
                              ("alpha_u", a, a < 0), ("k", kk, kk <= 0),
                              ("density_ratio", r, r <= 0)):
        if np.any(bad):
            raise ValueError(f"{name} = {values[bad].flat[0]!r} is out of the model's domain "
                             "(froude >= 0, 0 <= B <= 1, alpha_u >= 0, k > 0, density_ratio > 0)")
    return fr, b, a, kk, r, finite


def _out(value: np.ndarray):
    """A 0-d result as a numpy scalar, anything else as the array."""
    return value[()] if value.ndim == 0 else value


def _admissible(F, b, a, r, finite):
    """Eq. 5 has a root with A > 1 and A B a < 1 (derivation in the module docstring)."""
    ba = b * a
    return finite & (ba < 1) & (r * ba * ba * (1.0 + F * (1.0 - a)) < 1.0)


def _root_x(F, b, a, r, newton_steps):
    """x = A - 1 >= 0, the largest root of the cubic in x (module docstring), vectorised.

    Closed form, then Newton polishing. For F > 0 the roots are x_low < -1 < x_mid < 0 < x+
    and, as they sum to -(2 + r F beta), x_low has the largest magnitude. The trigonometric
    formula gives x_low to ~1e-8 (its angle is ill-conditioned when x_mid and x+ are close on
    the cubic's scale, as at large F, where that scale is r F beta, and at small F) and one
    Newton step takes it to rounding; x+ then follows from the deflated quadratic (Vieta:
    x_mid x+ = -c0/x_low, x_mid + x+ = (c1 - x_mid x+)/x_low) in its stable form. Taking x+
    straight from the trigonometric formula would lose up to 8 digits. G is convex for
    x > -(2 + r F beta)/3, which includes x >= 0, so the final Newton steps converge to x+.
    """
    ba = b * a
    beta = (b - b * b) * (a * a)
    e = (1.0 - ba) * (1.0 - ba)
    rF = r * F
    c2 = 2.0 + rF * beta
    c1 = 1.0 - r - rF * (e - beta)
    c0 = -rF * e

    def newton(x):
        dg = (3.0 * x + 2.0 * c2) * x + c1
        x_new = x - (((x + c2) * x + c1) * x + c0) / dg
        return np.where(dg > 0, x_new, x)  # dg = 0 only at the double root x = 0 of Fr = 0

    # depressed cubic t^3 + p t + q = 0 with x = t - c2/3; p < 0 (three distinct real roots)
    shift = c2 / 3.0
    p = c1 - c2 * shift
    q = (2.0 * shift * shift - c1) * shift + c0
    m = 2.0 * np.sqrt(-p / 3.0)
    phi = np.arccos(np.clip(3.0 * q / (p * m), -1.0, 1.0)) / 3.0
    # smallest root: m cos(phi + 2 pi/3) = -m cos(pi/3 - phi)
    x_low = newton(-m * np.cos(np.pi / 3.0 - phi) - shift)
    prod = -c0 / x_low  # x_mid x+; x_low < -1, never 0
    half_sum = 0.5 * (c1 - prod) / x_low  # (x_mid + x+)/2
    big = half_sum + np.copysign(np.sqrt(np.maximum(half_sum * half_sum - prod, 0.0)), half_sum)
    x = np.fmax(big, prod / big)  # fmax: prod/big is NaN only if big = prod = 0
    x = np.where(F == 0, np.maximum(np.sqrt(r) - 1.0, 0.0), np.maximum(x, 0.0))  # exact at Fr = 0
    for _ in range(newton_steps):
        x = np.maximum(newton(x), 0.0)
    return x


def solve_momentum(froude, B, alpha_u, k=1.0, density_ratio=1.0, *,
                   newton_steps: int = DEFAULT_NEWTON_STEPS) -> MomentumSolution:
    """Solve eq. 5 of the reference paper for H = h1/h0 and the shock speed, vectorised.

    Parameters
    ----------
    froude : array_like, dimensionless
        Fr = u0 / sqrt(g h0) of the approach flow, >= 0.
    B : array_like, dimensionless
        Open fraction of the dam, n_slits b / w, in [0, 1] (0: check dam).
    alpha_u : array_like, dimensionless
        u2/u0, the outflow velocity through the slits over the approach velocity, >= 0.
    k : array_like, dimensionless
        Earth-pressure coefficient, > 0 (1: hydrostatic).
    density_ratio : array_like, dimensionless
        rho1/rho0, density behind the shock over the approach density, > 0.
    newton_steps : int
        Newton steps polishing the closed-form root (0 gives the bare closed form).

    Returns
    -------
    MomentumSolution
        Arrays of the broadcast shape; NaN where no admissible solution exists or an input is
        NaN or infinite.

    Raises
    ------
    ValueError
        If a finite input is outside its domain.
    """
    fr, b, a, kk, r, finite = _inputs(froude, B, alpha_u, k, density_ratio)
    shape = fr.shape
    flat = [np.ascontiguousarray(v).reshape(-1) for v in (fr, b, a, kk, r, finite)]
    n = flat[0].size
    H, sigma, H_root = np.empty(n), np.empty(n), np.empty(n)
    admissible = np.empty(n, dtype=bool)
    with np.errstate(all="ignore"):
        for start in range(0, n, _BLOCK):  # blocks that stay in cache: faster than whole arrays
            s = slice(start, start + _BLOCK)
            fr_s, b_s, a_s, k_s, r_s, finite_s = (v[s] for v in flat)
            F = 2.0 * fr_s * fr_s / k_s
            x = _root_x(F, b_s, a_s, r_s, newton_steps)
            A = 1.0 + x
            H_root[s] = np.where(finite_s, A / r_s, np.nan)
            admissible[s] = ok = _admissible(F, b_s, a_s, r_s, finite_s)
            H[s] = np.where(ok, H_root[s], np.nan)
            # mass balance, eq. 3 with u1 = 0, u2 = alpha_u u0: s/u0 = (1 - A B a)/(A - 1)
            sigma[s] = np.where(ok, (1.0 - A * b_s * a_s) / x, np.nan)
    return MomentumSolution(H=H.reshape(shape), shock_speed_over_u0=sigma.reshape(shape),
                            admissible=admissible.reshape(shape), H_root=H_root.reshape(shape))


def momentum_runup(froude, B, alpha_u, k=1.0, density_ratio=1.0):
    """Depth ratio H = h1/h0 behind the upstream shock at a slit dam (paper, eq. 5).

    h1 is the plateau depth behind the reflected shock (at a station upstream of the dam), not
    the runup at the face (README, "Analytical models"). Broadcasts over all arguments.

    Parameters
    ----------
    froude : array_like, dimensionless
        Approach Froude number u0 / sqrt(g h0), >= 0.
    B : array_like, dimensionless
        Open fraction n_slits b / w in [0, 1]; 0 is a check dam (Faug 2015).
    alpha_u : array_like, dimensionless
        Outflow velocity ratio u2/u0, >= 0.
    k : array_like, dimensionless
        Earth-pressure coefficient, > 0.
    density_ratio : array_like, dimensionless
        rho1/rho0, > 0.

    Returns
    -------
    float or ndarray, dimensionless
        H; NaN exactly where no shock travels upstream (not A > 1 and A B alpha_u < 1).

    Examples
    --------
    >>> [round(float(momentum_runup(fr, 0.0, 0.5)), 4) for fr in (1, 2, 4)]
    [2.1701, 3.494, 6.2524]
    """
    return _out(solve_momentum(froude, B, alpha_u, k, density_ratio).H)


def momentum_shock_speed(froude, B, alpha_u, k=1.0, density_ratio=1.0):
    """Upstream speed of the shock over the approach velocity, s/u0 = (1 - A B a)/(A - 1).

    From the mass balance across the shock (paper, eq. 3, with u1 = 0, u2 = alpha_u u0,
    rho2 = rho1, h2 = h1) at the root of eq. 5. Arguments as :func:`momentum_runup`.

    Returns
    -------
    float or ndarray, dimensionless
        s/u0 > 0; NaN where no admissible solution; +inf at Fr = 0 when rho1/rho0 <= 1.
    """
    return _out(solve_momentum(froude, B, alpha_u, k, density_ratio).shock_speed_over_u0)


def momentum_admissible(froude, B, alpha_u, k=1.0, density_ratio=1.0):
    """Whether eq. 5 has an admissible root: B a < 1 and r (B a)^2 [1 + F (1 - a)] < 1.

    F = 2 Fr^2 / k, r = rho1/rho0, a = alpha_u (derivation in the module docstring).

    Returns
    -------
    bool or ndarray of bool
    """
    fr, b, a, kk, r, finite = _inputs(froude, B, alpha_u, k, density_ratio)
    with np.errstate(all="ignore"):
        return _out(_admissible(2.0 * fr * fr / kk, b, a, r, finite))


def momentum_froude_range(B, alpha_u, k=1.0, density_ratio=1.0):
    """Froude numbers for which an upstream shock exists: fr_min < Fr < fr_max.

    From r (B a)^2 [1 + F (1 - a)] < 1 with F = 2 Fr^2/k and B a < 1 (module docstring).
    Where no Froude number is admissible both bounds are 0; NaN for NaN inputs. Fr = 0 itself
    (the limit Fr -> 0+) is admissible iff fr_min = 0 < fr_max and r (B a)^2 < 1.

    Parameters
    ----------
    B, alpha_u, k, density_ratio : array_like, dimensionless
        As in :func:`momentum_runup`.

    Returns
    -------
    fr_min, fr_max : float or ndarray, dimensionless
        fr_min > 0 only for alpha_u > 1 with r (B alpha_u)^2 >= 1; fr_max = inf when the shock
        exists at every Froude number above fr_min.
    """
    _, b, a, kk, r, finite = _inputs(0.0, B, alpha_u, k, density_ratio)
    with np.errstate(all="ignore"):
        ba = b * a
        m = r * ba * ba
        empty = ba >= 1
        # a < 1: F < (1/m - 1)/(1 - a); empty if m >= 1
        f_max = np.where(a < 1, np.where(m < 1, (1.0 / m - 1.0) / (1.0 - a), 0.0),
                         np.where((a == 1) & (m >= 1), 0.0, np.inf))
        # a > 1: F > (1 - 1/m)/(a - 1) when m > 1, else every F
        f_min = np.where((a > 1) & (m > 1), (1.0 - 1.0 / m) / (a - 1.0), 0.0)
        fr_max = np.where(finite, np.where(empty, 0.0, np.sqrt(kk * f_max / 2.0)), np.nan)
        fr_min = np.where(finite, np.where(empty, 0.0, np.sqrt(kk * f_min / 2.0)), np.nan)
    return _out(fr_min), _out(fr_max)


def momentum_runup_froude_limit(B, alpha_u, k=1.0, density_ratio=1.0):
    """The Froude number above which no upstream shock exists (eq. 5 has no admissible root).

    At the limit the shock stops (s -> 0) and H -> 1/(r B alpha_u). For alpha_u < 1:
    Fr_lim^2 = (k/2) [1/(r (B alpha_u)^2) - 1]/(1 - alpha_u); inf for B alpha_u = 0 or
    alpha_u >= 1 (then see :func:`momentum_froude_range` for a lower bound); 0 where no Froude
    number is admissible.

    Parameters
    ----------
    B, alpha_u, k, density_ratio : array_like, dimensionless
        As in :func:`momentum_runup`.

    Returns
    -------
    float or ndarray, dimensionless
    """
    return momentum_froude_range(B, alpha_u, k, density_ratio)[1]


def momentum_froude(H, B, alpha_u, k=1.0, density_ratio=1.0):
    """The Froude number for which H is the root of eq. 5 (the explicit inverse).

    Fr^2 = (k/2) (A - 1)(A H - 1) / (A (c0 - beta A)) with A = r H; eq. 5 solved for Fr.

    Parameters
    ----------
    H : array_like, dimensionless
        h1/h0.
    B, alpha_u, k, density_ratio : array_like, dimensionless
        As in :func:`momentum_runup`.

    Returns
    -------
    float or ndarray, dimensionless
        Fr >= 0; NaN where no non-negative Fr gives this H. Admissibility is not checked.
    """
    h, b, a, kk, r = (np.asarray(v, dtype=float) for v in (H, B, alpha_u, k, density_ratio))
    with np.errstate(all="ignore"):
        A = r * h
        c0 = 1.0 - 2.0 * b * a + b * a * a
        beta = b * (1.0 - b) * a * a
        fr2 = 0.5 * kk * (A - 1.0) * (A * h - 1.0) / (A * (c0 - beta * A))
        fr = np.where(fr2 >= 0, np.sqrt(np.abs(fr2)), np.nan)
    return _out(np.asarray(fr))


def faug_froude(H, k=1.0, density_ratio=1.0):
    """Faug's (2015) check-dam jump (horizontal, frictionless): Fr from H = h1/h0.

    Fr^2 = (k/2)(A - 1)(A H - 1)/A with A = r H; for r = 1, Fr^2 = (k/2)(H - 1)^2 (H + 1)/H.
    Eq. 5 at B = 0 reduces to it (the test of that is the point of this function).

    Returns
    -------
    float or ndarray, dimensionless
    """
    h, kk, r = (np.asarray(v, dtype=float) for v in (H, k, density_ratio))
    with np.errstate(all="ignore"):
        A = r * h
        fr2 = 0.5 * kk * (A - 1.0) * (A * h - 1.0) / A
        return _out(np.asarray(np.where(fr2 >= 0, np.sqrt(np.abs(fr2)), np.nan)))


def momentum_residual(H, froude, B, alpha_u, k=1.0, density_ratio=1.0):
    """Relative residual of eq. 5 at H: |LHS - RHS| over the sum of the terms' magnitudes.

    LHS = Fr^2 [1 - 2Ba + Ba^2 - ABa^2 + AB^2a^2], RHS = (k/2)[AH - H - 1 + 1/A], A = r H.
    Dividing by the sum of |term| makes it a backward error: ~1e-16 for a root correct to
    rounding.

    Returns
    -------
    float or ndarray, dimensionless
        NaN where H is NaN.
    """
    h, fr, b, a, kk, r = (np.asarray(v, dtype=float) for v in
                          (H, froude, B, alpha_u, k, density_ratio))
    with np.errstate(all="ignore"):
        A = r * h
        f2 = fr * fr
        ba, ba2 = b * a, b * a * a
        terms_lhs = (1.0, -2.0 * ba, ba2, -A * ba2, A * b * ba2)
        terms_rhs = (A * h, -h, -1.0, 1.0 / A)
        lhs = f2 * sum(terms_lhs)
        rhs = 0.5 * kk * sum(terms_rhs)
        scale = f2 * sum(np.abs(t) for t in terms_lhs) + 0.5 * kk * sum(np.abs(t) for t in terms_rhs)
        return _out(np.asarray(np.abs(lhs - rhs) / scale))


def momentum_runup_gradient(froude, B, alpha_u, k=1.0, density_ratio=1.0):
    """Derivatives of the root H (:attr:`MomentumSolution.H_root`) in alpha_u and k.

    Implicit differentiation of G(A) = (A - 1)(A^2 - r) - r F A (c0 - beta A) = 0:
    dH/dθ = -(dG/dθ)/(r dG/dA). Used as the calibration's exact Jacobian.

    Returns
    -------
    dH_dalpha_u, dH_dk : ndarray
        Of the broadcast shape; NaN for non-finite inputs.
    """
    fr, b, a, kk, r, finite = _inputs(froude, B, alpha_u, k, density_ratio)
    with np.errstate(all="ignore"):
        F = 2.0 * fr * fr / kk
        A = 1.0 + _root_x(F, b, a, r, DEFAULT_NEWTON_STEPS)
        c0 = 1.0 - 2.0 * b * a + b * a * a
        beta = b * (1.0 - b) * a * a
        dG_dA = (A * A - r) + 2.0 * A * (A - 1.0) - r * F * (c0 - 2.0 * beta * A)
        dG_da = -r * F * A * ((2.0 * b * a - 2.0 * b) - A * 2.0 * b * (1.0 - b) * a)
        dG_dk = r * F * A * (c0 - beta * A) / kk  # dF/dk = -F/k
        d_a = np.where(finite, -dG_da / (r * dG_dA), np.nan)
        d_k = np.where(finite, -dG_dk / (r * dG_dA), np.nan)
    return d_a, d_k
