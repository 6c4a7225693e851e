"""What every ``pipeline`` command shares: exit codes, argument types, the stage summary.

Exit codes (DESIGN.md section 5): 0 all good, 1 some run failed, 2 usage error.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE = 0, 1, 2


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit 2 with a short message."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def existing_dir(text: str) -> Path:
    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder")
    return path


def positive(text: str) -> float:
    value = float(text)
    if not value > 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def whole(text: str) -> int:
    """A whole number >= 1 (counts of workers, threads)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def add_scaleout_arguments(parser, what: str = "the DEM runs") -> None:
    """``--workers N`` | ``--scheduler ADDR``: where DEM work runs (docs/scaleout.md)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=whole, default=None, metavar="N",
                       help=f"run {what} on N local Dask worker processes (default: in this process)")
    where.add_argument("--scheduler", default=None, metavar="ADDR",
                       help=f"run {what} on a lab Dask cluster, e.g. tcp://host:8786 (docs/scaleout.md)")


def task_runner(args):
    """:func:`pipeline.scaleout.map_tasks` bound to ``args.workers`` / ``args.scheduler``."""
    import functools

    from pipeline.scaleout import map_tasks

    if getattr(args, "workers", None) is None and getattr(args, "scheduler", None) is None:
        return map_tasks
    return functools.partial(map_tasks, workers=args.workers, scheduler=args.scheduler)


def summary(stage: str, outcomes) -> int:
    """Print a stage's counts and its failed runs (stderr); the exit code they call for."""
    failed = [o for o in outcomes if o.failed]
    counts = {s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "partial", "failed")}
    partial = f", {counts['partial']} partly done" if counts["partial"] else ""
    print(f"{stage}: {counts['done']} done, {counts['skipped']} unchanged (skipped){partial}, {counts['failed']} failed")
    for outcome in failed:
        label = "FAILED" if outcome.status == "failed" else "PARTLY DONE"
        print(f"  {label} {outcome.run_id}: {outcome.message}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK
