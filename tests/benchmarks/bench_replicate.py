"""DEM replicates of a campaign against its experiment: the approach flow's match, the impact
prediction with verdicts, and the cost.

    python tests/benchmarks/bench_replicate.py [--campaign example|generated] [--out DIR]
        [--runs ID ...] [--width 0.05] [--replicas 3] [--workers N] [--seed S] [--dem KEY=VALUE ...]
    python tests/benchmarks/bench_replicate.py --cost [--run I20-C04-chk] [--width W]

* ``--campaign example`` (default): the bundled example campaign (``pipeline example``);
  ``generated``: :func:`tests.replicate.generated.write_generated_campaign`, runs with other
  slopes, widths, slit counts and solid fractions, fed from their ``[reduce]`` v and h.
  The campaign is ingested and reduced, then ``pipeline dem`` runs with a ``[dem]`` table of
  ``width_m`` (a periodic slice, whole slit periods; 0: the flume width), ``replicas`` and any
  ``--dem`` settings, on ``--workers`` Dask workers (default serial).
* Printed per run (``RUN`` lines): measured v, h, rho against the DEM's (the worst replica's
  deviation; pass/fail of 5 % / 10 %), then per predicted quantity the experiment ± u, the DEM
  mean ± spread and the verdict; particles and wall time of all replicas. ``SUMMARY`` lines:
  runs matched, verdict counts per quantity, total wall time.
* ``--cost``: one replicate of one run (``--run``), once on one core in this process and once as
  two replicas on two Dask workers: wall time, particles, steps, simulated time and the
  particle-steps per second; what the time is spent on (tile settling vs flow).
"""
from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
import time
from pathlib import Path

import pandas as pd

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "replicate"))  # the generated campaign (not tests/: it has a dem/ of its own)

QUANTITIES = ("p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "runup_m", "static_f_n_per_m")


def dem_table(width: float, replicas: int, extra: list[str]) -> str:
    lines = ["", "[dem]"]
    if width > 0:
        lines.append(f"width_m = {width}")
    lines.append(f"replicas = {replicas}")
    lines += extra
    return "\n".join(lines) + "\n"


def prepare(kind: str, root: Path, table: str, seed: int | None) -> tuple[Path, Path]:
    from pipeline.cli import main

    camp, out = root / "campaign", root / "out"
    if camp.exists():
        shutil.rmtree(camp)
    if kind == "example":
        from pipeline.synthetic.campaign import write_example_campaign

        write_example_campaign(camp)
    else:
        from generated import write_generated_campaign

        write_generated_campaign(camp, seed=seed if seed is not None else 11)
    with open(camp / "campaign.toml", "a") as f:
        f.write(table)
    assert main(["ingest", str(camp), "--out", str(out)]) == 0
    assert main(["reduce", str(out)]) in (0, 1)
    return camp, out


def report(out: Path, wall: float, runs: list[str] | None = None) -> None:
    comparison = pd.read_csv(out / "comparison.csv", dtype={"run_id": str})
    results = pd.read_csv(out / "results.csv", dtype={"run_id": str}).set_index("run_id")
    dem = pd.read_csv(out / "dem_results.csv", dtype={"run_id": str}).set_index("run_id")
    matched = 0
    counts = {q: {"agrees": 0, "differs": 0, "not compared": 0} for q in QUANTITIES}
    for _, row in comparison[comparison.dem_n_particles.notna()].iterrows():
        run = row.run_id
        d, e = dem.loc[run], results.loc[run]
        ok = bool(row.dem_approach_ok)
        matched += ok
        print(f"RUN {run} approach v {e.velocity_m_s:.3f} -> {d.velocity_m_s:.3f} m/s "
              f"({100 * row.dem_velocity_match_rel_dev:+.1f} %), h {e.depth_m:.4f} -> {d.depth_m:.4f} m "
              f"({100 * row.dem_depth_match_rel_dev:+.1f} %), rho {e.density_kg_m3:.0f} -> {d.density_kg_m3:.0f} "
              f"({100 * row.dem_density_match_rel_dev:+.1f} %): {'matched' if ok else 'MISSED'}; "
              f"{int(d.dem_n_particles)} particles, {d.dem_replicas:.0f} replicas, {d.dem_wall_s:.0f} s wall")
        parts = []
        for q in QUANTITIES:
            verdict = row[f"dem_{q}_verdict"]
            counts[q][verdict] = counts[q].get(verdict, 0) + 1
            parts.append(f"{q} {e[q]:.4g}±{row[f'exp_{q}_u']:.2g} vs {row[f'dem_{q}']:.4g}±{row[f'dem_{q}_spread']:.2g} "
                         f"{verdict}")
        print(f"RUN {run} " + "; ".join(parts))
    n = int(comparison.dem_n_particles.notna().sum())
    missing = sorted(set(runs or results.index) - set(comparison.run_id[comparison.dem_n_particles.notna()]))
    print(f"SUMMARY approach matched in {matched}/{n + len(missing)} runs (v within 5 %, h within 10 %, "
          f"every replica)" + (f"; no replicate (failed in the DEM): {', '.join(missing)}" if missing else ""))
    for q, c in counts.items():
        print(f"SUMMARY {q}: " + ", ".join(f"{k} {v}" for k, v in c.items()))
    print(f"SUMMARY wall {wall:.0f} s for `pipeline dem` on {n} runs")


def cost(args) -> None:
    import json

    from pipeline.replicate.replica import replicate, replicate_task
    from pipeline.replicate.stage import replica_spec, run_spec
    from pipeline.scaleout import map_tasks

    with tempfile.TemporaryDirectory() as tmp:
        table = dem_table(args.width, 1, args.dem)
        _, out = prepare("example", Path(tmp), table, None)
        spec, _ = run_spec(out / "runs" / f"{args.run}.h5")
        spec = replica_spec(spec, 0)
        phases = {}

        def tick(t, total):
            phases.setdefault("first_progress_wall", time.perf_counter() - start)

        start = time.perf_counter()
        result = replicate(spec, progress=tick)
        one = time.perf_counter() - start
        print(f"COST {args.run} 1 core: {one:.1f} s wall, {result['n_particles']} particles, "
              f"{result['n_steps']} steps, {result['simulated_s']:.2f} s simulated after {result['settle_s']:.2f} s "
              f"of tile settling ({result['geometry']['tile_grains']} grains); "
              f"{result['n_particles'] * result['n_steps'] / one:.3g} particle-steps/s (upper bound: "
              f"the conveyor's grains count from the start); first progress after "
              f"{phases.get('first_progress_wall', float('nan')):.2f} s")
        specs = [replica_spec(run_spec(out / "runs" / f"{args.run}.h5")[0], k) for k in range(2)]
        start = time.perf_counter()
        done = []
        map_tasks(replicate_task, specs, labels=["a", "b"], workers=2, on_done=lambda i, label, r: done.append(r))
        two = time.perf_counter() - start
        print(f"COST {args.run} 2 replicas on 2 workers: {two:.1f} s wall ({two / 2:.1f} s per replicate; "
              f"1 core: {one:.1f} s; ratio {one / (two / 2):.2f})")
        print(json.dumps({"one_core_s": one, "two_workers_s": two}))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--campaign", choices=("example", "generated"), default="example")
    parser.add_argument("--out", type=Path, default=None)
    parser.add_argument("--runs", nargs="+")
    parser.add_argument("--width", type=float, default=0.05)
    parser.add_argument("--replicas", type=int, default=3)
    parser.add_argument("--workers", type=int, default=None)
    parser.add_argument("--seed", type=int, default=None)
    parser.add_argument("--dem", nargs="*", default=[], metavar="KEY=VALUE")
    parser.add_argument("--cost", action="store_true")
    parser.add_argument("--run", default="I20-C04-chk")
    args = parser.parse_args()
    if args.cost:
        cost(args)
        return
    from pipeline.cli import main as cli

    root = args.out or Path(tempfile.mkdtemp(prefix="bench_replicate_"))
    _, out = prepare(args.campaign, root, dem_table(args.width, args.replicas, args.dem), args.seed)
    command = ["dem", str(out)] + (["--runs", *args.runs] if args.runs else [])
    if args.workers:
        command += ["--workers", str(args.workers)]
    start = time.perf_counter()
    cli(command)
    report(out, time.perf_counter() - start, args.runs)


if __name__ == "__main__":
    main()
