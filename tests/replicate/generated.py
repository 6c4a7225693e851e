"""A generated campaign unlike the example: other slopes, flume widths, slit counts, grain sizes and
solid fractions, dry and wet runs, each with a known approach flow given as [reduce] v and h.

The DEM replicate must reproduce each run's v within 5 % and h within 10 % (the tests use some
seeds; ``tests/benchmarks/bench_replicate.py --campaign generated --seed S`` runs others, kept for
a final check). Each run has one comma-separated log (a trigger and one face sensor: the
experiment's impact figures are not what is tested here) and no video.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

RUN_TOML = """schema = "flume-run/1"
run_id = "{run_id}"
date = 2026-05-{day:02d}T10:00:00Z

[flume]
inclination_deg = {inclination}
width_m = {width}

[material]
solid_fraction = {cs}
solid_density_kg_m3 = {rho_s}
fluid_density_kg_m3 = {rho_f}
d_max_m = {d_max}

[barrier]
{barrier}
[[logs]]
name = "daq"
file = "daq.csv"
time_column = "time"

[[sensors]]
name = "TRIG"
kind = "trigger"
log = "daq"
channel = "TRIG"
unit = "V"

[[sensors]]
name = "P1"
kind = "barrier_pressure"
log = "daq"
channel = "P1"
gain = 1000.0
offset = 0.0
unit = "Pa"
height_m = 0.015

[reduce]
velocity_m_s = {v}
depth_m = {h}

[dem]
width_m = {slice}
"""

CAMPAIGN_TOML = 'schema = "flume-campaign/1"\n'


def plan(seed: int, n_runs: int = 6) -> list[dict]:
    """The runs' parameters, drawn from ``seed`` (slopes 15-32 deg, widths 0.12-0.30 m, zero to
    three slits of 1.5-4.5 Dmax, Dmax 8-12 mm, Cs 0.45-0.62, half the runs wet, depth 3.2-4.5
    Dmax, Fr 2.2-4.5)."""
    rng = np.random.default_rng(seed)
    runs = []
    for i in range(n_runs):
        inclination = round(float(rng.uniform(15, 32)), 1)
        width = round(float(rng.uniform(0.12, 0.30)), 3)
        d_max = round(float(rng.uniform(0.008, 0.012)), 4)
        n_slits = int(rng.integers(0, 4)) if i else 0  # the first run is a check dam
        b = round(float(rng.uniform(1.5, 4.5)) * d_max, 4)
        wet = bool(i % 2)
        cs = round(float(rng.uniform(0.45, 0.62)), 2)
        h = round(float(rng.uniform(3.2, 4.5)) * d_max, 4)
        froude = float(rng.uniform(2.2, 4.5))
        v = round(froude * math.sqrt(9.81 * h * math.cos(math.radians(inclination))), 3)
        runs.append({"run_id": f"G{i + 1:02d}", "inclination": inclination, "width": width, "d_max": d_max,
                     "n_slits": n_slits, "slit_width": b, "wet": wet, "cs": cs, "h": h, "v": v, "day": i + 1})
    return runs


def write_generated_campaign(root: Path, seed: int = 11, n_runs: int = 6, runs: list[str] | None = None) -> list[dict]:
    """Write the campaign (campaign.toml and a folder per run) into ``root``; its plan."""
    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    (root / "campaign.toml").write_text(CAMPAIGN_TOML)
    planned = [p for p in plan(seed, n_runs) if runs is None or p["run_id"] in runs]
    t = np.arange(2000) / 1000.0
    for p in planned:
        folder = root / p["run_id"]
        folder.mkdir()
        trig = np.where(t >= 0.4, 5.0, 0.0)
        p1 = np.where(t >= 0.6, 1.5, 0.0) + 0.001 * np.sin(37 * t)
        lines = ["time,TRIG,P1"] + [f"{a:.4f},{b:.3f},{c:.6f}" for a, b, c in zip(t, trig, p1, strict=True)]
        (folder / "daq.csv").write_text("\n".join(lines) + "\n")
        if p["n_slits"]:
            barrier = (f'type = "slit"\nx_m = 2.5\nheight_m = 0.3\nslit_width_m = {p["slit_width"]}\n'
                       f'n_slits = {p["n_slits"]}\n')
        else:
            barrier = 'type = "check"\nx_m = 2.5\nheight_m = 0.3\n'
        (folder / "run.toml").write_text(RUN_TOML.format(
            run_id=p["run_id"], day=p["day"], inclination=p["inclination"], width=p["width"], cs=p["cs"],
            rho_s=2650.0, rho_f=1000.0 if p["wet"] else 0.0, d_max=p["d_max"], barrier=barrier,
            v=p["v"], h=p["h"], slice=round(5 * p["d_max"], 4)))
    return planned
