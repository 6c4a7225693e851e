"""The ``pipeline report`` command: OUT -> ``OUT/report/index.html`` and ``OUT/report/report.pdf``.

Thin: parses arguments, calls :func:`pipeline.report.build_report`, prints and sets the exit
code (0 report written and no run failed, 1 report written but some run failed or nothing to
report, 2 usage error; README, Commands). :func:`register` adds the command to the
``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli.common import EXIT_OK, EXIT_RUN_FAILED, existing_dir, non_negative


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``report`` to the ``pipeline`` parser (the subparsers of
    :func:`pipeline.cli.build_parser`); returns its parser."""
    report = subparsers.add_parser(
        "report",
        help="-> OUT/report/index.html and OUT/report/report.pdf",
        description="Build the campaign report from OUT (run files, results.csv, the Fig. 3 tables, "
        "comparison.csv): one self-contained HTML page (figures embedded, readable offline) and a PDF "
        "with the same content. Sections: campaign summary (results table, alpha1/alpha2 against "
        "b/Dmax, runup against Froude number with eq. 5, predicted against measured runup, flags), "
        "per run (sensor records, F'(t), pressure profile, video tracks, key frames), numerics "
        "(solver residuals, DEM work-precision) and provenance. Missing inputs are shown as missing; "
        "failed runs are listed. Only OUT/report is written.",
        epilog="Exit codes: 0 report written, no run failed; 1 report written but some run failed "
        "(or nothing to report); 2 usage error.",
    )
    report.add_argument("out", type=existing_dir, metavar="OUT", help="output folder of ingest/reduce")
    report.add_argument("--campaign", type=existing_dir, metavar="CAMPAIGN", default=None,
                        help="campaign folder (read-only): lists runs whose ingest failed and reads "
                        "their videos for key frames (default: the folder the run files were "
                        "ingested from, when it still exists)")
    report.add_argument("--alpha-u", type=non_negative, default=None, metavar="VALUE",
                        help="alpha_u of eq. 5 for the model curves (default: the fit in comparison.csv, "
                        "else 0.5, stated in the report)")
    report.add_argument("--paper", choices=("a4", "letter"), default="a4",
                        help="paper size of the PDF (default a4)")
    report.add_argument("--force", action="store_true",
                        help="rebuild even when nothing changed since the last report, and redraw every "
                        "figure (default: figures whose inputs did not change come from OUT/report/figures)")
    report.set_defaults(handler=cmd_report)
    return report


def cmd_report(args) -> int:
    """Handler of ``pipeline report`` (returns the exit code)."""
    from pipeline.errors import isolated
    from pipeline.store import check_writable, remove_stale_temporaries

    out = Path(args.out)
    if not (out / "runs").is_dir() and not (out / "results.csv").is_file():
        print(f"pipeline report: nothing to report in {out}: no runs/ folder and no results.csv "
              "(run `pipeline ingest` and `pipeline reduce` first)", file=sys.stderr)
        return EXIT_RUN_FAILED
    check_writable(out, ("report",))  # before the report's imports: a usage error says so at once
    remove_stale_temporaries(out / "report")  # of a killed earlier build
    from pipeline.report import build_report

    result, error = isolated(lambda: build_report(
        out, campaign_dir=args.campaign, alpha_u=args.alpha_u, paper=args.paper, force=args.force,
        progress=lambda title: print(f"report: {title}", file=sys.stderr, flush=True)),
        stage="report", run_id="-", out_dir=out)
    if error:
        print(f"pipeline report: report build failed ({error}); the earlier report, if any, is kept",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    if result.unchanged:
        print(f"unchanged: {result.html_path} and {result.pdf_path} were built from these inputs "
              "(pass --force to rebuild)")
    else:
        print(f"wrote {result.html_path} ({result.html_bytes / 1e6:.2f} MB) and {result.pdf_path} "
              f"({result.pdf_pages} pages) in {sum(result.seconds.values()):.1f} s; figures: "
              f"{result.figures_drawn} drawn, {result.figures_cached} from the cache")
    for item in result.missing:
        print(f"  missing: {item}")
    if result.failed_runs:
        print(f"  {len(result.failed_runs)} failed or incomplete runs shown: {', '.join(result.failed_runs)}",
              file=sys.stderr)
        return EXIT_RUN_FAILED
    return EXIT_OK
