"""The ``pipeline`` command. Thin: parses arguments, calls library code, sets the exit code.

Exit codes (README, Commands): 0 all good, 1 some run failed, 2 usage error; 130 after Ctrl-C.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline import __version__
from pipeline.cli.common import (  # noqa: F401  (EXIT_* re-exported for callers)
    EXIT_INTERRUPTED,
    EXIT_OK,
    EXIT_RUN_FAILED,
    EXIT_USAGE,
    Parser,
    existing_dir,
    non_negative,
    run_handler,
    summary,
)


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="pipeline",
        description="Debris-flow flume tests to trustworthy numbers. Each command reads a campaign "
        "folder (read-only) or an output folder OUT and writes only inside OUT.",
        epilog="Exit codes: 0 all good, 1 some run failed, 2 usage error, 3 OUT is locked by another "
        "`pipeline run` (try again later), 130 interrupted by Ctrl-C (outputs intact; rerun to continue).",
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=Parser)

    example = sub.add_parser(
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
    example.set_defaults(handler=_cmd_example)

    ingest = sub.add_parser(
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
    ingest.set_defaults(handler=_cmd_ingest)

    video = sub.add_parser(
        "video",
        help="analyse one run's video and print its measurements (optionally with overlay frames)",
        description="Analyse the [video] of one run folder as ingest does (sensor logs are read for the "
        "trigger that synchronises the clocks) and print the frontal velocity, approach depth, depth "
        "behind the shock and runup. Nothing is written unless --debug-frames is given; then overlay "
        "frames (detected material tinted, bed, front, depth station and barrier face drawn) are "
        "written there for a person to check.",
    )
    video.add_argument("run_dir", type=existing_dir, metavar="RUN_DIR", help="a run folder of a campaign")
    video.add_argument("--debug-frames", type=Path, metavar="DIR", help="write overlay frames here (not inside the campaign)")
    video.add_argument("--every", type=int, default=10, metavar="N", help="overlay every N-th frame (default 10)")
    video.set_defaults(handler=_cmd_video)

    from pipeline.cli import (  # commands with their own modules
        campaign,
        check,
        dem,
        model,
        reduce,
        report,
        run,
    )

    check.register(sub)
    reduce.register(sub)
    model.register(sub)
    dem.register(sub)
    report.register(sub)
    run.register(sub)
    campaign.register(sub)
    return parser


def _cmd_example(args) -> int:
    from pipeline.synthetic.campaign import DEFAULT_SEED, write_example_campaign

    seed = DEFAULT_SEED if args.seed is None else args.seed
    try:
        truth = write_example_campaign(args.dir, seed=seed, noise_scale=args.noise_scale, runs=args.runs)
    except (FileExistsError, ValueError) as exc:  # a folder in use, an unknown run id
        print(f"pipeline example: {exc}", file=sys.stderr)
        return EXIT_USAGE
    print(f"wrote {len(truth['runs'])} runs and truth.json to {args.dir} (seed {seed})")
    return EXIT_OK


def _cmd_ingest(args) -> int:
    from pipeline.ingest.campaign import campaign_runs, ingest_campaign
    from pipeline.progress import Progress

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


def _cmd_video(args) -> int:
    from pipeline.errors import InputError
    from pipeline.ingest.campaign import read_and_calibrate
    from pipeline.manifest import load_run_manifest
    from pipeline.video.analysis import analyse_run_video

    run_dir = args.run_dir.resolve()
    if args.debug_frames is not None and args.debug_frames.resolve().is_relative_to(run_dir.parent):
        print("pipeline video: --debug-frames must lie outside the campaign (raw data are never written)", file=sys.stderr)
        return EXIT_USAGE
    try:
        manifest = load_run_manifest(run_dir, run_dir.parent)
        if "video" not in manifest.data:
            print(f"{manifest.display_path}: no [video] table", file=sys.stderr)
            return EXIT_RUN_FAILED
        _, channels, _, _ = read_and_calibrate(manifest)
        result = analyse_run_video(manifest, channels, debug_dir=args.debug_frames, debug_every=args.every)
    except InputError as exc:
        print(f"pipeline video: {exc}", file=sys.stderr)
        return EXIT_RUN_FAILED
    m = result.measurements
    print(f"{manifest.run_id}: {result.info['frames']} frames, cell {1e3 * result.info['cell_m']:.2f} mm, clock: {result.clock.rule}")
    for label, value, u, unit in (
        ("frontal velocity v", m.velocity_m_s, m.velocity_u, "m/s"),
        ("approach depth h", m.depth_m, m.depth_u, "m"),
        ("depth behind the shock h1", m.shock_depth_m, m.shock_depth_u, "m"),
        ("runup at the face", m.runup_m, m.runup_u, "m"),
    ):
        print(f"  {label:28s} {value:.4f} +- {u:.4f} {unit}")
    if result.flags:
        print(f"  flags: {', '.join(result.flags)}")
    if args.debug_frames is not None:
        print(f"  overlays in {args.debug_frames}")
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    try:
        return _main(sys.argv[1:] if argv is None else list(argv))
    except KeyboardInterrupt:  # before a command began (imports, parsing): nothing was written
        from pipeline.errors import INTERRUPTED

        print(f"pipeline: {INTERRUPTED}", file=sys.stderr)
        return EXIT_INTERRUPTED


def _main(argv: list[str]) -> int:
    if argv[:1] == ["dem"] and argv[1:2]:  # `dem OUT` has a positional: studies dispatch first
        from pipeline.cli import dem_studies

        if argv[1] in dem_studies.STUDY_COMMANDS:
            return run_handler(argparse.Namespace(command="dem " + argv[1]),
                               lambda _args: dem_studies.main(argv[1:]))
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return EXIT_USAGE
    return run_handler(args, args.handler)

