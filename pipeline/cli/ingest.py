"""The ``pipeline ingest`` command: raw logs and video -> ``OUT/runs/<run_id>.h5``.

Thin: parses arguments, calls :func:`pipeline.ingest.campaign.ingest_campaign`, prints one line
per run and the summary, and sets the exit code (0 all good, 1 some run failed, 2 usage error;
README, Commands). :func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
from pathlib import Path

from pipeline.cli.common import existing_dir, summary


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``ingest`` to the ``pipeline`` parser; returns its parser."""
    ingest = subparsers.add_parser(
        "ingest",
        help="raw logs -> OUT/runs/<run_id>.h5",
        description="Read every run folder of CAMPAIGN (its run.toml, merged over campaign.toml, and "
        "the DAQ logs it names), calibrate and time-align the sensors, and write one HDF5 file per "
        "run to OUT/runs/. Runs whose inputs did not change since the last ingest are skipped. A "
        "run that fails is reported and leaves every other run and earlier output intact.",
    )
    ingest.add_argument("campaign", type=existing_dir, metavar="CAMPAIGN", help="campaign folder (read-only)")
    ingest.add_argument("--out", type=Path, required=True, metavar="OUT", help="output folder")
    ingest.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs")
    ingest.add_argument("--force", action="store_true", help="redo runs even if their inputs are unchanged")
    ingest.set_defaults(handler=cmd_ingest)
    return ingest


def cmd_ingest(args) -> int:
    """Handler of ``pipeline ingest`` (returns the exit code)."""
    from pipeline.ingest.campaign import ingest_campaign
    from pipeline.progress import Progress
    from pipeline.stages import campaign_runs

    runs = campaign_runs(args.campaign, exclude=args.out)  # a usage error when it is no campaign
    total = len(args.runs) if args.runs else len(runs)
    progress = Progress("ingest", total)

    def report(outcome):
        progress.line(f"{outcome.run_id}: {outcome.status}" + (f" ({outcome.message})" if outcome.message else "") + f" [{outcome.seconds:.2f} s]")

    try:
        outcomes = ingest_campaign(args.campaign, args.out, only=args.runs, force=args.force, report=report)
    finally:
        progress.close()
    return summary("ingest", outcomes)
