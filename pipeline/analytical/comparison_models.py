"""Comparison models for the runup and the load on a dam (README, "Analytical models"). Pure numpy.

* Point-mass (energy) runup: a particle at speed v climbs v^2/(2g) above the flow surface,
  H = runup/h = 1 + Fr^2/2. Compared with the face runup ratio (``runup_ratio``).
* Hydraulic jump (Bélanger, with an earth-pressure coefficient k in the hydrostatic thrust):
  H = h1/h0 = (sqrt(1 + 8 Fr^2/k) - 1)/2. Compared with the shock-depth ratio, as eq. 5 is.
* Hydrodynamic + hydrostatic load per unit width:
  F' = alpha rho v^2 h + (k/2) rho g h^2 cos(theta), so the coefficient alpha2 = F'/(rho v^2 h)
  predicted by it is alpha + k/(2 Fr^2) with Fr^2 = v^2/(g h cos theta) (README, "Analytical models").

The Froude numbers here are those of the results table, Fr = v / sqrt(g h cos theta).
"""
from __future__ import annotations

import numpy as np

from pipeline.physics import G_M_S2

__all__ = ["energy_runup", "jump_runup", "load_model_alpha2", "load_model_force"]


def _out(value) -> float | np.ndarray:
    value = np.asarray(value)
    return value[()] if value.ndim == 0 else value


def energy_runup(froude):
    """Point-mass (energy) runup ratio H = 1 + Fr^2/2 (README, "Analytical models").

    Parameters
    ----------
    froude : array_like, dimensionless
        Approach Froude number.

    Returns
    -------
    float or ndarray, dimensionless
        runup / h.
    """
    fr = np.asarray(froude, dtype=float)
    return _out(1.0 + 0.5 * fr * fr)


def jump_runup(froude, k=1.0):
    """Hydraulic-jump depth ratio H = (sqrt(1 + 8 Fr^2/k) - 1)/2 (Bélanger; definitions: README, "Analytical models").

    Parameters
    ----------
    froude : array_like, dimensionless
        Approach Froude number.
    k : array_like, dimensionless
        Earth-pressure coefficient, > 0 (1: the classical hydraulic jump).

    Returns
    -------
    float or ndarray, dimensionless
        h1/h0; NaN where k <= 0.
    """
    fr, kk = (np.asarray(v, dtype=float) for v in (froude, k))
    with np.errstate(all="ignore"):
        y = 8.0 * fr * fr / kk
        # (sqrt(1 + y) - 1)/2 written as y / (2 (sqrt(1 + y) + 1)): no cancellation at small Fr
        return _out(np.where(kk > 0, 0.5 * y / (np.sqrt(1.0 + y) + 1.0), np.nan))


def load_model_force(density_kg_m3, velocity_m_s, depth_m, alpha, k=1.0, inclination_deg=0.0):
    """Hydrodynamic + hydrostatic force per unit width F' = alpha rho v^2 h + (k/2) rho g h^2 cos(theta).

    README, "Analytical models".

    Parameters
    ----------
    density_kg_m3 : array_like, kg/m^3
        Bulk density rho.
    velocity_m_s : array_like, m/s
        Frontal velocity v.
    depth_m : array_like, m
        Approach depth h.
    alpha : array_like, dimensionless
        Dynamic coefficient.
    k : array_like, dimensionless
        Earth-pressure coefficient.
    inclination_deg : array_like, degrees
        Channel inclination theta.

    Returns
    -------
    float or ndarray, N/m
    """
    rho, v, h, al, kk, th = (np.asarray(x, dtype=float) for x in
                             (density_kg_m3, velocity_m_s, depth_m, alpha, k, inclination_deg))
    return _out(al * rho * v * v * h + 0.5 * kk * rho * G_M_S2 * h * h * np.cos(np.radians(th)))


def load_model_alpha2(froude, alpha, k=1.0):
    """alpha2 = F'/(rho v^2 h) predicted by the load model: alpha + k/(2 Fr^2).

    From F' = alpha rho v^2 h + (k/2) rho g h^2 cos(theta) with Fr^2 = v^2/(g h cos theta)
    (README, "Analytical models"). The comparison table takes alpha = the run's measured alpha1.

    Parameters
    ----------
    froude : array_like, dimensionless
        Fr = v / sqrt(g h cos theta).
    alpha : array_like, dimensionless
        Dynamic coefficient (e.g. the measured alpha1).
    k : array_like, dimensionless
        Earth-pressure coefficient.

    Returns
    -------
    float or ndarray, dimensionless
        +inf at Fr = 0 (a static load has no dynamic scale).
    """
    fr, al, kk = (np.asarray(x, dtype=float) for x in (froude, alpha, k))
    with np.errstate(divide="ignore", invalid="ignore"):
        return _out(al + 0.5 * kk / (fr * fr))
