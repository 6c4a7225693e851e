"""The video rules on harder footage: accuracy per condition against the generator's truth,
and the cost of registering a shaking camera.

    python tests/benchmarks/bench_video_conditions.py [--seeds 301-316] [--workdir DIR]

For each seed, one run of the example campaign (run ``seed % 12``, so every barrier type and
video source comes up) is written with the seed's :func:`pipeline.synthetic.conditions.draw_conditions`
in four variants: ``flow`` (its gradual bore, surge head and deceleration on the example's
camera and look), ``look`` (flow plus its wet or low-contrast appearance), ``shake`` (only its
camera shake), ``all``. Each run's video is analysed as ingest does
(:func:`pipeline.video.analysis.analyse_run_video`).

Printed: one line per run (errors of v, h and runup, flags, pass or fail against v 2 %,
h 3 % + 1 px, runup 5 %), then per variant the runs within each tolerance, and the analysis
time of the shaking runs against the same runs filmed still (``shake`` / the example's
camera), a ratio in the same process. Seeds 1-7 were used to develop the rules; use others.
"""
from __future__ import annotations

import argparse
import os
import shutil
import tempfile
import time
from dataclasses import replace
from pathlib import Path

os.environ.setdefault("OPENCV_LOG_LEVEL", "ERROR")

from pipeline.ingest.campaign import read_and_calibrate  # noqa: E402
from pipeline.manifest import load_run_manifest  # noqa: E402
from pipeline.synthetic.campaign import campaign_run_ids, write_example_campaign  # noqa: E402
from pipeline.synthetic.conditions import Conditions, draw_conditions  # noqa: E402
from pipeline.video.analysis import analyse_run_video  # noqa: E402

VARIANTS = ("still", "flow", "look", "shake", "all")


def variant(seed: int, name: str) -> Conditions:
    c = draw_conditions(seed)
    flow = {"shock_rise_s": c.shock_rise_s, "surge_exponent": c.surge_exponent,
            "deceleration_m_s2": c.deceleration_m_s2}
    look = {"look": c.look, "appearance": c.appearance}
    shake = {"shake_px": c.shake_px, "shake_hz": c.shake_hz, "shake_phase_rad": c.shake_phase_rad}
    chosen = {"still": {}, "flow": flow, "look": {**flow, **look}, "shake": shake, "all": {**flow, **look, **shake}}
    return replace(Conditions(), **chosen[name])


def analyse(root: Path, seed: int, name: str) -> dict:
    run = campaign_run_ids()[seed % 12]
    folder = root / f"{name}-{seed}"
    truth = write_example_campaign(folder, seed=seed, runs=[run], conditions=variant(seed, name))["runs"][run]
    manifest = load_run_manifest(folder / run, folder)
    _, channels, _, _ = read_and_calibrate(manifest)
    start = time.perf_counter()
    result = analyse_run_video(manifest, channels)
    seconds = time.perf_counter() - start
    shutil.rmtree(folder)
    m, cell = result.measurements, result.info["cell_m"]
    ok = {
        "v": abs(m.velocity_m_s / truth["velocity_m_s"] - 1) <= 0.02,
        "h": abs(m.depth_m - truth["depth_m"]) <= 0.03 * truth["depth_m"] + cell,
        "runup": abs(m.runup_m / truth["runup_m"] - 1) <= 0.05,
    }
    return {"run": run, "seconds": seconds, "ok": ok, "flags": result.flags,
            "text": f"v {m.velocity_m_s / truth['velocity_m_s'] - 1:+7.2%}  h {1e3 * (m.depth_m - truth['depth_m']):+6.2f} mm "
                    f"(tol {1e3 * (0.03 * truth['depth_m'] + cell):.2f})  runup {m.runup_m / truth['runup_m'] - 1:+7.2%}"}


def seeds(text: str) -> list[int]:
    out = []
    for part in text.split(","):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=seeds, default=seeds("301-316"))
    parser.add_argument("--workdir", type=Path, default=None)
    args = parser.parse_args()
    root = Path(args.workdir or tempfile.mkdtemp(prefix="bench-video-conditions-"))
    results = {name: [] for name in VARIANTS}
    for seed in args.seeds:
        c = draw_conditions(seed)
        print(f"seed {seed} ({campaign_run_ids()[seed % 12]}): {c.appearance}, rise {c.shock_rise_s:.3f} s, "
              f"q {c.surge_exponent:.2f}, d {c.deceleration_m_s2:.2f} m/s2, shake {c.shake_px:.1f} px at "
              f"{c.shake_hz:.1f} Hz", flush=True)
        for name in VARIANTS:
            r = analyse(root, seed, name)
            results[name].append(r)
            verdict = "ok" if all(r["ok"].values()) else "FAIL " + ",".join(k for k, v in r["ok"].items() if not v)
            print(f"  {name:6s} {r['text']}  [{r['seconds']:.2f} s] {verdict}  {r['flags'] or ''}", flush=True)
    print("\nruns within tolerance (v 2 %, h 3 % + 1 px, runup 5 %):")
    for name in VARIANTS:
        rs = results[name]
        counts = {k: sum(r["ok"][k] for r in rs) for k in ("v", "h", "runup")}
        print(f"  {name:6s} all three {sum(all(r['ok'].values()) for r in rs)}/{len(rs)}   "
              + "   ".join(f"{k} {n}/{len(rs)}" for k, n in counts.items()))
    still = sum(r["seconds"] for r in results["still"])
    shaken = sum(r["seconds"] for r in results["shake"])
    print(f"\nanalysis time, shaking camera / still camera, same runs: {shaken / still:.2f} "
          f"({shaken:.1f} s / {still:.1f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
