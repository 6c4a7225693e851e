"""A run's replicas summed up, the approach flow's match, and DEM-vs-experiment verdicts
(numerics only).

* **Replicas**: each run is replicated ``[dem] replicas`` times with seeds seed, seed + 1, ...
  (another packing of the conveyor or release box: another realisation of the same flow). A
  quantity's DEM value is the mean over the replicas and its **spread** the sample standard
  deviation (ddof = 1; NaN with one replica): the run-to-run scatter of one replicate, the DEM
  counterpart of a repeated experiment's scatter.
* **Approach match**: the DEM's v and h (read by the experiment's own video rules on the DEM
  tracks) against the run's measured v and h: within ``VELOCITY_TOLERANCE`` (5 %) and
  ``DEPTH_TOLERANCE`` (10 %) in every replica, else flag ``dem_approach_mismatch``. The bulk
  density's deviation is reported beside them (the DEM flow dilates on leaving the inlet).
* **Verdict** per predicted quantity: ``agrees`` when |DEM - experiment| <= k u_c with
  u_c = sqrt(u_exp^2 + spread^2) (the experiment's standard uncertainty and the DEM's spread,
  combined as independent, GUM section 5.1) and coverage factor k = ``COVERAGE`` (2, about 95 %);
  ``differs`` otherwise; ``not compared`` when the approach did not match, the flow is too
  shallow for the grains, or a value is missing.
"""
from __future__ import annotations

import math
from typing import Any

import numpy as np

#: The impact response the replicate predicts (results.csv columns).
PREDICTED = ("p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "runup_m", "static_f_n_per_m")
#: The approach flow the replicate reproduces.
APPROACH = ("velocity_m_s", "depth_m", "density_kg_m3")
#: Also averaged over the replicas (derived or used by the analytical columns).
AVERAGED = PREDICTED + APPROACH + ("froude", "runup_ratio", "shock_depth_m", "shock_depth_ratio")
VELOCITY_TOLERANCE = 0.05
DEPTH_TOLERANCE = 0.10
COVERAGE = 2.0
AGREES, DIFFERS, NOT_COMPARED = "agrees", "differs", "not compared"
#: Flags that keep a replicate out of the comparison.
NOT_COMPARABLE_FLAGS = ("dem_approach_mismatch", "dem_too_shallow")


def number(value: Any) -> float:
    """A finite float, else NaN."""
    try:
        value = float(value)
    except (TypeError, ValueError):
        return math.nan
    return value if math.isfinite(value) else math.nan


def summarise(rows: list[dict[str, Any]]) -> dict[str, tuple[float, float]]:
    """(mean, spread) over the replicas of every ``AVERAGED`` quantity (module docstring)."""
    out = {}
    for key in AVERAGED:
        values = np.array([number(r.get(key)) for r in rows])
        values = values[np.isfinite(values)]
        mean = float(values.mean()) if values.size else math.nan
        spread = float(values.std(ddof=1)) if values.size > 1 else math.nan
        out[key] = (mean, spread)
    return out


def rel_dev(value: float, reference: float) -> float:
    """(value - reference) / reference, NaN when either is unknown or the reference is 0."""
    value, reference = number(value), number(reference)
    return (value - reference) / reference if reference else math.nan


def approach_match(target: dict[str, Any], dem: dict[str, Any]) -> dict[str, Any]:
    """One replica's approach flow against the measured one (module docstring)."""
    dv = rel_dev(dem.get("velocity_m_s"), target.get("velocity_m_s"))
    dh = rel_dev(dem.get("depth_m"), target.get("depth_m"))
    drho = rel_dev(dem.get("density_kg_m3"), target.get("bulk_density_kg_m3"))
    ok = bool(abs(dv) <= VELOCITY_TOLERANCE and abs(dh) <= DEPTH_TOLERANCE)  # NaN compares False
    return {"velocity_rel_dev": dv, "depth_rel_dev": dh, "density_rel_dev": drho, "ok": ok}


def verdict(experiment: float, experiment_u: float, dem: float, dem_spread: float,
            comparable: bool = True) -> tuple[str, float]:
    """(verdict, combined standard uncertainty u_c) of one quantity (module docstring).

    A missing experimental uncertainty counts as 0; a missing spread (one replica) as 0, so
    the test is then on the experiment's uncertainty alone.
    """
    experiment, dem = number(experiment), number(dem)
    u_exp, spread = number(experiment_u), number(dem_spread)
    u_c = math.hypot(0.0 if math.isnan(u_exp) else u_exp, 0.0 if math.isnan(spread) else spread)
    if not comparable or math.isnan(experiment) or math.isnan(dem):
        return NOT_COMPARED, u_c
    return (AGREES if abs(dem - experiment) <= COVERAGE * u_c else DIFFERS), u_c
