"""Calibration of the momentum model (eq. 5) to measured or DEM depth ratios. No I/O.

The outflow ratio alpha_u = u2/u0 (and optionally the earth-pressure coefficient k) is fitted by
least squares on H = h1/h0, the residuals being H_model - H_measured, with the exact Jacobian
from implicit differentiation of the cubic (:func:`~pipeline.analytical.momentum.momentum_runup_gradient`).
The standard errors come from the Jacobian at the optimum, cov = s^2 (J^T J)^-1 with
s^2 = RSS/(n - p), and the confidence interval from Student's t with n - p degrees of freedom.

During the fit the model is the cubic's root with A > 1 continued across the admissibility
boundary (smooth in the parameters), so a point past the Froude limit does not break the least
squares; the points without an upstream shock at the optimum are reported, and the reported
model values and deviations are NaN there, as :func:`momentum_runup` gives.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import optimize, stats

from pipeline.analytical.momentum import momentum_runup_gradient, solve_momentum

__all__ = ["MomentumFit", "fit_alpha_u"]


@dataclass(frozen=True)
class MomentumFit:
    """Result of :func:`fit_alpha_u`.

    Attributes
    ----------
    alpha_u, alpha_u_se : float, dimensionless
        Fitted u2/u0 and its standard error (inf if the data cannot determine it, e.g. only
        check dams; NaN with as many points as parameters).
    alpha_u_ci : tuple of float
        Confidence interval (``confidence`` level) of alpha_u.
    k, k_se : float, dimensionless
        Earth-pressure coefficient: fitted (``fit_k``) or the fixed value, whose se is NaN.
    k_ci : tuple of float
        Its confidence interval (NaN, NaN) when fixed.
    confidence : float
        Level of the intervals (0.95).
    n_points, dof : int
        Points used and degrees of freedom n - p.
    used : ndarray of bool
        Per input point: finite froude, B, H_measured > 0 and density ratio.
    inadmissible : ndarray of bool
        Per input point: used, but no upstream shock at the optimum (model NaN there).
    H_model : ndarray, dimensionless
        Per input point: model H at the optimum; NaN where unused or inadmissible.
    residuals : ndarray, dimensionless
        Per used point, in input order: model root H minus measured H.
    relative_deviation : ndarray, dimensionless
        Per input point: (H_model - H_measured)/H_measured; NaN where H_model is.
    max_relative_deviation : float, dimensionless
        Maximum of ``|relative_deviation|`` (NaN if no admissible point).
    rms_residual : float, dimensionless
    success : bool
    message : str
        The optimiser's message, plus any caveat (a parameter at its bound, not identifiable).
    """

    alpha_u: float
    alpha_u_se: float
    alpha_u_ci: tuple[float, float]
    k: float
    k_se: float
    k_ci: tuple[float, float]
    confidence: float
    n_points: int
    dof: int
    used: np.ndarray
    inadmissible: np.ndarray
    H_model: np.ndarray
    residuals: np.ndarray
    relative_deviation: np.ndarray
    max_relative_deviation: float
    rms_residual: float
    success: bool
    message: str


def fit_alpha_u(froude, B, H_measured, k=1.0, density_ratio=1.0, fit_k=False, *,
                alpha_u_bounds=(0.0, 1.5), k_bounds=(0.05, 20.0),
                confidence=0.95) -> MomentumFit:
    """Fit alpha_u (and optionally k) of eq. 5 to measured depth ratios by least squares.

    Parameters
    ----------
    froude : array_like, dimensionless
        Approach Froude number per point.
    B : array_like, dimensionless
        Open fraction per point, in [0, 1].
    H_measured : array_like, dimensionless
        Measured h1/h0 (shock-depth ratio, or a DEM's), per point; NaN points are skipped.
    k : float, dimensionless
        Earth-pressure coefficient: fixed, or the start value when ``fit_k``.
    density_ratio : array_like, dimensionless
        rho1/rho0, scalar or per point.
    fit_k : bool
        Fit k as well.
    alpha_u_bounds, k_bounds : tuple of float
        Bounds of the fitted parameters.
    confidence : float
        Level of the confidence intervals.

    Returns
    -------
    MomentumFit

    Raises
    ------
    ValueError
        With fewer usable points than fitted parameters.
    """
    fr, b, h, r = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in
                                        (froude, B, H_measured, density_ratio)))
    fr, b, h, r = (np.atleast_1d(v) for v in (fr, b, h, r))
    with np.errstate(invalid="ignore"):
        used = (np.isfinite(fr) & np.isfinite(b) & np.isfinite(h) & np.isfinite(r)
                & (fr >= 0) & (b >= 0) & (b <= 1) & (h > 0) & (r > 0))
    n_par = 2 if fit_k else 1
    n = int(used.sum())
    if n < n_par:
        raise ValueError(f"need at least {n_par} point(s) with finite froude, B and measured H "
                         f"> 0 to fit, got {n}")
    fu, bu, hu, ru = fr[used], b[used], h[used], r[used]
    lower = [alpha_u_bounds[0]] + ([k_bounds[0]] if fit_k else [])
    upper = [alpha_u_bounds[1]] + ([k_bounds[1]] if fit_k else [])

    def params(theta):
        return theta[0], (theta[1] if fit_k else k)

    def residuals(theta):
        a, kk = params(theta)
        return solve_momentum(fu, bu, a, kk, ru).H_root - hu

    def jacobian(theta):
        a, kk = params(theta)
        d_a, d_k = momentum_runup_gradient(fu, bu, a, kk, ru)
        return np.column_stack([d_a, d_k] if fit_k else [d_a])

    start = _grid_start(residuals, lower, upper, fit_k)
    sol = optimize.least_squares(residuals, start, jac=jacobian, bounds=(lower, upper),
                                 method="trf", x_scale="jac", ftol=1e-15, xtol=1e-15,
                                 gtol=1e-15, max_nfev=200)
    se, note = _standard_errors(sol.jac, sol.fun, n, n_par)
    dof = n - n_par
    tq = stats.t.ppf(0.5 + confidence / 2.0, dof) if dof > 0 else np.nan
    at_bound = [name for name, x, lo, hi in zip(("alpha_u", "k"), sol.x, lower, upper, strict=False)
                if np.isclose(x, lo, rtol=0, atol=1e-10) or np.isclose(x, hi, rtol=0, atol=1e-10)]
    # the optimiser's own message only when it did not converge (status <= 0); on success it is
    # a termination note ("`xtol` termination condition is satisfied") a user cannot act on
    messages = ([sol.message] if sol.status <= 0 else []) + ([note] if note else []) + (
        [f"{', '.join(at_bound)} at its bound: the interval is not reliable"] if at_bound else [])

    a_opt, k_opt = params(sol.x)
    model = solve_momentum(fr, np.where(used, b, 0.0), a_opt, k_opt, np.where(used, r, 1.0))
    H_model = np.where(used, model.H, np.nan)
    with np.errstate(invalid="ignore", divide="ignore"):
        rel = (H_model - h) / h
    finite_rel = np.abs(rel[np.isfinite(rel)])

    def ci(value, err):
        return (float(value - tq * err), float(value + tq * err))

    return MomentumFit(
        alpha_u=float(a_opt), alpha_u_se=float(se[0]), alpha_u_ci=ci(a_opt, se[0]),
        k=float(k_opt), k_se=float(se[1]) if fit_k else np.nan,
        k_ci=ci(k_opt, se[1]) if fit_k else (np.nan, np.nan), confidence=confidence,
        n_points=n, dof=dof, used=used, inadmissible=used & ~model.admissible,
        H_model=H_model, residuals=sol.fun.copy(), relative_deviation=rel,
        max_relative_deviation=float(finite_rel.max()) if finite_rel.size else np.nan,
        rms_residual=float(np.sqrt(np.mean(sol.fun ** 2))), success=bool(sol.success),
        message="; ".join(messages))


def _grid_start(residuals, lower, upper, fit_k):
    """Best point of a coarse grid over the bounds: a start away from poor local minima."""
    alphas = np.linspace(lower[0], upper[0], 31)
    ks = np.geomspace(lower[1], upper[1], 13) if fit_k else [None]
    best, best_cost = None, np.inf
    for kk in ks:
        for a in alphas:
            theta = np.array([a] if kk is None else [a, kk])
            cost = float(np.sum(residuals(theta) ** 2))
            if cost < best_cost:
                best, best_cost = theta, cost
    return best


def _standard_errors(jac, fun, n, n_par):
    """Standard errors sqrt(diag(s^2 (J^T J)^-1)), s^2 = RSS/(n - p); inf if not identifiable."""
    if n <= n_par:
        return np.full(n_par, np.nan), "as many points as parameters: no standard error"
    s2 = float(fun @ fun) / (n - n_par)
    jtj = jac.T @ jac
    if np.linalg.matrix_rank(jtj, tol=1e-12 * max(np.abs(jtj).max(), 1e-300)) < n_par:
        return np.full(n_par, np.inf), "the data do not determine every parameter (e.g. B = 0 only)"
    return np.sqrt(np.diag(np.linalg.inv(jtj)) * s2), ""
