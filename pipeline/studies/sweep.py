"""The DEM runup sweep over (Fr, B), the fit of eq. 5's alpha_u on it, and where it holds.

``sweep_case(spec)`` runs one steady-inflow runup test (module-level, plain dict in, plain
dict out: a Dask worker can run it); :func:`run_sweep` runs a grid through any ``map_tasks``
(default: :func:`pipeline.scaleout.map_tasks`, serial); :func:`fit_sweep` fits alpha_u of eq. 5
(reference paper) to the DEM h1/h0 with :func:`pipeline.analytical.fit_alpha_u` and marks each
case: within :data:`pipeline.paper.DEVIATION` of the DEM (the paper's largest deviation of eq. 5
from its DEM), outside,
no model shock (eq. 5 has no admissible root at the fitted alpha_u: above the Froude limit),
or no DEM h1 (a measurement rule found none; the flags say why). :func:`write_sweep` writes
``OUT/dem_sweep.csv`` (columns :data:`SWEEP_COLUMNS`) and ``OUT/dem_sweep_fit.json``
atomically (temporary file + rename).
"""
from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atomic import write_text
from pipeline.paper import DEVIATION as PAPER_DEVIATION
from pipeline.paper import DEVIATION_PERCENT
from pipeline.studies.measure import RunupMeasurement, StationRecorder, StationSeries, measure_runup
from pipeline.studies.runup_scene import RunupScene, RunupSpec, build_runup_scene

SWEEP_CSV = "dem_sweep.csv"
SWEEP_FIT_JSON = "dem_sweep_fit.json"
#: Neighbour-list skin, in Dmax: the conveyor moves every step, so a wider skin than dem's
#: default (0.1 Dmax) halves the list rebuilds (about 8 % faster in a trial).
SKIN_DMAX = 0.25
#: The verdict column of dem_sweep.csv (``within_15_6``: named after the paper's deviation).
WITHIN_COLUMN = "within_" + DEVIATION_PERCENT.replace(".", "_")
#: :data:`WITHIN_COLUMN` values.
WITHIN, OUTSIDE, NO_MODEL_SHOCK, NO_DEM_H1 = "yes", "no", "no model shock", "no DEM h1"

#: Columns of dem_sweep.csv, in order (units in the names; docs/dem_studies.md defines each).
SWEEP_COLUMNS = (
    "froude_set", "B", "b_over_dmax", "h0_over_dmax", "d_max_m", "width_m", "n_spheres",
    "froude", "h0_m", "u0_m_s", "phi0",
    "h1_m", "u1_m_s", "phi1", "density_ratio", "shock_depth_ratio", "h1_drift",
    "face_runup_m", "face_runup_ratio",
    "mass_ratio", "shock_speed_m_s", "shock_speed_mass_m_s", "front_velocity_m_s",
    "alpha_u_mass", "f_peak_n_per_m", "mass_balance_error",
    "alpha_u", "k", "model_density_ratio", "H_model", "deviation", WITHIN_COLUMN,
    "simulated_s", "dt_s", "contact_time_s", "wall_time_s", "stopped_by_guard", "flags",
)


@dataclass
class CaseResult:
    """One simulated runup test.

    Attributes
    ----------
    runup : RunupScene
    series : StationSeries
    measurement : RunupMeasurement
    dt, contact_time, simulated : float, s
    wall_time : float, s
        Wall time of the simulation (scene building and measuring excluded).
    """

    runup: RunupScene
    series: StationSeries
    measurement: RunupMeasurement
    dt: float
    contact_time: float
    simulated: float
    wall_time: float


def simulation_step(runup: RunupScene) -> float | None:
    """The time step of a scene: ``dt_fraction`` of its contact time, shortened so that the
    record interval is a whole number of steps (None: dem's automatic step)."""
    import dem

    fraction = runup.spec.dt_fraction
    if fraction is None:
        return None
    target = fraction * dem.timestep_info(runup.scene).contact_time
    return runup.record_every / math.ceil(runup.record_every / target - 1e-9)


def run_runup(spec: RunupSpec) -> CaseResult:
    """Build, simulate and measure one runup test."""
    import dem

    runup = build_runup_scene(spec)
    recorder = StationRecorder(runup, stop_on_guard=spec.stop_on_guard)
    start = time.perf_counter()
    out = dem.simulate(runup.scene, runup.duration, dt=simulation_step(runup),
                       record_every=runup.record_every, record=(), monitor=recorder,
                       threads=spec.threads, skin=SKIN_DMAX * runup.d_max)
    wall = time.perf_counter() - start
    series = recorder.series(out.wall_forces, out.wall_names, runup.dam_walls)
    return CaseResult(runup=runup, series=series, measurement=measure_runup(series), dt=out.dt,
                      contact_time=out.contact_time, simulated=float(out.t[-1]), wall_time=wall)


def case_row(result: CaseResult) -> dict:
    """The dem_sweep.csv row of one case (model columns empty until :func:`fit_sweep`)."""
    r, m, spec = result.runup, result.measurement, result.runup.spec
    u_ratio = m.u1_m_s / (spec.B * m.u0_m_s) if spec.B > 0 else math.nan
    row = {
        "froude_set": spec.froude, "B": spec.B, "b_over_dmax": r.b_over_dmax,
        "h0_over_dmax": m.h0_m / r.d_max, "d_max_m": r.d_max, "width_m": r.stations.width,
        "n_spheres": r.n_spheres,
        "alpha_u_mass": u_ratio, "simulated_s": result.simulated, "dt_s": result.dt,
        "contact_time_s": result.contact_time, "wall_time_s": result.wall_time,
        "stopped_by_guard": bool(result.series.stopped_by_guard), "flags": ";".join(m.flags),
    }
    for name in ("froude", "h0_m", "u0_m_s", "phi0", "h1_m", "u1_m_s", "phi1", "density_ratio",
                 "shock_depth_ratio", "h1_drift", "face_runup_m", "face_runup_ratio",
                 "mass_ratio", "shock_speed_m_s", "shock_speed_mass_m_s", "front_velocity_m_s",
                 "f_peak_n_per_m", "mass_balance_error"):
        row[name] = getattr(m, name)
    return row


def sweep_case(spec: dict) -> dict:
    """Run one sweep case: ``RunupSpec.to_dict()`` in, a dem_sweep.csv row (dict) out.

    Module-level and plain-data on both sides, so ``pipeline.scaleout.map_tasks`` can run it
    on Dask workers.
    """
    return case_row(run_runup(RunupSpec.from_dict(spec)))


def sweep_specs(froude: Sequence[float], B: Sequence[float], **options) -> list[RunupSpec]:
    """The grid ``froude x B`` (B outer, Fr inner) of specs sharing ``options``."""
    return [RunupSpec(froude=float(f), B=float(b), **options) for b in B for f in froude]


def case_label(spec: RunupSpec) -> str:
    return f"Fr={spec.froude:g},B={spec.B:g}"


def run_sweep(specs: Sequence[RunupSpec], *, map_tasks: Callable | None = None,
              on_done: Callable | None = None) -> pd.DataFrame:
    """Run every case; a failed case gives a row with its message in ``flags``.

    Parameters
    ----------
    specs : sequence of RunupSpec
    map_tasks : callable, optional
        ``map_tasks(func, items, labels=..., on_done=...) -> list`` with results in input
        order (failures in their place, as :func:`pipeline.scaleout.map_tasks` returns them);
        default: that function, serial. Pass ``functools.partial(map_tasks, workers=2)`` for
        local workers.
    on_done : callable, optional
        ``on_done(index, label, result)`` as each case finishes (progress lines).

    Returns
    -------
    pandas.DataFrame
        One row per spec, columns :data:`SWEEP_COLUMNS` (model columns NaN).
    """
    if map_tasks is None:
        from pipeline.scaleout import map_tasks
    labels = [case_label(s) for s in specs]
    results = map_tasks(sweep_case, [s.to_dict() for s in specs], labels=labels, on_done=on_done)
    rows = []
    for spec, result in zip(specs, results, strict=True):
        if isinstance(result, dict):
            rows.append(result)
        else:  # a TaskFailure (or anything that is not a row): keep the case, say why
            rows.append({"froude_set": spec.froude, "B": spec.B, "flags": f"dem_failed: {result}"})
    table = pd.DataFrame(rows)
    for column in SWEEP_COLUMNS:
        if column not in table:
            table[column] = np.nan
    return table[list(SWEEP_COLUMNS)]


@dataclass(frozen=True)
class SweepFit:
    """The fit of eq. 5 on a sweep (see :func:`fit_sweep`).

    Attributes
    ----------
    fit : pipeline.analytical.MomentumFit or None
        None when no case has a DEM h1/h0.
    density_ratio : str or float
        ``"measured"`` (each case's phi1/phi0) or the value used.
    counts : dict of str to int
        Cases per :data:`WITHIN_COLUMN` value.
    message : str
    """

    fit: object
    density_ratio: object
    counts: dict
    message: str = ""


def _model_density_ratio(table: pd.DataFrame, density_ratio) -> np.ndarray:
    if density_ratio == "measured":
        return pd.to_numeric(table["density_ratio"], errors="coerce").to_numpy(float)
    return np.full(len(table), float(density_ratio))


def fit_sweep(table: pd.DataFrame, *, k: float = 1.0, density_ratio="measured",
              fit_k: bool = False) -> tuple[pd.DataFrame, SweepFit]:
    """Fit alpha_u (and optionally k) of eq. 5 to the DEM h1/h0 and mark each case.

    Parameters
    ----------
    table : pandas.DataFrame
        :func:`run_sweep`'s table.
    k : float
        Earth-pressure coefficient (fixed, or the start value with ``fit_k``).
    density_ratio : "measured" or float
        rho1/rho0 of eq. 5: each case's measured phi1/phi0 (eq. 5 is written for a
        compressible flow, A = rho1 h1 / (rho0 h0)), or one value for every case.
    fit_k : bool

    Returns
    -------
    table : pandas.DataFrame
        A copy with ``alpha_u``, ``k``, ``model_density_ratio``, ``H_model`` (NaN where eq. 5
        has no admissible root), ``deviation`` ((H_model - H_DEM)/H_DEM) and :data:`WITHIN_COLUMN`.
    SweepFit
    """
    from pipeline.analytical import fit_alpha_u, solve_momentum

    table = table.copy()
    fr = pd.to_numeric(table["froude"], errors="coerce").to_numpy(float)
    b = pd.to_numeric(table["B"], errors="coerce").to_numpy(float)
    measured = pd.to_numeric(table["shock_depth_ratio"], errors="coerce").to_numpy(float)
    ratio = _model_density_ratio(table, density_ratio)
    usable = np.isfinite(fr) & np.isfinite(b) & np.isfinite(measured) & np.isfinite(ratio)
    fit, message = None, ""
    n_par = 2 if fit_k else 1
    # at B = 0 eq. 5 is Faug's check-dam jump, free of alpha_u: check dams alone cannot fix it
    check_dams_only = bool(usable.any()) and not fit_k and bool(np.all(b[usable] == 0))
    if check_dams_only:
        alpha_u, k_used = math.nan, k
        message = ("every case with a DEM h1/h0 has B = 0, where eq. 5 does not depend on alpha_u "
                   "(Faug's check-dam jump): alpha_u not fitted, eq. 5 compared as it is")
    elif usable.sum() >= n_par:
        fit = fit_alpha_u(fr[usable], b[usable], measured[usable], k=k,
                          density_ratio=ratio[usable], fit_k=fit_k)
        alpha_u, k_used = fit.alpha_u, fit.k
        message = fit.message
    else:
        alpha_u, k_used = math.nan, k
        message = f"{int(usable.sum())} case(s) with a DEM h1/h0: nothing to fit"
    model = np.full(len(table), np.nan)
    if np.isfinite(alpha_u) or check_dams_only:
        ok = np.isfinite(fr) & np.isfinite(b) & np.isfinite(ratio) & (np.isfinite(alpha_u) | (b == 0))
        model[ok] = solve_momentum(fr[ok], b[ok], 0.0 if check_dams_only else alpha_u, k_used, ratio[ok]).H
    with np.errstate(invalid="ignore", divide="ignore"):
        deviation = (model - measured) / measured
    within = np.where(~np.isfinite(measured), NO_DEM_H1,
                      np.where(~np.isfinite(model), NO_MODEL_SHOCK,
                               np.where(np.abs(deviation) <= PAPER_DEVIATION, WITHIN, OUTSIDE)))
    table["alpha_u"], table["k"] = alpha_u, k_used
    table["model_density_ratio"], table["H_model"] = ratio, model
    table["deviation"], table[WITHIN_COLUMN] = deviation, within
    counts = {value: int(np.sum(within == value)) for value in (WITHIN, OUTSIDE, NO_MODEL_SHOCK, NO_DEM_H1)}
    return table, SweepFit(fit=fit, density_ratio=density_ratio, counts=counts, message=message)


def within_map(table: pd.DataFrame) -> pd.DataFrame:
    """Fr (rows, the set values) x B (columns): the deviation in % with its verdict, or why
    there is none ("no model shock", "no DEM h1")."""
    def cell(row) -> str:
        verdict = row[WITHIN_COLUMN]
        if verdict in (WITHIN, OUTSIDE):
            mark = "" if verdict == WITHIN else " (out)"
            return f"{100 * row['deviation']:+.1f} %{mark}"
        return str(verdict)

    cells = table.assign(cell=table.apply(cell, axis=1))
    grid = cells.pivot_table(index="froude_set", columns="B", values="cell", aggfunc="first")
    grid.index.name, grid.columns.name = "Fr (set)", "B"
    return grid


def summary_text(table: pd.DataFrame, fit: SweepFit) -> str:
    """The fit and the map of where eq. 5 is within the paper's deviation, in words."""
    lines = []
    if fit.fit is not None:
        f = fit.fit
        ratio = ("each case's measured phi1/phi0" if fit.density_ratio == "measured"
                 else f"{float(fit.density_ratio):g}")
        lines.append(f"alpha_u = {f.alpha_u:.3g} ± {f.alpha_u_se:.2g} (standard error; 95 % CI "
                     f"[{f.alpha_u_ci[0]:.3g}, {f.alpha_u_ci[1]:.3g}]), k = {f.k:.3g}, rho1/rho0 = "
                     f"{ratio}; fitted on {f.n_points} DEM h1/h0; rms residual {f.rms_residual:.3g}")
    else:
        lines.append(f"no fit: {fit.message}")

    def where(value: str) -> str:
        sel = table[table[WITHIN_COLUMN] == value]
        return ", ".join(f"(Fr {r.froude_set:g}, B {r.B:g})" for r in sel.itertuples()) or "none"

    n = len(table)
    c = fit.counts
    dev = pd.to_numeric(table["deviation"], errors="coerce").abs()
    worst = f"; largest |deviation| {100 * dev.max():.1f} %" if dev.notna().any() else ""
    lines.append(f"eq. 5 within {DEVIATION_PERCENT} % of the DEM h1/h0 in {c[WITHIN]} of {n} cases{worst}: "
                 f"{where(WITHIN)}")
    lines.append(f"outside {DEVIATION_PERCENT} %: {c[OUTSIDE]}: {where(OUTSIDE)}")
    lines.append(f"no model shock (eq. 5 inadmissible at the fitted alpha_u, Fr above the Froude "
                 f"limit): {c[NO_MODEL_SHOCK]}: {where(NO_MODEL_SHOCK)}")
    lines.append(f"no DEM h1 (see flags): {c[NO_DEM_H1]}: {where(NO_DEM_H1)}")
    return "\n".join(lines)


def fit_record(fit: SweepFit, options: dict | None = None) -> dict:
    """The JSON-able record of a fit (dem_sweep_fit.json)."""
    record = {"density_ratio": fit.density_ratio, "counts": fit.counts, "message": fit.message,
              "paper_deviation": PAPER_DEVIATION, "options": options or {}}
    if fit.fit is not None:
        f = fit.fit
        record.update(alpha_u=f.alpha_u, alpha_u_se=f.alpha_u_se, alpha_u_ci=list(f.alpha_u_ci),
                      k=f.k, k_se=f.k_se, n_points=f.n_points, rms_residual=f.rms_residual,
                      max_relative_deviation=f.max_relative_deviation, success=f.success)
    return _plain(record)


def _plain(value):
    """JSON-able copy: numpy scalars as Python numbers, NaN and inf as None."""
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def write_sweep(out_dir: Path, table: pd.DataFrame, fit: SweepFit,
                options: dict | None = None) -> tuple[Path, Path]:
    """Write ``dem_sweep.csv`` and ``dem_sweep_fit.json`` into ``out_dir`` (atomically)."""
    out_dir = Path(out_dir)
    csv = write_text(out_dir / SWEEP_CSV, table[list(SWEEP_COLUMNS)].to_csv(
        index=False, float_format="%.6g", na_rep=""))
    record = fit_record(fit, options)
    text = json.dumps(record, indent=2, allow_nan=False, default=str)
    return csv, write_text(out_dir / SWEEP_FIT_JSON, text + "\n")
