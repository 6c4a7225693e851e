"""Accuracy and speed of ``pipeline reduce`` on the example campaign (a script that prints figures;
README, Benchmarks: speed is measured in benchmarks, not in timed tests).

    python tests/benchmarks/bench_reduce.py [--seeds 1 2 3] [--noise-scale 1] [--video] [--overrides]

For every run: the relative error against truth.json of P_peak, F'_peak, the static load,
alpha1, alpha2, Fr and the runup ratio, and the error in standard uncertainties (z); then the
share of runs within 5 % and within 2.5 u per quantity, and the reduce time per run.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline import cli
from pipeline.synthetic.campaign import DEFAULT_SEED, write_example_campaign

QUANTITIES = ("p_peak_pa", "f_peak_n_per_m", "static_f_n_per_m", "velocity_m_s", "depth_m", "alpha1", "alpha2",
              "froude", "runup_ratio")


def _reduce(out: Path) -> float:
    args = cli.build_parser().parse_args(["reduce", str(out), "--force"])
    start = time.perf_counter()
    args.handler(args)
    return time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[DEFAULT_SEED])
    parser.add_argument("--noise-scale", type=float, default=1.0)
    parser.add_argument("--video", action="store_true", help="write and analyse the videos (slow)")
    parser.add_argument("--overrides", action="store_true", help="give the true v and h as [reduce] overrides")
    parser.add_argument("--runs", nargs="+", default=None)
    args = parser.parse_args()
    rows = []
    seconds, n_runs = 0.0, 0
    with tempfile.TemporaryDirectory() as tmp:
        for seed in args.seeds:
            campaign, out = Path(tmp) / f"c{seed}", Path(tmp) / f"o{seed}"
            truth = write_example_campaign(campaign, seed=seed, noise_scale=args.noise_scale, runs=args.runs,
                                           video=args.video)
            if args.overrides:
                for run_id, t in truth["runs"].items():
                    path = campaign / run_id / "run.toml"
                    path.write_text(path.read_text() + f"\n[reduce]\nvelocity_m_s = {t['velocity_m_s']!r}\n"
                                    f"depth_m = {t['depth_m']!r}\n")
            cli.main(["ingest", str(campaign), "--out", str(out)])
            seconds += _reduce(out)
            n_runs += len(truth["runs"])
            table = pd.read_csv(out / "results.csv").set_index("run_id")
            for run_id, t in truth["runs"].items():
                row = {"seed": seed, "run_id": run_id}
                for name in QUANTITIES:
                    value, u = table.loc[run_id, name], table.loc[run_id].get(f"{name}_u", np.nan)
                    row[f"{name}_err_%"] = 100 * (value - t[name]) / t[name]
                    row[f"{name}_z"] = (value - t[name]) / u if u and u > 0 else np.nan
                rows.append(row)
    frame = pd.DataFrame(rows)
    pd.set_option("display.width", 250)
    pd.set_option("display.max_columns", 40)
    print(frame.round(3).to_string(index=False))
    print("\nshare of runs within 5 % | within 2.5 u | max |error| %")
    for name in QUANTITIES:
        err, z = frame[f"{name}_err_%"].abs(), frame[f"{name}_z"].abs()
        print(f"  {name:18s} {np.mean(err <= 5):6.2f}  {np.mean(z.fillna(0) <= 2.5):6.2f}  {err.max():7.3f}")
    print(f"\nreduce: {seconds / max(n_runs, 1) * 1e3:.1f} ms per run ({n_runs} runs)")
    print(json.dumps({"seeds": args.seeds, "noise_scale": args.noise_scale, "video": args.video,
                      "overrides": args.overrides}))


if __name__ == "__main__":
    main()
