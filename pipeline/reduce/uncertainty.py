"""Standard uncertainties by LINEAR propagation (first-order Taylor, inputs uncorrelated; GUM
section 5.1.2), for the reduced quantities of README, Reduction.

Inputs and their standard uncertainties:

* sensor noise: the standard deviation of each filtered record before the trigger
  (:mod:`pipeline.reduce.signal`);
* calibration: a relative gain uncertainty per sensor, the manifest's optional
  ``[[sensors]] gain_rel_u`` (default :data:`DEFAULT_GAIN_REL_U`, 1 %: a typical
  calibration-sheet figure for the lab's transducers and load cells);
* the video: v from the front-position fit covariance and the clock, h and runup from the cell
  size, the track scatter and the marker reprojection (:mod:`pipeline.video.measure`);
  ``[reduce]`` overrides carry ``velocity_m_s_u`` / ``depth_m_u`` or 0;
* rho: ``[material] bulk_density_kg_m3_u`` or 0.

Formulas (relative uncertainties add in quadrature; exponents multiply them):

* u(P)^2 = noise^2 + (g_1 P)^2, with g_1 the lowest sensor's relative gain uncertainty;
* u(F')^2 = sum_i w_i^2 (noise_i^2 + (g_i p_i)^2), w_i = dF'/dp_i the integration weights
  of the profile rule at the peak (:func:`pipeline.reduce.impact.force_gradient`);
* u(alpha1)/alpha1 = sqrt((u_P/P)^2 + (u_rho/rho)^2 + (2 u_v/v)^2);
* u(alpha2)/alpha2 = sqrt((u_F/F)^2 + (u_rho/rho)^2 + (2 u_v/v)^2 + (u_h/h)^2);
* u(Fr)/Fr = sqrt((u_v/v)^2 + (u_h/(2 h))^2);
* u(R/h)/(R/h) = sqrt((u_R/R)^2 + (u_h/h)^2), and likewise h1/h.

The maximum of a noisy record is biased upward by about one to two noise standard deviations;
with the default 1 % calibration term that bias is small against u(P) and u(F') and is not
corrected.
"""
from __future__ import annotations

import math

import numpy as np

#: Relative standard uncertainty of a sensor gain when the manifest gives none.
DEFAULT_GAIN_REL_U = 0.01


def _rel(u: float, value: float) -> float:
    return u / abs(value) if value != 0 else math.inf


def relative_quadrature(*terms: tuple[float, float, float]) -> float:
    """sqrt(sum (exponent * u/value)^2) over ``(value, u, exponent)`` terms; NaN if any is NaN."""
    total = 0.0
    for value, u, exponent in terms:
        if exponent == 0:
            continue
        if not (math.isfinite(value) and math.isfinite(u)):
            return math.nan
        total += (exponent * _rel(u, value)) ** 2
    return math.sqrt(total)


def peak_pressure_u(p_peak_pa: float, noise_pa: float, gain_rel_u: float) -> float:
    """u(P_peak), Pa: sensor noise and calibration in quadrature."""
    return math.hypot(noise_pa, gain_rel_u * p_peak_pa)


def force_u(weights_m: np.ndarray, pressures_pa: np.ndarray, noise_pa: np.ndarray, gain_rel_u: np.ndarray) -> float:
    """u(F'), N/m, through the integration weights (module docstring formula).

    Parameters
    ----------
    weights_m : ndarray (n,), m
        dF'/dp_i.
    pressures_pa : ndarray (n,), Pa
        Readings at the sample.
    noise_pa : ndarray (n,), Pa
    gain_rel_u : ndarray (n,), -
    """
    w = np.asarray(weights_m, dtype=float)
    var = np.asarray(noise_pa, dtype=float) ** 2 + (np.asarray(gain_rel_u, dtype=float) * np.asarray(pressures_pa, dtype=float)) ** 2
    return float(np.sqrt(np.sum(w * w * var)))


def alpha1(p_peak_pa: float, u_p: float, rho: float, u_rho: float, v: float, u_v: float) -> tuple[float, float]:
    """alpha1 = P_peak / (rho v^2) and its standard uncertainty (README, Reduction)."""
    value = p_peak_pa / (rho * v * v)
    return value, abs(value) * relative_quadrature((p_peak_pa, u_p, 1), (rho, u_rho, 1), (v, u_v, 2))


def alpha2(f_peak: float, u_f: float, rho: float, u_rho: float, v: float, u_v: float, h: float, u_h: float) -> tuple[float, float]:
    """alpha2 = F'_peak / (rho v^2 h) and its standard uncertainty (README, Reduction)."""
    value = f_peak / (rho * v * v * h)
    return value, abs(value) * relative_quadrature((f_peak, u_f, 1), (rho, u_rho, 1), (v, u_v, 2), (h, u_h, 1))


def froude_u(froude: float, v: float, u_v: float, h: float, u_h: float) -> float:
    """u(Fr) for Fr = v / sqrt(g h cos theta) (theta and g exact)."""
    return abs(froude) * relative_quadrature((v, u_v, 1), (h, u_h, 0.5))


def ratio(numerator: float, u_num: float, denominator: float, u_den: float) -> tuple[float, float]:
    """a/b and its standard uncertainty (runup/h, h1/h)."""
    value = numerator / denominator
    return value, abs(value) * relative_quadrature((numerator, u_num, 1), (denominator, u_den, 1))
