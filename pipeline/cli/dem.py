"""The ``pipeline dem`` command: a DEM replicate of every run file -> ``/dem`` in each .h5,
``OUT/dem_results.csv`` and ``OUT/comparison.csv``. Thin: parses arguments, calls
:mod:`pipeline.replicate.stage`, prints and sets the exit code (0 all good, 1 some run failed,
2 usage error; README, Commands).

Progress: on a terminal a bar per replica in simulated seconds from its first second (the
settling of its packing included), with tqdm's estimate of the time left; elsewhere (logs,
pipes) a plain line at every tenth of the estimated total with the simulated time, the wall
time so far and a linear estimate of the time left. Each run ends with
a one-line summary (particles, simulated and wall time, DEM v, h, Fr, F'_peak, runup).

:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import TextIO

from pipeline.cli.common import (
    EXIT_RUN_FAILED,
    EXIT_USAGE,
    add_scaleout_arguments,
    existing_dir,
    summary,
    task_runner,
)

#: Plain progress lines at every this fraction of a run's simulated duration.
PLAIN_STEP = 0.1


def scale_type(text: str) -> float:
    """A particle-count scale in (0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text!r}") from None
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text!r}")
    return value


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``dem`` to the ``pipeline`` parser.

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        What ``parser.add_subparsers(...)`` returned in :func:`pipeline.cli.build_parser`.

    Returns
    -------
    argparse.ArgumentParser
        The ``dem`` parser.
    """
    parser = subparsers.add_parser(
        "dem",
        help="DEM replicate of each run -> /dem in each .h5, OUT/dem_results.csv, OUT/comparison.csv",
        description="Replicate each run in the DEM: feed its measured approach flow (v, h, bulk "
        "density from /reduced, the depth record at the station when h came from the video; a run "
        "without video its [reduce] v and h) through an inlet just upstream of the depth station, at "
        "the real grain size, against the run's check-dam plate or slit-dam posts; record virtual "
        "sensors matching the lab's, reduce each replicate by the experiment's rules, check that its "
        "v and h are the measured ones (5 %%, 10 %%) and set its P_peak, F'_peak, alpha1, alpha2, runup "
        "and static load against the experiment with a verdict each, over [dem] replicas (3) for the "
        "spread. Stored as /dem in the run file; OUT/dem_results.csv lists the replicates, "
        "OUT/comparison.csv sets experiment, DEM and the analytical models side by side. The [dem] "
        "table of run.toml or campaign.toml sets the slice, replicas, material and more "
        "(approach = \"release\": the dam break from a release box). Runs whose inputs did not change "
        "are skipped; a run that fails is reported and the others go on. See docs/dem_replicate.md.",
        epilog="Studies: `pipeline dem sweep --froude ... --B ... --out DIR` (steady-inflow runup "
        "sweep, eq. 5 against the DEM), `pipeline dem convergence --out DIR` (work-precision) and "
        "`pipeline dem slits --out DIR` (the slit-size study by DEM); "
        "see docs/dem_studies.md. Exit codes: 0 all good, 1 some run failed, 2 usage error.",
    )
    parser.add_argument("out", type=existing_dir, metavar="OUT", help="output folder of `pipeline ingest` / `reduce`")
    parser.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs (the tables still list all)")
    parser.add_argument("--scale", type=scale_type, default=None, metavar="S",
                        help="particle-count scale in (0, 1] for every run, overriding [dem] scale "
                        "(coarse-grains every diameter by S^(-1/3))")
    parser.add_argument("--force", action="store_true", help="redo runs even if their inputs are unchanged")
    add_scaleout_arguments(parser, "the replicates")
    parser.set_defaults(handler=cmd_dem)
    return parser


class RunProgress:
    """Simulated-time progress of the run being replicated (module docstring)."""

    def __init__(self, stream: TextIO | None = None, position: int = 0):
        self.stream = stream or sys.stderr
        self.position = position  # 1 below the stage's own bar (pipeline.progress.Progress)
        self.tty = self.stream.isatty()
        self.run_id: str | None = None
        self._bar = None
        self._start = 0.0
        self._next = 0.0

    def __call__(self, run_id: str, t_s: float, duration_s: float) -> None:
        if run_id != self.run_id:
            self.close()
            self.run_id, self._start, self._next = run_id, time.perf_counter(), PLAIN_STEP * duration_s
            if self.tty:
                from tqdm import tqdm

                self._bar = tqdm(total=round(duration_s, 6), desc=f"dem {run_id}", unit="s sim",
                                 file=self.stream, leave=False, position=self.position,
                                 bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3f}/{total:.3f} s "
                                            "simulated [{elapsed}<{remaining}]")
        if self._bar is not None:
            if abs(self._bar.total - duration_s) > 1e-9:  # the estimate firms up once settled
                self._bar.total = round(duration_s, 6)
            self._bar.update(round(t_s - self._bar.n, 6))
        elif t_s >= self._next and t_s > 0:
            wall = time.perf_counter() - self._start
            left = wall * (duration_s - t_s) / t_s
            print(f"dem {run_id}: {t_s:.3f}/{duration_s:.3f} s simulated, {wall:.0f} s wall, "
                  f"at most ~{left:.0f} s left", file=self.stream, flush=True)
            self._next += PLAIN_STEP * duration_s

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._bar, self.run_id = None, None


def cmd_dem(args) -> int:
    """Handler of ``pipeline dem`` (returns the exit code)."""
    from pipeline.progress import Progress
    from pipeline.reduce.stage import run_files
    from pipeline.replicate.stage import dem_campaign

    paths = run_files(args.out)
    if not paths:
        print(f"pipeline dem: no run files in {Path(args.out) / 'runs'} (run `pipeline ingest` first)",
              file=sys.stderr)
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
