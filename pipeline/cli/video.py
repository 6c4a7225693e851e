"""The ``pipeline video`` command: one run's video analysed and its measurements printed.

Thin: parses arguments, calls :func:`pipeline.video.analysis.analyse_run_video`, prints and sets
the exit code (0 analysed, 1 no [video] table or the analysis failed, 2 usage error; README,
Commands). Nothing is written unless ``--debug-frames`` asks for overlay frames.
:func:`register` adds the command to the ``pipeline`` parser.
"""
from __future__ import annotations

import argparse
import sys
from pathlib import Path

from pipeline.cli.common import EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE, existing_dir


def register(subparsers) -> argparse.ArgumentParser:
    """Add ``video`` to the ``pipeline`` parser; returns its parser."""
    video = subparsers.add_parser(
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
    video.set_defaults(handler=cmd_video)
    return video


def cmd_video(args) -> int:
    """Handler of ``pipeline video`` (returns the exit code)."""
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
