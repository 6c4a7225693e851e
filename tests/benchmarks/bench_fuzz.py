"""The long fuzz run: mutated seed files through every reader and frame source.

    python tests/benchmarks/bench_fuzz.py [--cases 100000] [--seed 1] [--workers 2]
                                          [--minutes M] [--save DIR] [--external DIR]
                                          [--calibrate]

Seeds are the example campaign's logs and video (written into a temporary folder) and the real
files of ``../shared/data/external`` (or ``--external``, or ``$FLUME_EXTERNAL_DATA``; skipped
with a note when absent). Each case runs in a worker process under the harness's time and
memory limits (tests/fuzz/harness.py). Printed: the seeds, the outcome counts per format, the
cases per second, and one line per failure class (outcome, exception and pipeline frame, the
seed and mutation that found it); ``--save DIR`` writes each class's input there to reproduce
it. The exit code is 1 when any case failed (invalid, crash, hang or memory). With
``--calibrate`` each log seed also feeds a ``<format>+calibrate`` target: the read log
calibrated and aligned as ingest does (every channel a pressure sensor, the last the trigger).
"""
from __future__ import annotations

import argparse
import os
import resource
import sys
import tempfile
import time
from collections import Counter
from dataclasses import replace
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: the fuzz package
os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")  # the seeds' own reads: no codec notes

from fuzz import harness  # noqa: E402
from fuzz.seeds import all_seeds  # noqa: E402


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", type=int, default=100_000)
    parser.add_argument("--seed", type=int, default=1, help="seed of the case draw")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--minutes", type=float,
                        help="start no case after this long (the counts are then of the cases run)")
    parser.add_argument("--save", type=Path, help="write each failure class's input here")
    parser.add_argument("--external", type=Path, help="the real test data folder")
    parser.add_argument("--calibrate", action="store_true",
                        help="also fuzz calibration: each log target's reads calibrated and "
                             "aligned as ingest does (targets <format>+calibrate)")
    args = parser.parse_args()

    external = args.external or Path(os.environ.get(
        "FLUME_EXTERNAL_DATA", Path(__file__).resolve().parents[3] / "shared" / "data" /
        "external"))
    with tempfile.TemporaryDirectory(prefix="bench-fuzz-") as tmp:
        if not external.is_dir():
            print(f"note: no real files at {external}; example seeds only")
        seeds = all_seeds(Path(tmp) / "campaign", external if external.is_dir() else None)
    if args.calibrate:
        seeds += [replace(s, target=f"{s.target}+calibrate") for s in seeds
                  if s.target in ("tdms", "lvm", "delimited")]
    by_target = Counter(s.target for s in seeds)
    print(f"seeds: {len(seeds)} ({', '.join(f'{t} {n}' for t, n in sorted(by_target.items()))})",
          flush=True)
    cases = harness.make_cases(seeds, args.cases, args.seed)
    began = time.monotonic()

    def progress(done: int, report: harness.Report) -> None:
        if done % 10_000 == 0:
            rate = done / (time.monotonic() - began)
            print(f"  {done} cases, {report.failed()} failed, {rate:.0f} cases/s", flush=True)

    report = harness.run(seeds, cases, workers=args.workers, progress=progress,
                         max_seconds=None if args.minutes is None else 60 * args.minutes)
    cpu = resource.getrusage(resource.RUSAGE_CHILDREN)
    print(f"\n{report.n_cases} of {args.cases} cases (seed {args.seed}, {args.workers} workers) "
          f"in {report.seconds:.0f} s ({report.n_cases / report.seconds:.0f} cases/s; workers' "
          f"CPU {cpu.ru_utime + cpu.ru_stime:.0f} s)")
    print(report.table())
    print(f"\nfailure classes: {len(report.failures)}")
    for key, failure in report.failures.items():
        print(f"  {key}\n    from {failure.seed} by {failure.mutator} (rng {failure.rng_seed}):"
              f" {failure.message[:160]}")
    if args.save and report.failures:
        paths = harness.save_failures(report, args.save)
        print(f"inputs of the failure classes written to {args.save} ({len(paths)})")
    return 1 if report.failed() else 0


if __name__ == "__main__":
    sys.exit(main())
