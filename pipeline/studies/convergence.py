"""Error against wall time of the DEM (work-precision; docs/dem_studies.md).

One reference scene, a sweep scene at one (Fr, B) (default Fr = 3, B = 0.2: a slit dam, so the
post, the slit outflow and the shock all take part), is run at several time steps and particle
scales:

* **time steps**: ``dt = f x t_c`` for fractions f (default 1/10, 1/20, 1/50, 1/100) of the
  scene's own binary contact time t_c (:func:`dem.timestep_info`; dem's automatic step is 1/50),
  shortened so that the record interval is a whole number of steps;
* **particle scales**: coarse-graining levels with the same geometry in metres (inflow depth,
  slit width, stations, dam) and grains ``grain_scale`` times the reference Dmax (default 0.75,
  1, 1.5: columns of 4, 3 and 2 grains for the same h0 = 2.85 reference Dmax, so the count falls
  as grain_scale^-3 and b/Dmax goes 4, 3, 2).

Every run lasts the same simulated time (front travel to the dam plus four times eq. 5's h1 over
u0) and records at the same interval, so F'_peak (peak dam load per unit width, averaged over
a record interval), the face runup (maximum smoothed face height) and the front velocity
(approach-to-shock station spacing over the front's travel time) are measured by the same
rules (:mod:`pipeline.studies.measure`). Each is compared with the finest run (smallest dt at
the smallest grain scale): ``error = |q - q_ref| / |q_ref|``, 0 for the finest by definition.
Wall time is the simulation's alone (scene building and measurement excluded).
:func:`write_work_precision` writes ``OUT/dem_work_precision.csv`` (:data:`WORK_PRECISION_COLUMNS`).
"""
from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.atomic import write_text
from pipeline.studies.runup_scene import RunupSpec, build_runup_scene
from pipeline.studies.sweep import run_runup

WORK_PRECISION_CSV = "dem_work_precision.csv"
#: Default reference scene and levels.
REFERENCE_FROUDE, REFERENCE_B = 3.0, 0.2
DT_FRACTIONS = (0.1, 0.05, 0.02, 0.01)
GRAIN_SCALES = (0.75, 1.0, 1.5)
#: Simulated time after the front reaches the dam, in units of eq. 5's h1 over u0.
POST_IMPACT_H1 = 4.0
#: Measured quantities compared, and their error columns.
QUANTITIES = (("f_peak_n_per_m", "error_f_peak"), ("runup_m", "error_runup"),
              ("front_velocity_m_s", "error_front_velocity"))
WORK_PRECISION_COLUMNS = (
    "grain_scale", "d_max_m", "b_over_dmax", "n_spheres", "dt_fraction", "dt_s",
    "dt_over_contact_time", "dt_over_limit", "run_time_s", "simulated_s",
    "f_peak_n_per_m", "runup_m", "front_velocity_m_s",
    "error_f_peak", "error_runup", "error_front_velocity", "reference", "flags",
)


def reference_spec(froude: float = REFERENCE_FROUDE, B: float = REFERENCE_B, **options) -> RunupSpec:
    """The reference scene at grain scale 1 with a fixed duration and record interval (module
    notes), shared by every level."""
    from pipeline.analytical import solve_momentum

    base = RunupSpec(froude=froude, B=B, stop_on_guard=False, **options)
    scene = build_runup_scene(base.with_(duration_s=1e-3))  # its geometry only
    h1 = float(solve_momentum(froude, B, base.alpha_u_plan).H) * scene.h_in
    if not np.isfinite(h1):
        h1 = (1.0 + froude**2 / 2.0) * scene.h_in  # no shock in eq. 5: the point-mass runup
    duration = scene.stations.x_dam / scene.u_in + POST_IMPACT_H1 * h1 / scene.u_in
    return base.with_(duration_s=duration, record_every_s=scene.record_every)


def convergence_specs(reference: RunupSpec, dt_fractions: Sequence[float] = DT_FRACTIONS,
                      grain_scales: Sequence[float] = GRAIN_SCALES) -> list[RunupSpec]:
    """Every (grain scale, dt fraction) level of ``reference``, finest scale first."""
    return [reference.with_(grain_scale=float(s), dt_fraction=float(f))
            for s in sorted(grain_scales) for f in sorted(dt_fractions)]


def convergence_case(spec: dict) -> dict:
    """Run one level: ``RunupSpec.to_dict()`` in, a work-precision row (dict) out (picklable)."""
    import dem

    result = run_runup(RunupSpec.from_dict(spec))
    info = dem.timestep_info(result.runup.scene)
    m, spec_ = result.measurement, result.runup.spec
    return {"grain_scale": spec_.grain_scale, "d_max_m": result.runup.d_max,
            "b_over_dmax": result.runup.b_over_dmax, "n_spheres": result.runup.n_spheres,
            "dt_fraction": spec_.dt_fraction, "dt_s": result.dt,
            "dt_over_contact_time": result.dt / result.contact_time,
            "dt_over_limit": result.dt / info.dt_limit, "run_time_s": result.wall_time,
            "simulated_s": result.simulated, "f_peak_n_per_m": m.f_peak_n_per_m,
            "runup_m": m.face_runup_m, "front_velocity_m_s": m.front_velocity_m_s,
            "flags": ";".join(m.flags)}


def work_precision_table(rows: Sequence[dict]) -> pd.DataFrame:
    """Rows of :func:`convergence_case` with the errors relative to the finest run.

    The finest run is the one with the smallest grain scale and, among those, the smallest dt;
    its errors are 0 by definition. A failed level (a row without values) keeps NaN errors.
    """
    table = pd.DataFrame(list(rows))
    for column in WORK_PRECISION_COLUMNS:
        if column not in table:
            table[column] = np.nan
    scale = pd.to_numeric(table["grain_scale"], errors="coerce")
    dt = pd.to_numeric(table["dt_s"], errors="coerce")
    finest_scale = scale[dt.notna()].min()
    candidates = table.index[(scale == finest_scale) & dt.notna()]
    reference = dt[candidates].idxmin() if len(candidates) else None
    table["reference"] = table.index == reference
    for quantity, error in QUANTITIES:
        values = pd.to_numeric(table[quantity], errors="coerce")
        ref = values[reference] if reference is not None else np.nan
        table[error] = (values - ref).abs() / abs(ref) if np.isfinite(ref) and ref != 0 else np.nan
    return table[list(WORK_PRECISION_COLUMNS)]


def run_convergence(reference: RunupSpec, dt_fractions: Sequence[float] = DT_FRACTIONS,
                    grain_scales: Sequence[float] = GRAIN_SCALES, *,
                    map_tasks: Callable | None = None, on_done: Callable | None = None) -> pd.DataFrame:
    """Run every level of ``reference`` and tabulate errors against wall time.

    Parameters
    ----------
    reference : RunupSpec
        From :func:`reference_spec` (fixed duration and record interval).
    dt_fractions, grain_scales : sequence of float
    map_tasks, on_done
        As for :func:`pipeline.studies.sweep.run_sweep`. Wall times are only comparable when
        the levels run one at a time on one core each (serial, or one worker per core with
        nothing else running).

    Returns
    -------
    pandas.DataFrame
        Columns :data:`WORK_PRECISION_COLUMNS`.
    """
    if map_tasks is None:
        from pipeline.scaleout import map_tasks
    specs = convergence_specs(reference, dt_fractions, grain_scales)
    labels = [f"scale={s.grain_scale:g},dt=t_c*{s.dt_fraction:g}" for s in specs]
    results = map_tasks(convergence_case, [s.to_dict() for s in specs], labels=labels, on_done=on_done)
    rows = []
    for spec, result in zip(specs, results, strict=True):
        rows.append(result if isinstance(result, dict) else
                    {"grain_scale": spec.grain_scale, "dt_fraction": spec.dt_fraction,
                     "flags": f"dem_failed: {result}"})
    return work_precision_table(rows)


def write_work_precision(out_dir: Path, table: pd.DataFrame) -> Path:
    """Write ``OUT/dem_work_precision.csv`` atomically."""
    text = table[list(WORK_PRECISION_COLUMNS)].to_csv(index=False, float_format="%.6g", na_rep="")
    return write_text(Path(out_dir) / WORK_PRECISION_CSV, text)
