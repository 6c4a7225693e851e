"""``pipeline dem sweep`` and ``pipeline dem convergence``: the DEM runup sweep under eq. 5's
assumptions and the DEM work-precision study (docs/dem_studies.md).

Thin: parses arguments, calls :mod:`pipeline.studies`, prints and sets the exit code (0 all
good, 1 some case failed in the DEM, 2 usage error; README, Commands).
:func:`add_sweep_parser` and :func:`add_convergence_parser` each add their subcommand to an
argparse subparsers object and set ``handler`` (the ``pipeline`` convention, also as ``func``);
:func:`main` parses ``sweep ...`` / ``convergence ...`` on their own, for ``pipeline dem``, whose
positional OUT cannot share a parser with subcommands (``pipeline.cli.main`` hands it
``argv[1:]`` when ``argv[:2]`` is ``["dem", "sweep"]`` or ``["dem", "convergence"]``).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

from pipeline.cli.common import (
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_USAGE,
    add_scaleout_arguments,
    non_negative,
    positive,
    task_runner,
    whole,
)

#: The subcommands of ``pipeline dem`` this module adds.
STUDY_COMMANDS = ("sweep", "convergence", "slits")
#: Columns of the sweep table printed on the terminal (all of them are in dem_sweep.csv).
SWEEP_PRINTED = ("froude_set", "B", "n_spheres", "froude", "shock_depth_ratio", "face_runup_ratio",
                 "density_ratio", "h1_drift", "shock_speed_m_s", "shock_speed_mass_m_s",
                 "H_model", "deviation", "within_15_6", "wall_time_s", "flags")
WORK_PRECISION_PRINTED = ("grain_scale", "n_spheres", "dt_fraction", "dt_s", "run_time_s",
                          "f_peak_n_per_m", "runup_m", "front_velocity_m_s", "error_f_peak",
                          "error_runup", "error_front_velocity")


def _values(name: str, low: float, high: float = math.inf, low_open: bool = False):
    """Argument type: a number, a comma list or a range start:stop:step (``pipeline model``'s
    grammar), each value checked against the domain."""
    from pipeline.cli.model import _values as parse_values

    def parse(text: str) -> list[float]:
        return parse_values(text, name, low, high, low_open)
    parse.__name__ = name
    return parse


def _density_ratio(text: str):
    if text == "measured":
        return text
    try:
        return positive(text)
    except (ValueError, argparse.ArgumentTypeError):
        raise argparse.ArgumentTypeError(f"must be 'measured' or a number > 0, got {text!r}") from None



def _add_scene_options(parser: argparse.ArgumentParser) -> None:
    scene = parser.add_argument_group("scene (docs/dem_studies.md)")
    scene.add_argument("--h0-over-dmax", type=positive, default=3.0, metavar="R",
                       help="nominal inflow depth in Dmax (columns of round(R/0.95) grains; default 3)")
    scene.add_argument("--b-over-dmax", type=positive, default=3.0, metavar="R",
                       help="slit width b in Dmax (default 3: wide enough not to jam; the model "
                       "assumes free outflow)")
    scene.add_argument("--d-max", type=positive, default=0.01, metavar="M", help="Dmax in m (default 0.01)")
    scene.add_argument("--friction", type=non_negative, default=0.0, metavar="MU",
                       help="grain-grain and grain-dam friction (default 0; the bed is always frictionless)")
    scene.add_argument("--rolling-friction", type=non_negative, default=0.3, metavar="MU_R",
                       help="rolling resistance of grains and dam (default 0.3; acts only with "
                       "--friction above 0)")
    scene.add_argument("--restitution", type=positive, default=0.5, metavar="E",
                       help="normal restitution of every contact (default 0.5)")
    scene.add_argument("--youngs-modulus", type=positive, default=5e7, metavar="PA",
                       help="Young's modulus of the grains, Pa (default 5e7)")
    scene.add_argument("--seed", type=int, default=0, help="seed of the radii (default 0)")
    scene.add_argument("--max-duration", type=positive, default=5.0, metavar="S",
                       help="cap of each case's simulated time, s (default 5)")
    run = parser.add_argument_group("where the cases run")
    run.add_argument("--threads", type=whole, default=1, metavar="N",
                     help="numba threads per case (default 1; more only on an otherwise idle machine)")
    add_scaleout_arguments(run, "the cases")


def _scene_options(args) -> dict:
    from pipeline.studies import GrainMaterial

    if args.restitution > 1:
        raise ValueError(f"--restitution must be in (0, 1], got {args.restitution:g}")
    material = GrainMaterial(friction=args.friction, restitution=args.restitution,
                             youngs_modulus=args.youngs_modulus,
                             rolling_friction=args.rolling_friction)
    return dict(h0_over_dmax=args.h0_over_dmax, b_over_dmax=args.b_over_dmax, d_max_m=args.d_max,
                material=material, seed=args.seed, max_duration_s=args.max_duration,
                threads=args.threads)


def _progress(stage: str, total: int):
    from pipeline.progress import Progress

    progress = Progress(stage, total)

    def on_done(index, label, result):
        if isinstance(result, dict):
            wall = result.get("wall_time_s", result.get("run_time_s", math.nan))
            progress.line(f"{label}: done ({result.get('n_spheres', 0)} spheres, {wall:.1f} s)")
        else:
            progress.line(f"{label}: FAILED {result}")
    return progress, on_done


def format_rows(table, columns) -> str:
    """An aligned text table of some columns of a DataFrame (numbers to 4 digits, NaN '—')."""
    def cell(value) -> str:
        if isinstance(value, float | int) and not isinstance(value, bool):
            return "—" if isinstance(value, float) and math.isnan(value) else f"{value:.4g}"
        return str(value) if value == value and value is not None else "—"

    columns = [c for c in columns if c in table]
    rows = [[cell(v) for v in record] for record in table[columns].itertuples(index=False)]
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


def add_sweep_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``sweep`` (``pipeline dem sweep``) to ``subparsers``; returns its parser."""
    parser = subparsers.add_parser(
        "sweep",
        help="DEM runup tests over (Fr, B) from a steady inflow; fit alpha_u of eq. 5 -> DIR/dem_sweep.csv",
        description="Run a steady-inflow DEM runup test (horizontal frictionless bed, periodic slice "
        "of one slit period, a conveyor delivering depth h0 at u0 = Fr sqrt(g h0): eq. 5's own "
        "assumptions) for every combination of --froude and --B; measure h0 and u0 at the approach "
        "station before the shock arrives, h1 on the plateau behind the shock at the shock station, "
        "and the face runup; fit alpha_u of eq. 5 on the DEM h1/h0 and say where eq. 5 stays within "
        "15.6 % of the DEM (the reference paper's bound), where not, and where it has no shock. "
        "Writes DIR/dem_sweep.csv and DIR/dem_sweep_fit.json. Each option takes a value, a comma "
        "list (1,2,4) or a range start:stop:step. Definitions: docs/dem_studies.md.",
        epilog="Exit codes: 0 all cases ran, 1 some case failed in the DEM, 2 usage error.",
    )
    parser.add_argument("--froude", type=_values("froude", 0.0, low_open=True), required=True,
                        metavar="VALUES", help="set Froude numbers of the inflow, > 0")
    parser.add_argument("--B", type=_values("B", 0.0, 0.95), required=True, metavar="VALUES",
                        help="open fractions in [0, 0.95] (0: check dam)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for dem_sweep.csv and dem_sweep_fit.json (a campaign OUT works)")
    parser.add_argument("--k", type=positive, default=1.0, help="earth-pressure coefficient of eq. 5 (default 1)")
    parser.add_argument("--fit-k", action="store_true", help="fit k as well as alpha_u")
    parser.add_argument("--density-ratio", type=_density_ratio, default="measured", metavar="R",
                        help="rho1/rho0 of eq. 5: 'measured' (each case's phi1/phi0, default) or a value")
    _add_scene_options(parser)
    parser.set_defaults(handler=cmd_sweep, func=cmd_sweep)
    return parser


def add_convergence_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``convergence`` (``pipeline dem convergence``) to ``subparsers``; returns its parser."""
    from pipeline.studies.convergence import (
        DT_FRACTIONS,
        GRAIN_SCALES,
        REFERENCE_B,
        REFERENCE_FROUDE,
    )

    parser = subparsers.add_parser(
        "convergence",
        help="DEM error against wall time over time steps and particle scales -> DIR/dem_work_precision.csv",
        description="Run one reference sweep scene (default Fr = 3, B = 0.2) at several time steps "
        "(fractions of the scene's contact time) and particle scales (same geometry, grains coarser), "
        "each for the same simulated time; tabulate its wall time and the relative error of F'_peak, "
        "face runup and front velocity against the finest run (smallest step at the finest scale). "
        "Writes DIR/dem_work_precision.csv, which `pipeline report` plots. Wall times compare only "
        "when the runs do not share cores. Definitions: docs/dem_studies.md.",
        epilog="Exit codes: 0 all levels ran, 1 some level failed in the DEM, 2 usage error.",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for dem_work_precision.csv (a campaign OUT works)")
    parser.add_argument("--froude", type=positive, default=REFERENCE_FROUDE,
                        help=f"Froude number of the reference scene (default {REFERENCE_FROUDE:g})")
    parser.add_argument("--B", type=_values("B", 0.0, 0.95), default=[REFERENCE_B], metavar="VALUE",
                        help=f"open fraction of the reference scene (default {REFERENCE_B:g})")
    parser.add_argument("--dt-fractions", type=_values("dt-fractions", 0.0, 1.0, low_open=True),
                        default=list(DT_FRACTIONS), metavar="VALUES",
                        help="time steps as fractions of the contact time (default "
                        f"{','.join(f'{f:g}' for f in DT_FRACTIONS)})")
    parser.add_argument("--scales", type=_values("scales", 0.0, low_open=True),
                        default=list(GRAIN_SCALES), metavar="VALUES",
                        help="grain sizes over the reference Dmax (default "
                        f"{','.join(f'{s:g}' for s in GRAIN_SCALES)})")
    _add_scene_options(parser)
    parser.set_defaults(handler=cmd_convergence, func=cmd_convergence)
    return parser


def _check_out(out: Path, command: str) -> int | None:
    if out.exists() and not out.is_dir():
        print(f"pipeline dem {command}: --out: {out} exists and is not a folder", file=sys.stderr)
        return EXIT_USAGE
    return None


def cmd_sweep(args) -> int:
    from pipeline.studies.sweep import (
        fit_sweep,
        run_sweep,
        summary_text,
        sweep_specs,
        within_map,
        write_sweep,
    )

    if (code := _check_out(args.out, "sweep")) is not None:
        return code
    try:
        options = _scene_options(args)
        specs = sweep_specs(args.froude, args.B, **options)
    except ValueError as exc:
        print(f"pipeline dem sweep: {exc}", file=sys.stderr)
        return EXIT_USAGE
    progress, on_done = _progress("sweep", len(specs))
    start = time.perf_counter()
    try:
        table = run_sweep(specs, map_tasks=task_runner(args), on_done=on_done)
    except (ValueError, ConnectionError) as exc:  # a bad scheduler address, an unreachable cluster
        print(f"pipeline dem sweep: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_RUN_FAILED
    finally:
        progress.close()
    table, fit = fit_sweep(table, k=args.k, density_ratio=args.density_ratio, fit_k=args.fit_k)
    record = {"froude": args.froude, "B": args.B, "k": args.k, "fit_k": args.fit_k,
              "density_ratio": args.density_ratio,
              **{key: (value if not hasattr(value, "__dataclass_fields__") else vars(value))
                 for key, value in options.items()}}
    csv, fit_json = write_sweep(args.out, table, fit, options=record)
    print(format_rows(table, SWEEP_PRINTED))
    print()
    print(within_map(table).to_string())
    print()
    print(summary_text(table, fit))
    print(f"wrote {csv} and {fit_json} ({len(table)} cases, {time.perf_counter() - start:.0f} s)")
    failed = table["flags"].astype(str).str.startswith("dem_failed")
    for row in table[failed].itertuples():
        print(f"  FAILED Fr={row.froude_set:g}, B={row.B:g}: {row.flags}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed.any() else EXIT_OK


def cmd_convergence(args) -> int:
    from pipeline.studies.convergence import reference_spec, run_convergence, write_work_precision

    if (code := _check_out(args.out, "convergence")) is not None:
        return code
    if len(args.B) != 1:
        print("pipeline dem convergence: --B takes one value (the reference scene)", file=sys.stderr)
        return EXIT_USAGE
    try:
        reference = reference_spec(args.froude, args.B[0], **_scene_options(args))
    except ValueError as exc:
        print(f"pipeline dem convergence: {exc}", file=sys.stderr)
        return EXIT_USAGE
    levels = len(args.dt_fractions) * len(args.scales)
    progress, on_done = _progress("convergence", levels)
    try:
        table = run_convergence(reference, args.dt_fractions, args.scales, map_tasks=task_runner(args),
                                on_done=on_done)
    except (ValueError, ConnectionError) as exc:
        print(f"pipeline dem convergence: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_RUN_FAILED
    finally:
        progress.close()
    path = write_work_precision(args.out, table)
    print(format_rows(table, WORK_PRECISION_PRINTED))
    print(f"reference scene: Fr = {args.froude:g}, B = {args.B[0]:g}, {reference.duration_s:.3g} s "
          f"simulated per level; errors relative to the finest run (reference = True)")
    print(f"wrote {path} ({len(table)} levels)")
    failed = table["flags"].astype(str).str.startswith("dem_failed")
    for row in table[failed].itertuples():
        print(f"  FAILED scale {row.grain_scale:g}, dt fraction {row.dt_fraction:g}: {row.flags}",
              file=sys.stderr)
    return EXIT_RUN_FAILED if failed.any() else EXIT_OK


def add_slits_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``slits`` (``pipeline dem slits``) to ``subparsers``; returns its parser."""
    from pipeline.studies import slits

    parser = subparsers.add_parser(
        "slits",
        help="the slit-size study by DEM: alpha1, alpha2, passed fraction and runup against b/Dmax "
        "-> DIR/dem_slits*.csv",
        description="Feed one fixed approach flow (Froude number, depth in Dmax, the group's solid "
        "fraction in water) per group of the reference paper's Fig. 3 (20 deg / Cs 0.4 / two slits, "
        "25 deg / Cs 0.6 / one slit; the example campaign's flume) against a check dam and slit dams "
        "of the given b/Dmax at the real grain size, with replicas; reduce each by the experiment's "
        "rules and say, with numbers and spread, whether the DEM shows the paper's findings (alpha1 "
        "unchanged; alpha2 flat up to 1.8, dropping 23 % / 30-40 % to 3.6, flat beyond; critical "
        "spacing 3.6). Writes DIR/dem_slits.csv (every case), dem_slits_summary.csv and "
        "dem_slits_claims.csv; `pipeline report` shows them when DIR is the campaign's OUT. "
        "Definitions: docs/dem_studies.md.",
        epilog="Exit codes: 0 all cases ran, 1 some case failed in the DEM, 2 usage error.",
    )
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for the tables (a campaign OUT works)")
    parser.add_argument("--b-over-dmax", type=_values("b-over-dmax", 0.0, low_open=True),
                        default=list(slits.B_OVER_DMAX), metavar="VALUES",
                        help="slit spacings b/Dmax (the check dam is always added; default "
                        f"{','.join(f'{b:g}' for b in slits.B_OVER_DMAX)})")
    parser.add_argument("--froude", type=positive, default=slits.FROUDE,
                        help=f"Froude number of the approach flow (default {slits.FROUDE:g})")
    parser.add_argument("--depth-over-dmax", type=positive, default=slits.DEPTH_OVER_DMAX, metavar="R",
                        help=f"approach depth in Dmax (default {slits.DEPTH_OVER_DMAX:g})")
    parser.add_argument("--replicas", type=whole, default=slits.REPLICAS, metavar="N",
                        help=f"replicas per case (default {slits.REPLICAS})")
    parser.add_argument("--width", type=positive, default=slits.WIDTH_M, metavar="M",
                        help=f"simulated slice, m: a check dam's; slit dams whole slit periods (default {slits.WIDTH_M:g})")
    parser.add_argument("--feed", type=positive, default=slits.FEED_S, metavar="S",
                        help=f"how long the inlet feeds, s (default {slits.FEED_S:g})")
    parser.add_argument("--duration", type=positive, default=slits.DURATION_S, metavar="S",
                        help=f"longest simulated time per case, s (default {slits.DURATION_S:g})")
    parser.add_argument("--groups", choices=("both", "20-0.4", "25-0.6"), default="both",
                        help="which group(s) of Fig. 3 (default both)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the first replica (default 0)")
    add_scaleout_arguments(parser, "the cases")
    parser.set_defaults(handler=cmd_slits, func=cmd_slits)
    return parser


def cmd_slits(args) -> int:
    import pandas as pd

    from pipeline.errors import InputError
    from pipeline.replicate.replica import ReplicateError, replicate_task
    from pipeline.studies import slits

    if (code := _check_out(args.out, "slits")) is not None:
        return code
    groups = [g for g in slits.GROUPS if args.groups in ("both", f"{g[0]:g}-{g[1]:g}")]
    try:
        specs = slits.study_specs(b_over_dmax=args.b_over_dmax, froude=args.froude,
                                  depth_over_dmax=args.depth_over_dmax, replicas=args.replicas,
                                  width_m=args.width, feed_s=args.feed, duration_s=args.duration,
                                  groups=groups, seed=args.seed)
    except InputError as exc:
        print(f"pipeline dem slits: {exc}", file=sys.stderr)
        return EXIT_USAGE
    from pipeline.progress import Progress

    progress = Progress("slits", len(specs))
    rows, failed = [], []
    labels = [f"{s['run_id']} replica {s['replica'] + 1}" for s in specs]

    def on_done(index, label, result):
        if isinstance(result, dict):
            row = slits.case_row(specs[index], result)
            rows.append(row)
            progress.line(f"{label}: done ({row['n_particles']} particles, {row['wall_s']:.0f} s; v "
                          f"{row['velocity_m_s']:.3g} m/s, h {row['depth_m']:.3g} m, alpha1 {row['alpha1']:.3g}, "
                          f"alpha2 {row['alpha2']:.3g}, passed {row['passed_fraction']:.2f})")
        else:
            message = str(result) if isinstance(result, InputError | ReplicateError | Exception) else \
                getattr(result, "message", str(result))
            failed.append((label, message))
            progress.line(f"{label}: FAILED {message}")
    start = time.perf_counter()
    try:
        task_runner(args)(replicate_task, specs, labels=labels, on_done=on_done)
    except (ValueError, ConnectionError) as exc:
        print(f"pipeline dem slits: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_RUN_FAILED
    finally:
        progress.close()
    if not rows:
        print("pipeline dem slits: no case ran", file=sys.stderr)
        return EXIT_RUN_FAILED
    summary, claims = slits.write_study(args.out, pd.DataFrame(rows, columns=list(slits.CASE_COLUMNS)))
    print(format_rows(summary, ("group", "b_over_dmax", "B", "n", "alpha1", "alpha1_spread", "alpha2",
                                "alpha2_spread", "passed_fraction", "runup_m", "runup_ratio", "approach_ok")))
    print()
    for row in claims.itertuples(index=False):
        print(f"{row.group}: {row.claim}: paper {row.paper}; DEM {row.dem}: {row.holds}")
    print(f"wrote {args.out / slits.SLITS_CSV}, {slits.SLITS_SUMMARY_CSV}, {slits.SLITS_CLAIMS_CSV} "
          f"({len(rows)} cases, {time.perf_counter() - start:.0f} s)")
    for label, message in failed:
        print(f"  FAILED {label}: {message}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK


def build_parser():
    """``pipeline dem`` with only the ``sweep`` and ``convergence`` subcommands."""
    from pipeline.cli.common import Parser

    parser = Parser(prog="pipeline dem", description="DEM studies under eq. 5's assumptions "
                    "(docs/dem_studies.md).")
    sub = parser.add_subparsers(dest="dem_command", metavar="SUBCOMMAND", parser_class=Parser,
                                required=True)
    add_sweep_parser(sub)
    add_convergence_parser(sub)
    add_slits_parser(sub)
    return parser


def main(argv: list[str]) -> int:
    """Run ``sweep ...``, ``convergence ...`` or ``slits ...`` (``argv`` without the leading ``dem``)."""
    args = build_parser().parse_args(argv)
    return args.handler(args)
