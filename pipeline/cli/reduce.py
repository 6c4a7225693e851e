"""The ``pipeline reduce`` command: run files -> ``/reduced``, ``OUT/results.csv`` (+ parquet) and
the Fig. 3 campaign tables. Thin: parses arguments, calls :mod:`pipeline.reduce.stage`, prints
and sets the exit code (0 all good, 1 some run failed, 2 usage error; README, Commands).

:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse

from pipeline.cli.common import EXIT_RUN_FAILED, existing_dir, run_files_or_say, summary


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``reduce`` to the ``pipeline`` parser (the subparsers of
    :func:`pipeline.cli.build_parser`); returns its parser."""
    reduce = subparsers.add_parser(
        "reduce",
        help="run files -> /reduced in each .h5, OUT/results.csv",
        description="Reduce every run file in OUT/runs (written by `pipeline ingest`): filter the "
        "barrier sensors, find the arrival and the frontal peak P_peak of the lowest sensor, "
        "integrate the pressure profile over the barrier height to F'(t) and F'_peak, the static "
        "load and the pore-pressure ratio; take v, h and runup from the video (or the run.toml "
        "[reduce] overrides) and compute rho, Fr, alpha1 = P_peak/(rho v^2), alpha2 = "
        "F'_peak/(rho v^2 h) and runup/h with standard uncertainties (linear propagation) and "
        "flags. Writes /reduced into each run file, OUT/results.csv (and results.parquet), and "
        "the tables behind the reference paper's Fig. 3: OUT/fig3_alpha_vs_b_dmax.csv and "
        "OUT/alpha2_bands.csv. Runs whose inputs and options did not change are skipped; a run "
        "that fails is reported and keeps its earlier /reduced.",
        epilog="Exit codes: 0 all good, 1 some run failed, 2 usage error.",
    )
    reduce.add_argument("out", type=existing_dir, metavar="OUT", help="output folder of `pipeline ingest`")
    reduce.add_argument("--runs", nargs="+", metavar="RUN_ID", help="only these runs (the tables still list all)")
    reduce.add_argument("--force", action="store_true", help="redo runs even if their inputs are unchanged")
    reduce.set_defaults(handler=cmd_reduce)
    return reduce


def cmd_reduce(args) -> int:
    """Handler of ``pipeline reduce`` (returns the exit code)."""
    from pipeline.progress import Progress
    from pipeline.reduce.stage import reduce_campaign

    paths = run_files_or_say("reduce", args.out)
    if not paths:
        return EXIT_RUN_FAILED
    total = len(args.runs) if args.runs else len(paths)
    progress = Progress("reduce", total)

    def report(outcome):
        text = f"{outcome.run_id}: {outcome.status}" + (f" ({outcome.message})" if outcome.message else "")
        progress.line(text + f" [{outcome.seconds:.2f} s]")

    try:
        result = reduce_campaign(args.out, only=args.runs, force=args.force, report=report)
    finally:
        progress.close()
    code = summary("reduce", result.outcomes)
    if result.table is not None:
        for path, written in result.written.items():
            print(f"  {path}: {'written' if written else 'unchanged'}")
        for line in result.view_lines:
            print(f"  {line}")
    return code
