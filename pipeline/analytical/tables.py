"""Tables of the analytical models: a parameter sweep, and ``OUT/comparison.csv``.

The builders take and return pandas DataFrames and do no I/O; :func:`read_results` and
:func:`write_comparison_csv` are the I/O, apart.

``comparison.csv`` (one row per run of ``results.csv``; definitions: README, "Analytical models")
-------------------------------------------------------------------------------------
Every relative deviation is (model - measured)/measured, signed; it is NaN (empty in the
CSV) where the measured value or the model is missing, NaN or has no solution.

=====================  ==========================================================================
column                 meaning
=====================  ==========================================================================
run_id, barrier_type   from results.csv
froude                 Fr = v / sqrt(g h cos theta) of the run
B                      open fraction n_slits b / w (0 for a check dam, also where B is empty)
shock_depth_ratio      measured h1/h0: plateau depth behind the reflected shock at the depth
                       station over the approach depth (``shock_depth_m / depth_m``)
H_momentum             eq. 5 (momentum approach): h1/h0 at the run's Fr and B, with
                       ``alpha_u``, ``k`` and ``density_ratio`` below; NaN where no shock travels
                       upstream (Fr above the Froude limit)
H_momentum_rel_dev     H_momentum vs shock_depth_ratio
H_jump                 hydraulic jump (sqrt(1 + 8 Fr^2/k) - 1)/2, also vs shock_depth_ratio
H_jump_rel_dev
runup_ratio            measured face runup / h (maximum height of material at the barrier face)
H_energy               point-mass (energy) runup 1 + Fr^2/2, vs runup_ratio
H_energy_rel_dev
alpha1, alpha2         measured P_peak/(rho v^2) and F'_peak/(rho v^2 h)
alpha2_load            load model F' = alpha rho v^2 h + (k/2) rho g h^2 cos theta, i.e.
                       alpha2 = alpha + k/(2 Fr^2), with alpha = the run's measured alpha1
alpha2_load_rel_dev    alpha2_load vs alpha2
froude_limit           Froude number above which eq. 5 has no upstream shock, for this B
alpha_u, k,            the model parameters used (alpha_u fitted by ``pipeline model fit``
density_ratio          unless given)
=====================  ==========================================================================

The momentum model's h1 is the depth behind the shock, not the face runup: on short unsteady
surges the two differ by a factor of two or more, so each model is compared with the quantity
it predicts.

DEM columns (``dem_results=`` given: ``OUT/dem_results.csv`` of ``pipeline dem``)
--------------------------------------------------------------------------------
Appended after the columns above, matched by ``run_id`` (NaN for a run without a replicate).
The replicate is reduced by the same rules as the experiment, so each DEM value has the
experiment's meaning; ``*_vs_exp_rel_dev`` is (DEM - experiment)/experiment and the model
deviations are (model - DEM)/DEM. The models are evaluated at the replicate's own Froude number
and open fraction (a periodic slice's B can differ slightly from the flume's).

============================  ===================================================================
column                        meaning
============================  ===================================================================
dem_froude                    Fr of the replicate; dem_froude_vs_exp_rel_dev
dem_velocity_m_s, dem_depth_m v and h of the replicate (same video rules on the DEM tracks), with
                              ``_vs_exp_rel_dev``
dem_p_peak_pa, dem_f_peak_n_per_m   P_peak, F'_peak from the virtual barrier sensors, with
                              ``_vs_exp_rel_dev``
dem_alpha1, dem_alpha2        the replicate's coefficients, with ``_vs_exp_rel_dev``
dem_runup_m, dem_runup_ratio  face runup and runup / h, with ``_vs_exp_rel_dev``
dem_B, dem_b_over_dmax        the replicate's open fraction and b / (its Dmax)
dem_shock_depth_ratio         the replicate's h1/h0 (depth behind the shock at the station)
dem_H_momentum                eq. 5 at dem_froude, dem_B (alpha_u, k, density_ratio as above), vs
dem_H_momentum_rel_dev        dem_shock_depth_ratio
dem_H_jump, _rel_dev          the hydraulic jump at dem_froude, vs dem_shock_depth_ratio
dem_H_energy, _rel_dev        point-mass runup 1 + dem_froude^2/2, vs dem_runup_ratio
dem_max_abs_momentum_rel_dev  the largest |dem_H_momentum_rel_dev| over all runs (to compare with
                              the reference paper's pipeline.paper.DEVIATION between eq. 5 and its DEM)
dem_n_particles, dem_wall_s,  particles, wall-clock time (all replicas) and simulated time of the
dem_simulated_s               replicate
dem_static_f_n_per_m          the replicate's static load per width, with ``_vs_exp_rel_dev``
dem_replicas                  replicas averaged (their mean is each DEM value above)
dem_velocity_match_rel_dev,   the approach flow's match: the worst replica's (DEM - measured) /
dem_depth_match_rel_dev,      measured of v, h and bulk density (a released replicate: the mean's)
dem_density_match_rel_dev
dem_approach_ok               v within 5 % and h within 10 % (every replica)
dem_comparable                approach ok and the flow at least 3 grains deep (no
                              ``dem_too_shallow``): only then are verdicts given
exp_<q>_u, dem_<q>_spread,    for q in p_peak_pa, f_peak_n_per_m, alpha1, alpha2, runup_m,
dem_<q>_u_c, dem_<q>_verdict  static_f_n_per_m: the experiment's standard uncertainty, the
                              replicas' standard deviation, u_c = sqrt(u^2 + spread^2) and
                              ``agrees`` (|DEM - experiment| <= 2 u_c), ``differs`` or ``not
                              compared``
dem_agreements                "agreeing/compared" quantities of the run
============================  ===================================================================
"""
from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.analytical import verdict
from pipeline.analytical.comparison_models import energy_runup, jump_runup, load_model_alpha2
from pipeline.analytical.momentum import momentum_runup_froude_limit, solve_momentum
from pipeline.atomic import replacing

__all__ = [
    "COMPARISON_COLUMNS",
    "DEM_COMPARISON_COLUMNS",
    "RUNUP_TABLE_COLUMNS",
    "comparison_table",
    "numeric_column",
    "open_fraction",
    "read_dem_results",
    "read_results",
    "runup_table",
    "write_comparison_csv",
]

#: Columns of :func:`runup_table`, in order.
RUNUP_TABLE_COLUMNS = ("froude", "B", "alpha_u", "k", "density_ratio", "H_momentum",
                       "shock_speed_over_u0", "H_energy", "H_jump", "froude_limit")

#: Columns of ``comparison.csv``, in order (module docstring).
COMPARISON_COLUMNS = (
    "run_id", "barrier_type", "froude", "B",
    "shock_depth_ratio", "H_momentum", "H_momentum_rel_dev", "H_jump", "H_jump_rel_dev",
    "runup_ratio", "H_energy", "H_energy_rel_dev",
    "alpha1", "alpha2", "alpha2_load", "alpha2_load_rel_dev",
    "froude_limit", "alpha_u", "k", "density_ratio",
)

#: DEM values compared with the experiment's: (comparison column stem, results.csv column).
DEM_VS_EXPERIMENT = (
    ("froude", "froude"), ("velocity_m_s", "velocity_m_s"), ("depth_m", "depth_m"),
    ("p_peak_pa", "p_peak_pa"), ("f_peak_n_per_m", "f_peak_n_per_m"), ("alpha1", "alpha1"),
    ("alpha2", "alpha2"), ("runup_m", "runup_m"), ("runup_ratio", "runup_ratio"),
    ("static_f_n_per_m", "static_f_n_per_m"),
)
#: The impact response the DEM predicts, with a verdict each (``pipeline.analytical.verdict``).
DEM_PREDICTED = ("p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "runup_m", "static_f_n_per_m")
#: Columns appended by ``comparison_table(..., dem_results=...)``, in order (module docstring).
DEM_COMPARISON_COLUMNS = tuple(
    c for stem, _ in DEM_VS_EXPERIMENT for c in (f"dem_{stem}", f"dem_{stem}_vs_exp_rel_dev")
) + (
    "dem_B", "dem_b_over_dmax", "dem_shock_depth_ratio",
    "dem_H_momentum", "dem_H_momentum_rel_dev", "dem_H_jump", "dem_H_jump_rel_dev",
    "dem_H_energy", "dem_H_energy_rel_dev", "dem_max_abs_momentum_rel_dev",
    "dem_n_particles", "dem_wall_s", "dem_simulated_s",
    "dem_replicas", "dem_velocity_match_rel_dev", "dem_depth_match_rel_dev", "dem_density_match_rel_dev",
    "dem_approach_ok", "dem_comparable",
) + tuple(c for q in DEM_PREDICTED for c in (f"exp_{q}_u", f"dem_{q}_spread", f"dem_{q}_u_c", f"dem_{q}_verdict")) + (
    "dem_agreements",
)


def runup_table(froude, B, alpha_u, k=(1.0,), density_ratio=(1.0,)) -> pd.DataFrame:
    """Every model on the product of the parameter values (rows in the order of the product).

    Parameters
    ----------
    froude, B, alpha_u, k, density_ratio : sequence of float, dimensionless
        Values of each parameter; the table has one row per combination.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`RUNUP_TABLE_COLUMNS`; H_momentum and shock_speed_over_u0 are NaN where
        no shock travels upstream, froude_limit is inf where there is no upper limit.
    """
    grid = np.array(list(itertools.product(*(np.atleast_1d(np.asarray(v, dtype=float))
                                             for v in (froude, B, alpha_u, k, density_ratio)))),
                    dtype=float).reshape(-1, 5)
    fr, b, a, kk, r = grid.T
    solution = solve_momentum(fr, b, a, kk, r)
    return pd.DataFrame({
        "froude": fr, "B": b, "alpha_u": a, "k": kk, "density_ratio": r,
        "H_momentum": solution.H, "shock_speed_over_u0": solution.shock_speed_over_u0,
        "H_energy": energy_runup(fr), "H_jump": jump_runup(fr, kk),
        "froude_limit": momentum_runup_froude_limit(b, a, kk, r),
    }, columns=list(RUNUP_TABLE_COLUMNS))


def numeric_column(results: pd.DataFrame, column: str) -> np.ndarray:
    """A numeric column as floats (NaN where missing or not a number)."""
    if column not in results:
        return np.full(len(results), np.nan)
    return pd.to_numeric(results[column], errors="coerce").to_numpy(dtype=float)


def _rel_dev(model: np.ndarray, measured: np.ndarray) -> np.ndarray:
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(np.isfinite(model) & np.isfinite(measured) & (measured > 0),
                        (model - measured) / measured, np.nan)


def open_fraction(results: pd.DataFrame) -> np.ndarray:
    """B per run: the ``B`` column, 0 where it is empty for a check dam, NaN outside [0, 1]."""
    b = numeric_column(results, "B")
    if "barrier_type" in results:
        b = np.where(np.isnan(b) & (results["barrier_type"].astype(str).str.lower() == "check").to_numpy(),
                     0.0, b)
    with np.errstate(invalid="ignore"):
        return np.where((b >= 0) & (b <= 1), b, np.nan)


def comparison_table(results: pd.DataFrame, alpha_u: float, k: float = 1.0,
                     density_ratio: float = 1.0, *, dem_results: pd.DataFrame | None = None) -> pd.DataFrame:
    """Measured vs analytical runup and load per run (pure: no I/O).

    Parameters
    ----------
    results : pandas.DataFrame
        ``results.csv`` (README, "Reduction") with ``shock_depth_ratio``; missing columns give
        NaN measurements and deviations, not an error.
    alpha_u : float, dimensionless
        Outflow velocity ratio of eq. 5 (typically fitted, :func:`fit_alpha_u`).
    k : float, dimensionless
        Earth-pressure coefficient, used by eq. 5, the jump and the load model alike.
    density_ratio : float, dimensionless
        rho1/rho0 for eq. 5.
    dem_results : pandas.DataFrame, optional
        ``dem_results.csv`` (the results columns of each run's DEM replicate, plus
        ``dem_n_particles``, ``dem_wall_s``, ``dem_simulated_s``): appends the DEM columns.

    Returns
    -------
    pandas.DataFrame
        Columns :data:`COMPARISON_COLUMNS`, then :data:`DEM_COMPARISON_COLUMNS` when
        ``dem_results`` is given (defined in the module docstring).
    """
    n = len(results)
    with np.errstate(invalid="ignore"):
        fr = numeric_column(results, "froude")
        fr = np.where(fr >= 0, fr, np.nan)
    b = open_fraction(results)
    shock = numeric_column(results, "shock_depth_ratio")
    runup = numeric_column(results, "runup_ratio")
    alpha1, alpha2 = numeric_column(results, "alpha1"), numeric_column(results, "alpha2")

    H_momentum = solve_momentum(fr, b, alpha_u, k, density_ratio).H
    H_jump = jump_runup(fr, k)
    H_energy = energy_runup(fr)
    with np.errstate(divide="ignore", invalid="ignore"):
        alpha2_load = np.where(fr > 0, load_model_alpha2(fr, alpha1, k), np.nan)

    def text(column):
        return results[column].to_numpy() if column in results else np.full(n, "", dtype=object)

    table = pd.DataFrame({
        "run_id": text("run_id"), "barrier_type": text("barrier_type"), "froude": fr, "B": b,
        "shock_depth_ratio": shock,
        "H_momentum": H_momentum, "H_momentum_rel_dev": _rel_dev(H_momentum, shock),
        "H_jump": H_jump, "H_jump_rel_dev": _rel_dev(H_jump, shock),
        "runup_ratio": runup, "H_energy": H_energy, "H_energy_rel_dev": _rel_dev(H_energy, runup),
        "alpha1": alpha1, "alpha2": alpha2,
        "alpha2_load": alpha2_load, "alpha2_load_rel_dev": _rel_dev(alpha2_load, alpha2),
        "froude_limit": momentum_runup_froude_limit(b, alpha_u, k, density_ratio),
        "alpha_u": np.full(n, float(alpha_u)), "k": np.full(n, float(k)),
        "density_ratio": np.full(n, float(density_ratio)),
    }, columns=list(COMPARISON_COLUMNS))
    if dem_results is not None:
        table = pd.concat([table, _dem_columns(results, dem_results, alpha_u, k, density_ratio)], axis=1)
    return table


def _dem_columns(results: pd.DataFrame, dem_results: pd.DataFrame, alpha_u: float, k: float,
                 density_ratio: float) -> pd.DataFrame:
    """The DEM columns of the comparison, one row per row of ``results`` (module docstring)."""
    ids = results["run_id"].astype(str) if "run_id" in results else pd.Series([""] * len(results))
    dem = dem_results.copy()
    dem["run_id"] = dem["run_id"].astype(str) if "run_id" in dem else ""
    dem = dem.drop_duplicates("run_id", keep="last").set_index("run_id").reindex(ids.to_numpy())
    dem = dem.reset_index(drop=True)
    out: dict[str, np.ndarray] = {}
    for stem, column in DEM_VS_EXPERIMENT:
        value = numeric_column(dem, column)
        out[f"dem_{stem}"] = value
        out[f"dem_{stem}_vs_exp_rel_dev"] = _rel_dev(value, numeric_column(results, column))
    with np.errstate(invalid="ignore"):
        fr = np.where(out["dem_froude"] >= 0, out["dem_froude"], np.nan)
    b = open_fraction(dem)
    shock, runup = numeric_column(dem, "shock_depth_ratio"), numeric_column(dem, "runup_ratio")
    H_momentum = solve_momentum(fr, b, alpha_u, k, density_ratio).H
    H_jump, H_energy = jump_runup(fr, k), energy_runup(fr)
    momentum_dev = _rel_dev(H_momentum, shock)
    finite = np.abs(momentum_dev[np.isfinite(momentum_dev)])
    out.update({
        "dem_B": b, "dem_b_over_dmax": numeric_column(dem, "b_over_dmax"), "dem_shock_depth_ratio": shock,
        "dem_H_momentum": H_momentum, "dem_H_momentum_rel_dev": momentum_dev,
        "dem_H_jump": H_jump, "dem_H_jump_rel_dev": _rel_dev(H_jump, shock),
        "dem_H_energy": H_energy, "dem_H_energy_rel_dev": _rel_dev(H_energy, runup),
        "dem_max_abs_momentum_rel_dev": np.full(len(results), float(finite.max()) if finite.size else np.nan),
        "dem_n_particles": numeric_column(dem, "dem_n_particles"),
        "dem_wall_s": numeric_column(dem, "dem_wall_s"),
        "dem_simulated_s": numeric_column(dem, "dem_simulated_s"),
    })
    out.update(_verdicts(results, dem, out))
    return pd.DataFrame(out, columns=list(DEM_COMPARISON_COLUMNS))


def _truth(value) -> bool | None:
    """A stored boolean (from the frame or read back from CSV text), else None."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, str) and value in ("True", "False"):
        return value == "True"
    return None


def _verdicts(results: pd.DataFrame, dem: pd.DataFrame, out: dict[str, np.ndarray]) -> dict[str, np.ndarray]:
    """The approach match and a verdict per predicted quantity (``pipeline.analytical.verdict``)."""
    n = len(results)
    cols: dict[str, np.ndarray] = {"dem_replicas": numeric_column(dem, "dem_replicas")}
    for key in ("velocity", "depth", "density"):
        column = numeric_column(dem, f"dem_{key}_match_rel_dev")
        fallback = out.get(f"dem_{key}_m_s_vs_exp_rel_dev" if key == "velocity" else f"dem_{key}_m_vs_exp_rel_dev")
        cols[f"dem_{key}_match_rel_dev"] = np.where(np.isfinite(column), column, fallback) if fallback is not None else column
    dv, dh = cols["dem_velocity_match_rel_dev"], cols["dem_depth_match_rel_dev"]
    with np.errstate(invalid="ignore"):
        within = (np.abs(dv) <= verdict.VELOCITY_TOLERANCE) & (np.abs(dh) <= verdict.DEPTH_TOLERANCE)
    stored = dem["dem_approach_ok"] if "dem_approach_ok" in dem else pd.Series([None] * n)
    ok = np.array([t if (t := _truth(s)) is not None else bool(w) for s, w in zip(stored, within, strict=True)])
    flags = dem["flags"].fillna("").astype(str) if "flags" in dem else pd.Series([""] * n)
    shallow = flags.str.contains("dem_too_shallow").to_numpy()
    has_dem = np.isfinite(numeric_column(dem, "dem_n_particles"))
    comparable = ok & ~shallow & has_dem
    cols["dem_approach_ok"] = np.where(has_dem, ok, False)
    cols["dem_comparable"] = comparable
    agree = np.zeros(n, int)
    compared = np.zeros(n, int)
    for q in DEM_PREDICTED:
        exp, exp_u = numeric_column(results, q), numeric_column(results, f"{q}_u")
        dem_q, spread = numeric_column(dem, q), numeric_column(dem, f"dem_{q}_spread")
        judged = [verdict.verdict(*args) for args in zip(exp, exp_u, dem_q, spread, comparable, strict=True)]
        cols[f"exp_{q}_u"] = exp_u
        cols[f"dem_{q}_spread"] = spread
        cols[f"dem_{q}_u_c"] = np.array([u for _, u in judged], float)
        cols[f"dem_{q}_verdict"] = np.array([v if h else "" for (v, _), h in zip(judged, has_dem, strict=True)], object)
        agree += np.array([v == verdict.AGREES for v, _ in judged])
        compared += np.array([v != verdict.NOT_COMPARED for v, _ in judged])
    cols["dem_agreements"] = np.array([f"{a}/{c}" if h and c else "" for a, c, h in zip(agree, compared, has_dem, strict=True)],
                                      object)
    return cols


def read_results(out_dir: Path) -> pd.DataFrame:
    """``OUT/results.csv`` as a DataFrame (``run_id`` and ``barrier_type`` as text).

    Raises
    ------
    FileNotFoundError
        If the file does not exist (its path is in the message).
    """
    path = Path(out_dir) / "results.csv"
    if not path.is_file():
        raise FileNotFoundError(f"{path} not found: run `pipeline reduce {out_dir}` first")
    return pd.read_csv(path, dtype={"run_id": str, "barrier_type": str, "flags": str})


def read_dem_results(out_dir: Path) -> pd.DataFrame | None:
    """``OUT/dem_results.csv`` (written by ``pipeline dem``) as a DataFrame, or None if absent."""
    path = Path(out_dir) / "dem_results.csv"
    if not path.is_file():
        return None
    return pd.read_csv(path, dtype={"run_id": str, "barrier_type": str, "flags": str})


def write_comparison_csv(table: pd.DataFrame, path: Path) -> Path:
    """Write the table to ``path`` atomically (temporary file in the same folder, then rename).

    Floats are written with 10 significant digits; NaN as an empty field.
    """
    path = Path(path)
    with replacing(path) as tmp:
        table.to_csv(tmp, index=False, na_rep="", float_format="%.10g")
    return path
