"""The ``pipeline campaign`` command: a campaign from a lab's test log and back.

``campaign from-table TABLE --out CAMPAIGN`` writes one run folder per table row
(:mod:`pipeline.campaign_table_runs`); ``campaign table CAMPAIGN`` writes the campaign as a
table (:mod:`pipeline.campaign_table_out`). Column mapping and file options:
docs/campaign_table.md. Exit codes: 0 done, 1 a bad table, template or manifest (named, with
row and column; nothing written), 2 usage error (README, Commands).

:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli.common import EXIT_OK, EXIT_RUN_FAILED, Parser, existing_dir, no_subcommand


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``campaign`` (with ``from-table`` and ``table``) to the ``pipeline`` parser."""
    campaign = subparsers.add_parser(
        "campaign",
        help="a campaign from a test-log table (.csv/.xlsx), and a campaign back as a table",
        description="Make a campaign folder from a lab's test log, one table row per flume test, "
        "or write a campaign's runs as such a table (docs/campaign_table.md).",
    )
    sub = campaign.add_subparsers(dest="campaign_command", metavar="SUBCOMMAND", parser_class=Parser)
    campaign.set_defaults(handler=lambda args: no_subcommand(campaign, sys.stderr))

    from_table = sub.add_parser(
        "from-table",
        help="TABLE (.csv/.xlsx, one row per test) -> CAMPAIGN/<run_id>/run.toml and raw files",
        description="Write one run folder per row of TABLE: its run.toml is the TEMPLATE (the "
        "sensors, logs and video set-up the rows share) with the row's columns laid over it (the "
        "row wins; an empty cell keeps the template's value), and the raw files the row names "
        "(relative to the table's folder, or its 'folder' column) are hard-linked into it (copied "
        "where a link cannot be made). Columns: run_id, date, notes, inclination_deg, "
        "solid_fraction, barrier_type, slit_width_m, n_slits, fps, video, log_<name>, folder, "
        "sensors, logs, ... or dotted manifest paths (flume.width_m, sensors.P1.gain); an unknown "
        "column is refused. Every run is validated before anything is written; CAMPAIGN must be "
        "new or empty.",
        epilog="Exit codes: 0 written, 1 a bad table or template (file, row and column named; "
        "nothing written), 2 usage error.",
    )
    from_table.add_argument("table", type=Path, metavar="TABLE", help="the test log, .csv or .xlsx (first sheet)")
    from_table.add_argument("--out", dest="campaign_out", type=Path, required=True, metavar="CAMPAIGN",
                            help="campaign folder to create (absent or empty)")
    from_table.add_argument("--template", type=Path, metavar="RUN_TOML",
                            help="a run.toml giving what the table does not (`pipeline campaign "
                            "table --template` makes one from a campaign)")
    from_table.add_argument("--campaign-file", dest="campaign_files", type=Path, action="append",
                            default=[], metavar="FILE",
                            help="copy FILE (campaign.toml, calibrations.toml) to CAMPAIGN's top; "
                            "the runs are validated with it (repeatable)")
    from_table.add_argument("--files", choices=("link", "copy"), default="link",
                            help="link: hard links, copies where a link cannot be made (default); "
                            "copy: always copy")
    from_table.set_defaults(handler=cmd_campaign_from_table, command="campaign from-table")

    table = sub.add_parser(
        "table",
        help="CAMPAIGN -> a table, one row per run (CSV on stdout, or --out .csv/.xlsx)",
        description="Write the runs of CAMPAIGN (merged over campaign.toml) as a table that "
        "`pipeline campaign from-table` reads: run_id, the friendly columns, each log's and the "
        "video's file (relative to the table's folder; to the current folder on stdout), and a "
        "dotted column for every other field that differs between runs.",
        epilog="Exit codes: 0 written, 1 a run.toml is invalid, 2 usage error.",
    )
    table.add_argument("campaign", type=existing_dir, metavar="CAMPAIGN", help="campaign folder (read-only)")
    table.add_argument("--out", dest="table_out", type=Path, metavar="TABLE",
                       help="write TABLE.csv or TABLE.xlsx (default: CSV on stdout)")
    table.add_argument("--template", dest="template_out", type=Path, metavar="RUN_TOML",
                       help="also write a template for from-table: the first run's merged manifest "
                       "without run_id, date and notes")
    table.set_defaults(handler=cmd_campaign_table, command="campaign table")
    return campaign


def cmd_campaign_from_table(args) -> int:
    """Handler of ``pipeline campaign from-table`` (returns the exit code)."""
    from pipeline.campaign_table_runs import campaign_from_table
    from pipeline.errors import InputError

    try:
        plans = campaign_from_table(args.table, args.campaign_out, template=args.template,
                                    files=args.files, campaign_files=args.campaign_files)
    except InputError as exc:
        print(f"pipeline campaign from-table: {exc} (nothing written)", file=sys.stderr)
        return EXIT_RUN_FAILED
    how = "linked" if args.files == "link" else "copied"
    count = sum(len(p.files) for p in plans)
    print(f"wrote {len(plans)} runs to {args.campaign_out} ({count} raw files {how})")
    return EXIT_OK


def cmd_campaign_table(args) -> int:
    """Handler of ``pipeline campaign table`` (returns the exit code)."""
    from pipeline.campaign_table_out import campaign_table, table_csv, template_text, write_table
    from pipeline.errors import InputError, UsageError

    out = args.table_out
    if out is not None and out.suffix.lower() not in (".csv", ".xlsx"):
        raise UsageError(f"{out}: a table is written as .csv or .xlsx")
    for path in (out, args.template_out):  # a campaign is only ever read
        if path is not None and path.resolve().is_relative_to(args.campaign.resolve()):
            raise UsageError(f"{path}: write it outside the campaign folder (it is only ever read)")
    try:
        table = campaign_table(args.campaign, out.parent if out is not None else Path.cwd())
    except InputError as exc:
        print(f"pipeline campaign table: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    if args.template_out is not None:
        try:
            args.template_out.write_text(template_text(table, args.campaign), encoding="utf-8")
        except OSError as exc:
            raise UsageError(f"{args.template_out}: cannot be written ({exc.strerror or exc})") from None
    for note in table.not_carried[:20]:  # the table is still written: the rest is the lab's
        print(f"note: {note}", file=sys.stderr)
    if len(table.not_carried) > 20:
        print(f"note: and {len(table.not_carried) - 20} more fields", file=sys.stderr)
    if out is None:
        sys.stdout.write(table_csv(table))
    else:
        write_table(table, out)
        print(f"wrote {len(table.rows)} runs, {len(table.headers)} columns to {out}")
    return EXIT_OK
