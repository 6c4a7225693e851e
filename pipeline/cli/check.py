"""The ``pipeline check`` command: a dry run of ingest on a campaign, nothing written. Thin:
parses arguments, calls :mod:`pipeline.check`, prints one line per run and its problems, and
sets the exit code (0 every run would ingest, 1 some would not, 2 usage error; README,
Commands).

:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse

from pipeline.cli.common import EXIT_OK, EXIT_RUN_FAILED, existing_dir


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``check`` to the ``pipeline`` parser (the subparsers of
    :func:`pipeline.cli.build_parser`); returns its parser."""
    check = subparsers.add_parser(
        "check",
        help="dry run of ingest: list every problem of each run, write nothing",
        description="Check every run folder of CAMPAIGN for what `pipeline ingest` needs, without "
        "writing anything: run.toml (merged over campaign.toml) against the schema; every log "
        "present, readable and its header parsed (no sample is read); each sensor's channel in "
        "its log with a known, positive sampling interval and duration; barrier sensors at "
        "distinct heights on the face, listed from the lowest up; the video opened (one frame "
        "read), its markers well conditioned and the depth station in view. Prints `<run_id>: "
        "ok` or the run's problems, each as `file: field: message`, then a summary line.",
        epilog="Exit codes: 0 every run would ingest, 1 some run would not, 2 usage error.",
    )
    check.add_argument("campaign", type=existing_dir, metavar="CAMPAIGN",
                       help="campaign folder (read-only)")
    check.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs")
    check.set_defaults(handler=cmd_check)
    return check


def cmd_check(args) -> int:
    """Handler of ``pipeline check`` (returns the exit code)."""
    from pipeline.check import check_campaign

    def report(result):
        if result.ok:
            print(f"{result.run_id}: ok", flush=True)
            return
        count = len(result.problems)
        print(f"{result.run_id}: {count} problem{'s' if count > 1 else ''}", flush=True)
        for problem in result.problems:
            print(f"  {problem}", flush=True)

    results = check_campaign(args.campaign, only=args.runs, report=report)
    failed = [r for r in results if not r.ok]
    problems = sum(len(r.problems) for r in failed)
    print(f"check: {len(results) - len(failed)} ok, {len(failed)} with problems"
          + (f" ({problems} problem{'s' if problems > 1 else ''})" if failed else ""))
    return EXIT_RUN_FAILED if failed else EXIT_OK
