"""Time of ``pipeline check`` per run against ``pipeline ingest`` of the same runs (a script
that prints figures; README, Benchmarks: speed is measured in benchmarks, not in timed tests).

    python tests/benchmarks/bench_check.py [--runs 100] [--no-ingest] [--workdir DIR]

Campaigns: the example (12 runs, every log format, videos and frame folders) and one of
``--runs`` runs made from it: each run folder copied under a new run id, its files hard-linked
(the same bytes, no disk used). Per campaign: the check's time per run (median and largest)
and in all, and, as the same-run baseline, ingest's time per run into a fresh OUT and the ratio
check/ingest (this machine is shared: compare ratios, not absolute times). Last, the wall time
of ``pipeline check`` on the example in a fresh process (imports included, median of 3).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from pipeline.check import check_campaign
from pipeline.cli.common import quiet_third_parties
from pipeline.ingest.campaign import ingest_campaign
from pipeline.synthetic.campaign import write_example_campaign


def make_campaign(example: Path, target: Path, n: int) -> None:
    """``n`` runs cycled from the example's, each under a new run id, files hard-linked."""
    templates = sorted(p for p in example.iterdir() if p.is_dir())
    target.mkdir()
    os.link(example / "campaign.toml", target / "campaign.toml")
    for k in range(n):
        source = templates[k % len(templates)]
        run_id = f"{source.name}-r{k:03d}"
        for path in sorted(source.rglob("*")):
            dest = target / run_id / path.relative_to(source)
            if path.is_dir():
                dest.mkdir(parents=True)
            elif path.name == "run.toml":
                dest.parent.mkdir(parents=True, exist_ok=True)
                text = path.read_text(encoding="utf-8")
                text = text.replace(f'run_id = "{source.name}"', f'run_id = "{run_id}"', 1)
                dest.write_text(text, encoding="utf-8")
            else:
                dest.parent.mkdir(parents=True, exist_ok=True)
                os.link(path, dest)


def measure(label: str, campaign: Path, out: Path | None) -> None:
    start = time.perf_counter()
    results = check_campaign(campaign)
    total = time.perf_counter() - start
    bad = [r.run_id for r in results if not r.ok]
    if bad:
        raise SystemExit(f"check found problems in {bad[:5]}")
    per_run = [r.seconds for r in results]
    n = len(results)
    print(f"{label}: {n} runs")
    print(f"  check:  {total:7.2f} s in all, per run median "
          f"{1e3 * statistics.median(per_run):6.1f} ms, largest {1e3 * max(per_run):6.1f} ms")
    if out is None:
        return
    start = time.perf_counter()
    outcomes = ingest_campaign(campaign, out)
    ingest_total = time.perf_counter() - start
    failed = [o.run_id for o in outcomes if o.failed]
    if failed:
        raise SystemExit(f"ingest failed on {failed[:5]}")
    ingest_per_run = [o.seconds for o in outcomes]
    print(f"  ingest: {ingest_total:7.2f} s in all, per run median "
          f"{1e3 * statistics.median(ingest_per_run):6.1f} ms, "
          f"largest {1e3 * max(ingest_per_run):6.1f} ms")
    print(f"  check/ingest: {total / ingest_total:.3f} in all, "
          f"{statistics.median(per_run) / statistics.median(ingest_per_run):.3f} per run (medians)")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=100,
                        help="runs of the larger campaign (default 100)")
    parser.add_argument("--no-ingest", action="store_true",
                        help="time the check only (no baseline)")
    parser.add_argument("--workdir", type=Path, default=None,
                        help="folder for the campaigns (default: a temporary one)")
    args = parser.parse_args()
    quiet_third_parties()  # as the command runs: OpenCV's notes off the terminal
    with tempfile.TemporaryDirectory(dir=args.workdir) as tmp:
        tmp = Path(tmp)
        example = tmp / "example"
        start = time.perf_counter()
        write_example_campaign(example)
        print(f"(example campaign written in {time.perf_counter() - start:.1f} s)")
        measure("example campaign", example, None if args.no_ingest else tmp / "out-example")
        large = tmp / "large"
        make_campaign(example, large, args.runs)
        measure(f"campaign of {args.runs} runs (example runs hard-linked)", large,
                None if args.no_ingest else tmp / "out-large")
        walls = []
        for _ in range(3):
            start = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "pipeline.cli", "check", str(example)],
                                  capture_output=True, text=True)
            walls.append(time.perf_counter() - start)
            if done.returncode != 0:
                raise SystemExit(f"pipeline check exited {done.returncode}: "
                                 f"{done.stdout}{done.stderr}")
        print(f"pipeline check on the example in a fresh process: {statistics.median(walls):.2f} s "
              "(median of 3; imports included)")


if __name__ == "__main__":
    main()
