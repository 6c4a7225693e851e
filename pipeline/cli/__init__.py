"""The ``pipeline`` command. Thin: parses arguments, calls library code, sets the exit code.

One module per command (``example``, ``campaign``, ``check``, ``ingest``, ``video``, ``reduce``,
``model``, ``dem``, ``report``, ``run``), each with ``register(subparsers)`` adding its parser and
a handler ``cmd_<command>`` (``cmd_<command>_<subcommand>`` under a command with subcommands)
that returns the exit code; :mod:`pipeline.cli.common` holds what they share. :func:`main` runs
a command line through :func:`pipeline.cli.common.run_handler`.

Exit codes (README, Commands): 0 all good, 1 some run failed, 2 usage error, 3 OUT is locked by
another ``pipeline run``; 130 after Ctrl-C.
"""
from __future__ import annotations

import argparse
import sys

from pipeline import __version__
from pipeline.cli.common import (  # noqa: F401  (EXIT_* re-exported for callers)
    EXIT_INTERRUPTED,
    EXIT_LOCKED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_USAGE,
    Parser,
    run_handler,
)


def build_parser() -> argparse.ArgumentParser:
    """The ``pipeline`` parser with every command (each module's ``register``)."""
    from pipeline.cli import (
        campaign,
        check,
        dem,
        example,
        ingest,
        model,
        reduce,
        report,
        run,
        video,
    )

    parser = Parser(
        prog="pipeline",
        description="Debris-flow flume tests to trustworthy numbers. Each command reads a campaign "
        "folder (read-only) or an output folder OUT and writes only inside OUT.",
        epilog="Exit codes: 0 all good, 1 some run failed, 2 usage error, 3 OUT is locked by another "
        "`pipeline run` (try again later), 130 interrupted by Ctrl-C (outputs intact; rerun to continue).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)
    for command in (example, ingest, video, check, reduce, model, dem, report, run, campaign):
        command.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the ``pipeline`` command line ``argv`` (default ``sys.argv[1:]``); returns the exit code."""
    try:
        return _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:  # before a command began (imports, parsing): nothing was written
        from pipeline.errors import INTERRUPTED

        print(f"pipeline: {INTERRUPTED}", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv: list[str]) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return run_handler(args, args.handler)
