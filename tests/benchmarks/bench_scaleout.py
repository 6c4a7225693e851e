"""DEM tasks serially in this process versus on a local Dask cluster (``pipeline.scaleout``).

    python tests/benchmarks/bench_scaleout.py [--task collapse] [--tasks 8] [--workers 2]
        [--spheres 2000] [--duration 0.5] [--repeat 1]

* collapse: a seeded column of ~``--spheres`` spheres (d = 10 mm, Hertz-Mindlin E = 1e7 Pa,
  nu = 0.3, e = 0.5, mu = 0.5) released against the wall x = 0 of a 0.1 m wide channel
  collapses onto the floor for ``--duration`` s; each task is one seed (one replicate). Its
  result: the final centres and the runout (largest x).

Timed: the tasks one after the other in this process, then ``map_tasks(..., workers=N)`` end
to end (LocalCluster start, each worker loading the numba kernels from the cache, the tasks,
shutdown), and that start-up and shutdown alone (the same call on N one-sphere tasks). One
untimed task first compiles or loads the kernels, so compilation is in neither figure. The
results of the two runs must be bit-identical. One line ``BENCH scaleout task=<task>
tasks=<n> serial_s=<s> workers=<N> dask_s=<s> speedup=<serial/dask>``, then the start-up
cost and the tasks' own summed run times (on the workers longer than serially: the cores were
shared with other work, and the figures are not the machine's). ``--repeat R`` times R
serial/Dask pairs and reports the fastest of each.
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import numpy as np

import dem
from pipeline.scaleout import TaskFailure, map_tasks

#: Material and geometry of the collapse task.
COLLAPSE = {"d": 0.01, "width": 0.1, "length": 0.1, "E": 1e7, "nu": 0.3, "e": 0.5, "mu": 0.5,
            "rho": 2500.0}


def collapse_scene(seed: int, spheres: int) -> dem.Scene:
    """A column of about ``spheres`` spheres, 0.1 m x 0.1 m in plan, against the wall x = 0
    of a channel with walls at y = 0 and y = 0.1 m, on the floor z = 0 (open towards +x)."""
    c = COLLAPSE
    mat = dem.Material(density=c["rho"], youngs_modulus=c["E"], poisson_ratio=c["nu"],
                       restitution=c["e"], friction=c["mu"], contact="hertz")
    scene = dem.Scene(mat, gravity=(0.0, 0.0, -9.81))
    per_layer = round(c["length"] / c["d"]) * round(c["width"] / c["d"])
    height = c["d"] * max(1, round(spheres / per_layer))
    x, radius = dem.lattice_packing((0.0, 0.0, 0.0), (c["length"], c["width"], height), c["d"],
                                    spread=0.2, jitter=0.8, seed=seed)
    scene.add_spheres(x=x, radius=radius)
    scene.add_plane((0, 0, 0), (0, 0, 1), name="floor")
    scene.add_plane((0, 0, 0), (1, 0, 0), name="back")
    scene.add_plane((0, 0, 0), (0, 1, 0), name="side0")
    scene.add_plane((0, c["width"], 0), (0, -1, 0), name="side1")
    return scene


def collapse(job: tuple[int, int, float]) -> dict:
    """One collapse replicate; ``job`` is ``(seed, spheres, duration_s)``."""
    seed, spheres, duration = job
    start = time.perf_counter()
    out = dem.simulate(collapse_scene(seed, spheres), duration, record_every=duration)
    final = out.x[-1]
    return {"x": final, "runout": float(final[:, 0].max()), "n": len(final),
            "steps": out.n_steps, "task_s": time.perf_counter() - start}


#: Task name -> (function, job of task k, a tiny job that only loads the kernels).
#: ``--task replicate`` is for a later issue.
TASKS = {"collapse": (collapse, lambda args, k: (1000 + k, args.spheres, args.duration),
                      lambda args, k: (k, 1, 1e-3))}


def _identical(a: dict, b: dict) -> bool:
    """Same results, the task's own timing ``task_s`` aside."""
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k]) for k in a if k != "task_s")


def _timed(call):
    start = time.perf_counter()
    result = call()
    return time.perf_counter() - start, result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", choices=sorted(TASKS), default="collapse")
    parser.add_argument("--tasks", type=int, default=8, help="replicates (default 8)")
    parser.add_argument("--workers", type=int, default=2, help="local Dask workers (default 2)")
    parser.add_argument("--spheres", type=int, default=2000, help="spheres per task (collapse)")
    parser.add_argument("--duration", type=float, default=0.5, help="simulated s per task")
    parser.add_argument("--repeat", type=int, default=1,
                        help="serial/Dask pairs to time; the fastest of each is reported (a "
                             "machine shared with other work)")
    args = parser.parse_args()
    func, job_of, tiny_job_of = TASKS[args.task]
    jobs = [job_of(args, k) for k in range(args.tasks)]
    kernels = Path(dem.__file__).with_name("kernels.py")
    kernels_mtime = kernels.stat().st_mtime

    load_before = os.getloadavg()[0]
    # untimed: compiles the kernels, or loads them from numba's cache
    warm, _ = _timed(lambda: func(job_of(args, -1)))
    rounds = []
    for _ in range(args.repeat):
        serial_s, serial = _timed(lambda: map_tasks(func, jobs))
        dask_s, parallel = _timed(lambda: map_tasks(func, jobs, workers=args.workers))
        # the same call on tiny tasks: cluster start, kernels loaded, shutdown
        startup_s, _ = _timed(lambda: map_tasks(
            func, [tiny_job_of(args, k) for k in range(args.workers)], workers=args.workers))
        failures = [r for r in serial + parallel if isinstance(r, TaskFailure)]
        if failures:
            raise SystemExit("tasks failed:\n" + "\n".join(map(str, failures)))
        if not all(_identical(a, b) for a, b in zip(serial, parallel, strict=True)):
            raise SystemExit("the Dask results differ from the serial ones")
        # the tasks' own run times: longer on the workers means cores shared with other work
        task_s = (sum(r["task_s"] for r in serial), sum(r["task_s"] for r in parallel))
        rounds.append((serial_s, dask_s, startup_s, task_s))
        if args.repeat > 1:
            print(f"  round {len(rounds)}: serial {serial_s:.2f} s, dask {dask_s:.2f} s, "
                  f"start-up {startup_s:.2f} s", flush=True)

    serial_s = min(r[0] for r in rounds)
    dask_s = min(r[1] for r in rounds)
    startup_s = min(r[2] for r in rounds)
    task_s = min(rounds, key=lambda r: r[1])[3]
    first = serial[0]
    print(f"{args.task}: {args.tasks} tasks of {first['n']} spheres, {first['steps']} steps "
          f"each ({args.duration:g} s), runout {first['runout']:.3f} m (task 0); "
          f"{os.cpu_count()} cores; warm-up task {warm:.2f} s")
    print(f"BENCH scaleout task={args.task} tasks={args.tasks} serial_s={serial_s:.2f} "
          f"workers={args.workers} dask_s={dask_s:.2f} speedup={serial_s / dask_s:.2f} "
          f"identical=True", flush=True)
    print(f"  cluster start-up + shutdown (with kernel load in the workers): {startup_s:.2f} s; "
          f"speedup without it: {serial_s / max(dask_s - startup_s, 1e-9):.2f}")
    print(f"  sum of task times (fastest Dask round): serial {task_s[0]:.2f} s, on the workers "
          f"{task_s[1]:.2f} s; load average {load_before:.2f} before, "
          f"{os.getloadavg()[0]:.2f} after")
    if kernels.stat().st_mtime != kernels_mtime:
        print("  note: dem/kernels.py changed during the run; the workers may have compiled")


if __name__ == "__main__":
    main()
