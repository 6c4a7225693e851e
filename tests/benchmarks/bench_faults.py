"""kill -9 at random points of every stage, many trials: how often each rerun came out complete
and identical to an uninterrupted run (a script that prints figures; the default tests run a few
trials of the same procedure, tests/test_faults.py).

    python tests/benchmarks/bench_faults.py [--trials 10] [--seed 1] [--stages ingest reduce report run]

For each stage a kill point is drawn uniformly over the stage command's measured duration; the
command is killed with SIGKILL there and run again (ingest and run from an empty OUT, reduce
``--force`` and report over a copy of a complete OUT), and OUT is compared with the uninterrupted
run's: run files open with the same fingerprints, channel data and reduced values, the same
results.csv, a complete report, no temporaries. Printed per stage: trials, kills that landed
(the others fell after the command ended), kills that left temporaries behind, and reruns with
any difference (listed).
"""
from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # tests/: faults, factory

from faults import STAGES, command, kill_trial, stage_windows, timed, write_fault_campaign  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--trials", type=int, default=10, help="kills per stage (default 10)")
    parser.add_argument("--seed", type=int, default=1, help="seed of the kill points")
    parser.add_argument("--stages", nargs="+", choices=STAGES, default=list(STAGES))
    parser.add_argument("--text-runs", type=int, default=2, help="delimited-text runs beside the video run")
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    with tempfile.TemporaryDirectory() as tmp:
        campaign, reference = Path(tmp) / "campaign", Path(tmp) / "reference"
        runs = write_fault_campaign(campaign, text_runs=args.text_runs)
        done, wall_s = timed(command("run", campaign, reference))
        if done.returncode != 0:
            sys.exit(f"the uninterrupted run failed:\n{done.stderr}")
        windows = stage_windows(reference, wall_s)
        print(f"campaign: {len(runs)} runs ({', '.join(runs)}); uninterrupted `pipeline run` {wall_s:.1f} s")
        print("kill window per stage (s): " + ", ".join(f"{s} {windows[s]:.1f}" for s in args.stages))
        print(f"{'stage':8s} {'trials':>6s} {'killed':>6s} {'temps left':>10s} {'rerun differs':>13s}")
        bad = []
        for stage in args.stages:
            trials = []
            for i in range(args.trials):
                delay = float(rng.uniform(0.0, windows[stage]))
                trials.append(kill_trial(stage, campaign, reference, Path(tmp) / f"{stage}-{i}", delay))
            differs = [t for t in trials if t["problems"]]
            bad += differs
            print(f"{stage:8s} {len(trials):6d} {sum(t['killed'] for t in trials):6d} "
                  f"{sum(t['temporaries_at_kill'] > 0 for t in trials):10d} {len(differs):13d}", flush=True)
        for trial in bad:
            print(f"  {trial['stage']} killed after {trial['delay_s']:.2f} s: {'; '.join(trial['problems'])}")
    sys.exit(1 if bad else 0)


if __name__ == "__main__":
    main()
