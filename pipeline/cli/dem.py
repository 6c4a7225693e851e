"""The ``pipeline dem`` command: the DEM replicate of a campaign's runs and the DEM studies.

Real subcommands, listed by ``pipeline dem --help``:

``run`` (the default subcommand)
    the DEM replicate of every run file -> ``/dem`` in each .h5, ``OUT/dem_results.csv`` and
    ``OUT/comparison.csv`` (docs/dem_replicate.md). ``pipeline dem OUT`` is ``pipeline dem run
    OUT`` whenever OUT is not a subcommand's name; an OUT folder named like one is given as
    ``pipeline dem run sweep`` or ``pipeline dem ./sweep``.
``sweep``, ``convergence``, ``slits``
    the DEM runup sweep under eq. 5's assumptions, the DEM work-precision study and the
    slit-size study by DEM, each writing its tables to ``--out DIR`` (docs/dem_studies.md).

Thin: parses arguments, calls :mod:`pipeline.replicate.stage` or :mod:`pipeline.studies`,
prints and sets the exit code (0 all good, 1 some run or case failed, 2 usage error; README,
Commands). The replicate's progress is :class:`pipeline.progress.RunProgress`; each run ends
with a one-line summary (particles, simulated and wall time, DEM v, h, Fr, F'_peak, runup).

:func:`register` adds the command to the ``pipeline`` parser; :func:`add_sweep_parser`,
:func:`add_convergence_parser` and :func:`add_slits_parser` each add one study to a subparsers
object of :class:`~pipeline.cli.common.Parser` and set ``handler`` (also as ``func``).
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
    Parser,
    add_scaleout_arguments,
    existing_dir,
    format_table,
    non_negative,
    particle_scale,
    positive,
    run_files_or_say,
    summary,
    task_runner,
    value_list,
    whole,
)
from pipeline.paper import DEVIATION_PERCENT

#: The subcommand ``pipeline dem OUT`` means: the replicate.
REPLICATE_COMMAND = "run"
#: The studies, the other subcommands of ``pipeline dem``.
STUDY_COMMANDS = ("sweep", "convergence", "slits")
#: Columns of the sweep table printed on the terminal (all of them are in dem_sweep.csv).
SWEEP_PRINTED = ("froude_set", "B", "n_spheres", "froude", "shock_depth_ratio", "face_runup_ratio",
                 "density_ratio", "h1_drift", "shock_speed_m_s", "shock_speed_mass_m_s",
                 "H_model", "deviation", "within_" + DEVIATION_PERCENT.replace(".", "_"), "wall_time_s", "flags")
WORK_PRECISION_PRINTED = ("grain_scale", "n_spheres", "dt_fraction", "dt_s", "run_time_s",
                          "f_peak_n_per_m", "runup_m", "front_velocity_m_s", "error_f_peak",
                          "error_runup", "error_front_velocity")
#: What ``pipeline dem --help`` and ``pipeline dem OUT --help`` say the replicate does.
REPLICATE_DESCRIPTION = (
    "Replicate each run in the DEM: feed its measured approach flow (v, h, bulk "
        "density from /reduced, the depth record at the station when h came from the video; a run "
        "without video its [reduce] v and h) through an inlet just upstream of the depth station, at "
        "the real grain size, against the run's check-dam plate or slit-dam posts; record virtual "
        "sensors matching the lab's, reduce each replicate by the experiment's rules, check that its "
        "v and h are the measured ones (5 %, 10 %) and set its P_peak, F'_peak, alpha1, alpha2, runup "
        "and static load against the experiment with a verdict each, over [dem] replicas (3) for the "
        "spread. Stored as /dem in the run file; OUT/dem_results.csv lists the replicates, "
        "OUT/comparison.csv sets experiment, DEM and the analytical models side by side. The [dem] "
        "table of run.toml or campaign.toml sets the slice, replicas, material and more "
        "(approach = \"release\": the dam break from a release box). Runs whose inputs did not change "
        "are skipped; a run that fails is reported and the others go on. See docs/dem_replicate.md.")
#: ... and what it adds: the studies, an OUT named like a subcommand, the exit codes.
REPLICATE_EPILOG = (
    "Studies: `pipeline dem sweep --froude ... --B ... --out DIR` (steady-inflow runup sweep, "
    "eq. 5 against the DEM), `pipeline dem convergence --out DIR` (work-precision) and "
    "`pipeline dem slits --out DIR` (the slit-size study by DEM); see docs/dem_studies.md. "
    "An OUT folder named like a subcommand is given as `pipeline dem run OUT` (or with a path: "
    "`pipeline dem ./sweep`). Exit codes: 0 all good, 1 some run failed, 2 usage error.")


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``dem`` with its subcommands to the ``pipeline`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``parser.add_subparsers(parser_class=Parser)`` returned in
        :func:`pipeline.cli.build_parser` (a :class:`~pipeline.cli.common.Parser` is needed
        for the default subcommand).

    Returns
    -------
    argparse.ArgumentParser
        The ``dem`` parser.
    """
    parser = subparsers.add_parser(
        "dem",
        help="DEM replicate of each run -> /dem in each .h5, OUT/dem_results.csv, OUT/comparison.csv",
        usage="%(prog)s [run] OUT [--runs RUN_ID ...] [--scale S] [--force]\n"
        "                    [--workers N | --scheduler ADDR]\n"
        f"       %(prog)s {{{','.join(STUDY_COMMANDS)}}} --out DIR ...",
        description=REPLICATE_DESCRIPTION,
        epilog=REPLICATE_EPILOG,
        default_subcommand=REPLICATE_COMMAND,
    )
    sub = parser.add_subparsers(dest="dem_command", metavar="SUBCOMMAND", parser_class=Parser,
                                prog=parser.prog)
    add_replicate_parser(sub, prog=parser.prog)
    add_sweep_parser(sub)
    add_convergence_parser(sub)
    add_slits_parser(sub)
    return parser


def add_replicate_parser(subparsers, prog: str = "pipeline dem") -> argparse.ArgumentParser:
    """Add ``run`` (``pipeline dem [run] OUT``, the replicate) to ``subparsers``; returns its
    parser, named ``prog`` in usage and messages (the form without ``run`` is the usual one)."""
    parser = subparsers.add_parser(
        REPLICATE_COMMAND,
        prog=prog,
        help="DEM replicate of each run of OUT, the default subcommand: `pipeline dem OUT` is "
        "`pipeline dem run OUT`",
        description=REPLICATE_DESCRIPTION,
        epilog=REPLICATE_EPILOG,
    )
    parser.add_argument("out", type=existing_dir, metavar="OUT", help="output folder of `pipeline ingest` / `reduce`")
    parser.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs (the tables still list all)")
    parser.add_argument("--scale", type=particle_scale, default=None, metavar="S",
                        help="particle-count scale in (0, 1] for every run, overriding [dem] scale "
                        "(coarse-grains every diameter by S^(-1/3))")
    parser.add_argument("--force", action="store_true", help="redo runs even if their inputs are unchanged")
    add_scaleout_arguments(parser, "the replicates")
    parser.set_defaults(handler=cmd_dem)
    return parser


def cmd_dem(args) -> int:
    """Handler of ``pipeline dem [run] OUT`` (returns the exit code)."""
    from pipeline.progress import Progress, RunProgress
    from pipeline.replicate.stage import dem_campaign

    paths = run_files_or_say("dem", args.out)
    if not paths:
        return EXIT_RUN_FAILED
    total = len(args.runs) if args.runs else len(paths)
    lines = Progress("dem", total)
    sim = RunProgress(position=1 if total > 1 else 0)  # Progress shows a bar for more than one run
    described: list[str] = []

    def report(outcome):
        sim.close()
        text = f"{outcome.run_id}: {outcome.status}" + (f" ({outcome.message})" if outcome.message else "")
        lines.line(text + f" [{outcome.seconds:.1f} s]")

    try:
        outcomes = dem_campaign(args.out, only=args.runs, force=args.force, scale=args.scale,
                                report=report, progress=sim, describe=described.append,
                                run_task=None if args.workers is None and args.scheduler is None
                                else task_runner(args))
    except (ValueError, ConnectionError) as exc:  # a bad scheduler address, an unreachable cluster
        print(f"pipeline dem: {exc}", file=sys.stderr)
        return EXIT_USAGE if isinstance(exc, ValueError) else EXIT_RUN_FAILED
    finally:
        sim.close()
        lines.close()
    code = summary("dem", outcomes)
    for line in described:
        print(f"  {line}")
    return code


def main(argv: list[str]) -> int:
    """``pipeline dem`` with the arguments ``argv`` (those after ``dem``); returns the exit code."""
    from pipeline.cli import main as pipeline_main

    return pipeline_main(["dem", *argv])


# --- the studies -------------------------------------------------------------------------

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
        f"{DEVIATION_PERCENT} % of the DEM (the reference paper's bound), where not, and where it has no shock. "
        "Writes DIR/dem_sweep.csv and DIR/dem_sweep_fit.json. Each option takes a value, a comma "
        "list (1,2,4) or a range start:stop:step. Definitions: docs/dem_studies.md.",
        epilog="Exit codes: 0 all cases ran, 1 some case failed in the DEM, 2 usage error.",
    )
    parser.add_argument("--froude", type=value_list("froude", 0.0, low_open=True), required=True,
                        metavar="VALUES", help="set Froude numbers of the inflow, > 0")
    parser.add_argument("--B", type=value_list("B", 0.0, 0.95), required=True, metavar="VALUES",
                        help="open fractions in [0, 0.95] (0: check dam)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for dem_sweep.csv and dem_sweep_fit.json (a campaign OUT works)")
    parser.add_argument("--k", type=positive, default=1.0, help="earth-pressure coefficient of eq. 5 (default 1)")
    parser.add_argument("--fit-k", action="store_true", help="fit k as well as alpha_u")
    parser.add_argument("--density-ratio", type=_density_ratio, default="measured", metavar="R",
                        help="rho1/rho0 of eq. 5: 'measured' (each case's phi1/phi0, default) or a value")
    _add_scene_options(parser)
    parser.set_defaults(handler=cmd_dem_sweep, func=cmd_dem_sweep, command="dem sweep", log_out=None)
    return parser


def add_convergence_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``convergence`` (``pipeline dem convergence``) to ``subparsers``; returns its parser,
    whose arguments are added when it is first used (their defaults come from
    :mod:`pipeline.studies.convergence`, not imported by the other commands)."""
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
        arguments=_convergence_arguments,
    )
    parser.set_defaults(handler=cmd_dem_convergence, func=cmd_dem_convergence, command="dem convergence",
                        log_out=None)
    return parser


def _convergence_arguments(parser: argparse.ArgumentParser) -> None:
    from pipeline.studies.convergence import (
        DT_FRACTIONS,
        GRAIN_SCALES,
        REFERENCE_B,
        REFERENCE_FROUDE,
    )

    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for dem_work_precision.csv (a campaign OUT works)")
    parser.add_argument("--froude", type=positive, default=REFERENCE_FROUDE,
                        help=f"Froude number of the reference scene (default {REFERENCE_FROUDE:g})")
    parser.add_argument("--B", type=value_list("B", 0.0, 0.95), default=[REFERENCE_B], metavar="VALUE",
                        help=f"open fraction of the reference scene (default {REFERENCE_B:g})")
    parser.add_argument("--dt-fractions", type=value_list("dt-fractions", 0.0, 1.0, low_open=True),
                        default=list(DT_FRACTIONS), metavar="VALUES",
                        help="time steps as fractions of the contact time (default "
                        f"{','.join(f'{f:g}' for f in DT_FRACTIONS)})")
    parser.add_argument("--scales", type=value_list("scales", 0.0, low_open=True),
                        default=list(GRAIN_SCALES), metavar="VALUES",
                        help="grain sizes over the reference Dmax (default "
                        f"{','.join(f'{s:g}' for s in GRAIN_SCALES)})")
    _add_scene_options(parser)


def _check_out(out: Path, command: str) -> int | None:
    if out.exists() and not out.is_dir():
        print(f"pipeline dem {command}: --out: {out} exists and is not a folder", file=sys.stderr)
        return EXIT_USAGE
    return None


def cmd_dem_sweep(args) -> int:
    """Handler of ``pipeline dem sweep`` (returns the exit code)."""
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
    print(format_table(table, SWEEP_PRINTED))
    print()
    print(within_map(table).to_string())
    print()
    print(summary_text(table, fit))
    print(f"wrote {csv} and {fit_json} ({len(table)} cases, {time.perf_counter() - start:.0f} s)")
    failed = table["flags"].astype(str).str.startswith("dem_failed")
    for row in table[failed].itertuples():
        print(f"  FAILED Fr={row.froude_set:g}, B={row.B:g}: {row.flags}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed.any() else EXIT_OK


def cmd_dem_convergence(args) -> int:
    """Handler of ``pipeline dem convergence`` (returns the exit code)."""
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
    print(format_table(table, WORK_PRECISION_PRINTED))
    print(f"reference scene: Fr = {args.froude:g}, B = {args.B[0]:g}, {reference.duration_s:.3g} s "
          f"simulated per level; errors relative to the finest run (reference = True)")
    print(f"wrote {path} ({len(table)} levels)")
    failed = table["flags"].astype(str).str.startswith("dem_failed")
    for row in table[failed].itertuples():
        print(f"  FAILED scale {row.grain_scale:g}, dt fraction {row.dt_fraction:g}: {row.flags}",
              file=sys.stderr)
    return EXIT_RUN_FAILED if failed.any() else EXIT_OK


def add_slits_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``slits`` (``pipeline dem slits``) to ``subparsers``; returns its parser, whose
    arguments are added when it is first used (their defaults come from
    :mod:`pipeline.studies.slits`)."""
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
        arguments=_slits_arguments,
    )
    parser.set_defaults(handler=cmd_dem_slits, func=cmd_dem_slits, command="dem slits", log_out=None)
    return parser


def _slits_arguments(parser: argparse.ArgumentParser) -> None:
    from pipeline.studies import slits

    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="folder for the tables (a campaign OUT works)")
    parser.add_argument("--b-over-dmax", type=value_list("b-over-dmax", 0.0, low_open=True),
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


def cmd_dem_slits(args) -> int:
    """Handler of ``pipeline dem slits`` (returns the exit code)."""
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
    study_summary, claims = slits.write_study(args.out, pd.DataFrame(rows, columns=list(slits.CASE_COLUMNS)))
    print(format_table(study_summary, ("group", "b_over_dmax", "B", "n", "alpha1", "alpha1_spread", "alpha2",
                                "alpha2_spread", "passed_fraction", "runup_m", "runup_ratio", "approach_ok")))
    print()
    for row in claims.itertuples(index=False):
        print(f"{row.group}: {row.claim}: paper {row.paper}; DEM {row.dem}: {row.holds}")
    print(f"wrote {args.out / slits.SLITS_CSV}, {slits.SLITS_SUMMARY_CSV}, {slits.SLITS_CLAIMS_CSV} "
          f"({len(rows)} cases, {time.perf_counter() - start:.0f} s)")
    for label, message in failed:
        print(f"  FAILED {label}: {message}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK
