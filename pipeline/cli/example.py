"""The ``pipeline example`` command: the bundled synthetic campaign with its known truth.

Thin: parses arguments, calls :func:`pipeline.synthetic.campaign.write_example_campaign`, prints
and sets the exit code (0 written, 2 usage error: a folder in use, an unknown run id; README,
Commands). :func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli.common import EXIT_OK, EXIT_USAGE, non_negative


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``example`` to the ``pipeline`` parser; returns its parser."""
    example = subparsers.add_parser(
        "example",
        help="write the bundled synthetic example campaign (with truth.json)",
        description="Write a seeded synthetic campaign with known truth into DIR: run folders with "
        "run.toml and DAQ logs in TDMS, LVM and delimited text, campaign.toml, and truth.json "
        "holding, per run, the v, h, rho, P_peak, F'_peak and runup the signals were made from.",
    )
    example.add_argument("dir", type=Path, metavar="DIR", help="folder to create (must be empty or absent)")
    example.add_argument("--seed", type=int, default=None, help="random seed (default: the bundled campaign's)")
    example.add_argument("--noise-scale", type=non_negative, default=1.0, help="sensor noise multiplier; 0 gives noise-free records")
    example.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs of the campaign")
    example.set_defaults(handler=cmd_example)
    return example


def cmd_example(args) -> int:
    """Handler of ``pipeline example`` (returns the exit code)."""
    from pipeline.synthetic.campaign import DEFAULT_SEED, write_example_campaign

    seed = DEFAULT_SEED if args.seed is None else args.seed
    try:
        truth = write_example_campaign(args.dir, seed=seed, noise_scale=args.noise_scale, runs=args.runs)
    except (FileExistsError, ValueError) as exc:  # a folder in use, an unknown run id
        print(f"pipeline example: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {len(truth['runs'])} runs and truth.json to {args.dir} (seed {seed})")
    return EXIT_OK
