"""Helpers of the reduction tests (fixtures: conftest.py).

Two kinds of input, both with known truth:

* **model runs** (fast, exact): a :class:`pipeline.run.Run` built in memory from the example
  campaign's continuous model (:mod:`pipeline.synthetic.signals`) sampled on a DAQ grid, written
  with :func:`pipeline.store.write_run`; used to vary one thing at a time (sensors missing,
  NaNs, overrides, saturation).
* **example campaigns** (end to end): ``write_example_campaign`` -> ``pipeline ingest`` ->
  ``pipeline reduce``. Session-scoped, so each campaign is written and ingested once. Without
  video a run is written and ingested in ~0.3 s; with video in ~4 s (kept to two runs).
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from pipeline import cli
from pipeline.run import Run
from pipeline.synthetic import campaign as sc
from pipeline.synthetic import signals as sg

BARRIER_RATE_HZ = 5000.0
BASAL_RATE_HZ = 1000.0
VIDEO_FPS = 200.0


def run_cli(argv: list[str]) -> int:
    """``pipeline ...`` through the real parser."""
    return cli.main(argv)


def add_overrides(campaign: Path, truth: dict) -> None:
    """Append ``[reduce]`` overrides of the true v and h to every run.toml of a campaign."""
    for run_id, entry in truth["runs"].items():
        path = campaign / run_id / "run.toml"
        text = path.read_text(encoding="utf-8")
        path.write_text(text + f"\n[reduce]\nvelocity_m_s = {entry['velocity_m_s']!r}\n"
                        f"depth_m = {entry['depth_m']!r}\n", encoding="utf-8")


def example(tmp: Path, *, runs: list[str] | None, seed: int = sc.DEFAULT_SEED, noise_scale: float = 0.0,
            video: bool = False, overrides: bool = True) -> tuple[Path, dict]:
    """Write, ingest and reduce an example campaign; returns (OUT, truth)."""
    campaign, out = tmp / "campaign", tmp / "out"
    truth = sc.write_example_campaign(campaign, seed=seed, noise_scale=noise_scale, runs=runs, video=video)
    if overrides:
        add_overrides(campaign, truth)
    assert cli.main(["ingest", str(campaign), "--out", str(out)]) == 0
    assert run_cli(["reduce", str(out)]) == 0
    return out, truth


# --------------------------------------------------------------------------------------------
# model runs (in memory, exact)
# --------------------------------------------------------------------------------------------


def model_plan(run_id: str = "I20-C04-chk", seed: int = sc.DEFAULT_SEED) -> sc.RunPlan:
    return sc.plan_campaign(seed, runs=[run_id])[0]


def model_truth(plan: sc.RunPlan) -> dict:
    return json.loads(json.dumps(sc.run_truth(plan, 0.0, video=False)))


def model_manifest(plan: sc.RunPlan, sensors: list[dict], reduce: dict | None) -> dict:
    """A merged manifest like ingest stores (README, input contract) for a model run."""
    barrier = {"type": plan.barrier_type, "x_m": sc.BARRIER_X_M, "height_m": sc.BARRIER_HEIGHT_M}
    if plan.barrier_type == "slit":
        barrier.update(slit_width_m=plan.slit_width_m, n_slits=plan.n_slits)
    manifest = {
        "schema": "flume-run/1", "run_id": plan.run_id,
        "flume": {"inclination_deg": plan.inclination_deg, "width_m": sc.FLUME_WIDTH_M},
        "material": {"solid_fraction": plan.solid_fraction, "solid_density_kg_m3": sc.SOLID_DENSITY_KG_M3,
                     "fluid_density_kg_m3": sc.FLUID_DENSITY_KG_M3, "d_max_m": sc.D_MAX_M},
        "barrier": barrier, "sensors": sensors,
    }
    if reduce:
        manifest["reduce"] = reduce
    return manifest


#: A plan's load cells are given as the pressure sensors of their slot (ingest stores Pa).
SLOT_NAMES = {"LC1": "P1", "LC3": "P3"}


def build_model_run(plan: sc.RunPlan, *, sensors: tuple[str, ...] = ("P1", "P2", "P3", "P4", "N1", "U1"),
                    reduce: dict | None = None, face_track: bool = False, overrides: bool = True,
                    edit=None) -> Run:
    """A run sampled from the plan's continuous model (noise-free, no drift, t = 0 at the gate).

    Barrier sensors at 5000 Hz, basal at 1000 Hz; ``edit(name, t, values) -> values`` may change
    a channel's samples (NaNs, clipping); ``face_track`` adds the exact face height as a video
    track at 200 fps; ``overrides`` puts the true v and h into ``[reduce]``.
    """
    truth = model_truth(plan)
    t_end = plan.front.arrival_time_s + sc.TAIL_S
    reduce = dict(reduce or {})
    if overrides:
        reduce.setdefault("velocity_m_s", truth["velocity_m_s"])
        reduce.setdefault("depth_m", truth["depth_m"])
    plan_sensors = {SLOT_NAMES.get(s.name, s.name): s for s in plan.sensors}
    channels, entries = {}, []
    for name in sensors:
        s = plan_sensors[name]
        rate = BASAL_RATE_HZ if s.log == "basal" else BARRIER_RATE_HZ
        t = (np.arange(int((t_end + 0.5) * rate)) - int(0.5 * rate) + 0.5) / rate
        values = sc.true_values_si(plan, s, t)
        if s.kind == "barrier_force":
            values = values / s.area_m2
        if edit is not None:
            values = edit(name, t, values)
        kind = "barrier_pressure" if s.kind == "barrier_force" else s.kind
        meta = {k: v for k, v in (("height_m", s.height_m), ("x_m", s.x_m)) if v is not None}
        channels[name] = {"values": values, "kind": kind, "sample_rate_hz": rate, "t0_s": float(t[0]), "meta": meta}
        entries.append({"name": name, "kind": kind, "log": s.log, "channel": name, "unit": "Pa", **meta})
    manifest = model_manifest(plan, entries, reduce)
    run = Run.from_arrays(plan.run_id, channels, manifest=manifest, flags=[] if face_track else ["no_video"])
    run.attrs["input_fingerprint"] = f"model-{plan.run_id}-{sorted(channels)}-{json.dumps(reduce, sort_keys=True)}"
    if face_track:
        t_video = np.arange(-0.1, t_end, 1.0 / VIDEO_FPS)
        run.tracks = {"t_s": t_video, "face_height_m": sg.face_height(t_video, plan.face)}
    return run




def rel(a: float, b: float) -> float:
    """Relative deviation of a from b."""
    return (a - b) / b if b else math.inf


#: A check dam and a slit dam whose lowest barrier sensor is a load cell (LC1).
VIDEO_RUNS = ["I25-C06-chk", "I20-C04-b50"]
#: Runs of the noisy video test (seed 1).
NOISY_VIDEO_RUNS = ["I20-C04-chk", "I20-C04-b30", "I25-C06-b20", "I25-C06-b50"]
