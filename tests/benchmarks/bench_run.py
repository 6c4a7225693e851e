"""Wall time of ``pipeline run`` on the example campaign, cold and warm (a script that prints figures;
README, Benchmarks: speed is measured in benchmarks, not in timed tests).

    python tests/benchmarks/bench_run.py [--runs RUN_ID ...] [--no-video] [--repeat 3]

Cold: a new OUT (every stage does every run, the report is built). Warm: the same command again
on unchanged inputs (nothing is redone; the report is up to date). Both are timed as the
scheduled job runs them: a fresh process, so the figures include the start-up and imports.
"""
from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.synthetic.campaign import write_example_campaign


def _timed(cmd: list[str]) -> tuple[float, subprocess.CompletedProcess]:
    start = time.perf_counter()
    done = subprocess.run(cmd, capture_output=True, text=True)
    return time.perf_counter() - start, done


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", nargs="+", default=None, help="runs of the example campaign (default: all)")
    parser.add_argument("--no-video", action="store_true", help="campaign without videos")
    parser.add_argument("--repeat", type=int, default=3, help="warm runs to time (median shown)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        campaign, out = Path(tmp) / "campaign", Path(tmp) / "out"
        truth = write_example_campaign(campaign, runs=args.runs, video=not args.no_video)
        cmd = [sys.executable, "-m", "pipeline.cli", "run", str(campaign), "--out", str(out)]
        cold, done = _timed(cmd)
        if done.returncode != 0:
            print(done.stdout, done.stderr, sep="\n")
            raise SystemExit(f"pipeline run exited {done.returncode}")
        warm = []
        for _ in range(args.repeat):
            seconds, done = _timed(cmd)
            assert "nothing to do" in done.stdout, done.stdout
            warm.append(seconds)
        start_up, _ = _timed([sys.executable, "-c", "import pipeline.cli, pipeline.scheduled.run_all"])
    n = len(truth["runs"])
    print(f"pipeline run on the example campaign: {n} runs{'' if args.no_video else ' with video'}")
    print(f"  cold (new OUT, all stages + report): {cold:6.2f} s  ({cold / n:.2f} s per run)")
    print(f"  warm (unchanged inputs, no work):    {statistics.median(warm):6.2f} s  (median of {len(warm)})")
    print(f"  of which process start + imports:    {start_up:6.2f} s  (python + imports, no work)")


if __name__ == "__main__":
    main()
