"""The definitions every stage shares (README, Reduction), written once.

The reduction computes them from measurements and the synthetic campaign from its design;
both import them from here so the two can never disagree.
"""
from __future__ import annotations

import numpy as np

#: gravitational acceleration, m/s^2 (README, Reduction)
G_M_S2 = 9.81


def froude_number(velocity_m_s, depth_m, inclination_deg):
    """Fr = v / sqrt(g h cos theta), -; NaN where h <= 0 or an input is unknown.

    Parameters
    ----------
    velocity_m_s : float or ndarray, m/s
    depth_m : float or ndarray, m
    inclination_deg : float or ndarray, deg
    """
    v, h, theta = (np.asarray(a, dtype=float) for a in (velocity_m_s, depth_m, inclination_deg))
    with np.errstate(invalid="ignore", divide="ignore"):
        fr = np.where(h > 0, v / np.sqrt(G_M_S2 * np.where(h > 0, h, 1.0) * np.cos(np.radians(theta))), np.nan)
    return float(fr) if fr.ndim == 0 else fr


def mixture_density(solid_fraction, solid_density_kg_m3, fluid_density_kg_m3):
    """Bulk density of grains in a fluid, rho = Cs rho_s + (1 - Cs) rho_f, kg/m^3 (README
    input contract: the default when no measured bulk density is given)."""
    return solid_fraction * solid_density_kg_m3 + (1.0 - solid_fraction) * fluid_density_kg_m3
