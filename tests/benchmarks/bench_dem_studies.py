"""The DEM runup sweep and the work-precision study on a small default grid, with wall times.

    python tests/benchmarks/bench_dem_studies.py [--froude 1,2,3,4] [--B 0,0.2,0.4]
        [--workers N] [--out DIR] [--no-sweep] [--no-convergence]
        [--dt-fractions 0.1,0.05,0.02,0.01] [--scales 0.75,1,1.5]

Prints, for the sweep: per case the particle count, simulated and wall time, the measured Fr,
h1/h0, face runup/h0, phi1/phi0, plateau drift, shock speed (measured and by mass balance),
eq. 5 at the fitted alpha_u and the deviation; then the fitted alpha_u, the within-15.6 % map
and its summary. For the work-precision study (Fr = 3, B = 0.2): per level the count, dt, wall
time, F'_peak, face runup, front velocity and their errors against the finest run. The tables
are written to --out (default: a temporary folder) as dem_sweep.csv, dem_sweep_fit.json and
dem_work_precision.csv. Wall times depend on the machine and on what else runs on it.
"""
from __future__ import annotations

import argparse
import functools
import tempfile
import time
from pathlib import Path

from pipeline.cli.common import format_table
from pipeline.cli.dem import SWEEP_PRINTED, WORK_PRECISION_PRINTED
from pipeline.scaleout import map_tasks
from pipeline.studies.convergence import (
    DT_FRACTIONS,
    GRAIN_SCALES,
    reference_spec,
    run_convergence,
    write_work_precision,
)
from pipeline.studies.sweep import (
    fit_sweep,
    run_sweep,
    summary_text,
    sweep_specs,
    within_map,
    write_sweep,
)


def floats(text: str) -> list[float]:
    return [float(v) for v in text.split(",")]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--froude", type=floats, default=[1.0, 2.0, 3.0, 4.0])
    parser.add_argument("--B", type=floats, default=[0.0, 0.2, 0.4])
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--no-convergence", action="store_true")
    parser.add_argument("--dt-fractions", type=floats, default=list(DT_FRACTIONS))
    parser.add_argument("--scales", type=floats, default=list(GRAIN_SCALES))
    args = parser.parse_args()
    out = args.out or Path(tempfile.mkdtemp(prefix="bench_dem_studies_"))
    mapper = functools.partial(map_tasks, workers=args.workers) if args.workers else map_tasks

    def done(index, label, result):
        wall = result.get("wall_time_s", result.get("run_time_s")) if isinstance(result, dict) else None
        text = f"{result['n_spheres']} spheres, {wall:.1f} s" if wall is not None else f"FAILED {result}"
        print(f"  {label}: {text}", flush=True)

    if not args.no_sweep:
        print(f"sweep: Fr = {args.froude}, B = {args.B}, workers = {args.workers or 'serial'}", flush=True)
        start = time.perf_counter()
        table = run_sweep(sweep_specs(args.froude, args.B), map_tasks=mapper, on_done=done)
        elapsed = time.perf_counter() - start
        table, fit = fit_sweep(table)
        write_sweep(out, table, fit)
        print(format_table(table, ("simulated_s",) + SWEEP_PRINTED))
        print(f"\nsweep wall time {elapsed:.0f} s (sum of case wall times "
              f"{table['wall_time_s'].sum():.0f} s)\n")
        print(within_map(table).to_string())
        print()
        print(summary_text(table, fit))
        print()
    if not args.no_convergence:
        reference = reference_spec()
        print(f"work-precision: Fr = {reference.froude:g}, B = {reference.B:g}, "
              f"{reference.duration_s:.3g} s simulated per level, serial", flush=True)
        table = run_convergence(reference, args.dt_fractions, args.scales, on_done=done)
        write_work_precision(out, table)
        print(format_table(table, WORK_PRECISION_PRINTED))
    print(f"\ntables in {out}")


if __name__ == "__main__":
    main()
