"""The ``pipeline run`` command: every stage on a campaign, incrementally (the scheduled job).

Thin: parses arguments, calls :func:`pipeline.scheduled.run_campaign`, prints and sets the exit
code: 0 all good, 1 some run failed (listed) or a stage (the report build) failed, 2 usage
error (no campaign, OUT cannot be written), 3 OUT is locked by another ``pipeline run`` (after
``--wait`` seconds), 130 interrupted. See docs/scheduled.md.

:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli.common import (
    EXIT_LOCKED,
    EXIT_USAGE,
    add_scaleout_arguments,
    existing_dir,
    non_negative,
    particle_scale,
    summary,
    task_runner,
)


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``run`` to the ``pipeline`` parser (the subparsers of
    :func:`pipeline.cli.build_parser`); returns its parser."""
    run = subparsers.add_parser(
        "run",
        help="all stages, incremental (the scheduled job)",
        description="Ingest, reduce and report a campaign into OUT, redoing only what changed: a "
        "run whose inputs (manifest, raw files, package version, options) are unchanged is "
        "skipped, and the report is rebuilt only when something it shows changed (or it is "
        "missing). A second run on unchanged inputs does no work and says so. One `pipeline run` "
        "at a time may write OUT (lock file OUT/pipeline-run.lock; the lock of a killed run is "
        "taken over); every run and stage is logged to OUT/logs/pipeline-run-YYYY-MM-DD.log. "
        "Progress is a bar on a terminal and plain lines otherwise.",
        epilog="Exit codes: 0 all good; 1 some run failed (listed) or the report failed; 2 usage "
        "error (not a campaign, OUT cannot be written); 3 OUT is locked by another `pipeline run` "
        "(its pid, host and start time are named); 130 interrupted by Ctrl-C (outputs intact; rerun "
        "to continue).",
    )
    run.add_argument("campaign", type=existing_dir, metavar="CAMPAIGN", help="campaign folder (read-only)")
    run.add_argument("--out", type=Path, required=True, metavar="OUT", help="output folder")
    run.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs (the tables and report cover all)")
    run.add_argument("--force", action="store_true", help="redo every stage even if its inputs are unchanged")
    run.add_argument("--wait", type=non_negative, default=0.0, metavar="SECONDS",
                     help="wait up to SECONDS for another `pipeline run` on OUT to finish (default 0: exit at once with code 3)")
    dem = run.add_argument_group("DEM replicates (docs/dem_replicate.md, docs/scaleout.md)")
    dem.add_argument("--dem", action="store_true",
                     help="also replicate every run in the DEM (after reduce; incremental like the other stages)")
    dem.add_argument("--dem-scale", type=particle_scale, default=None, metavar="S",
                     help="particle-count scale in (0, 1] of every replicate, overriding [dem] scale")
    add_scaleout_arguments(dem, "the replicates")
    run.set_defaults(handler=cmd_run)
    return run


def dem_stage(args):
    """The DEM replicate as a per-run stage of ``pipeline run`` (on the workers asked for)."""
    import functools

    from pipeline.progress import RunProgress
    from pipeline.replicate.stage import dem_campaign
    from pipeline.scheduled import Stage

    serial = args.workers is None and args.scheduler is None
    return Stage("dem", functools.partial(
        dem_campaign, scale=args.dem_scale, run_task=None if serial else task_runner(args),
        progress=RunProgress(position=1) if serial else None))


def cmd_run(args) -> int:
    """Handler of ``pipeline run`` (returns the exit code)."""
    from pipeline.scheduled import LockHeld, run_campaign

    def notify(text: str) -> None:
        print(f"pipeline run: {text}", file=sys.stderr, flush=True)

    if not args.dem and (args.dem_scale is not None or args.workers is not None or args.scheduler is not None):
        print("pipeline run: --dem-scale, --workers and --scheduler need --dem", file=sys.stderr)
        return EXIT_USAGE
    stages = [dem_stage(args)] if args.dem else []
    try:
        result = run_campaign(args.campaign, args.out, only=args.runs, force=args.force,
                              wait_s=args.wait, notify=notify, stages=stages)
    except LockHeld as exc:
        print(f"pipeline run: {exc}; try again later or pass --wait SECONDS", file=sys.stderr)
        return EXIT_LOCKED
    # a run's failure, of any kind, is that run's outcome (listed below); a bad --scheduler
    # address is refused where it is parsed, an unreachable cluster stops the DEM stage alone
    for stage in result.stages:
        if stage.name in ("model", "report"):  # campaign-wide steps: a status, no per-run outcomes
            print(f"{stage.name}: {stage.status} ({stage.note})" if stage.note else f"{stage.name}: {stage.status}")
        else:
            if stage.outcomes or stage.status != "failed":
                summary(stage.name, stage.outcomes)
            if stage.note:
                print(f"  {stage.note}")
    print(f"run: {result.text()} [{result.seconds:.1f} s; log in {Path(args.out) / 'logs'}]")
    return result.exit_code
