"""Task functions for tests/test_scaleout.py, in a module of their own so that Dask workers can
import them by name (``tests`` is on ``sys.path`` in pytest, and local workers inherit it)."""
from __future__ import annotations

import os
import signal
from pathlib import Path

import numpy as np

import dem


def settle(seed: int) -> np.ndarray:
    """Final centres (n, 3) of ~200 seeded spheres settling into an open box for 0.1 s."""
    mat = dem.Material(density=2500.0, youngs_modulus=1e6, poisson_ratio=0.3, restitution=0.5,
                       friction=0.5, contact="hertz")
    scene = dem.Scene(mat, gravity=(0.0, 0.0, -9.81))
    x, radius = dem.lattice_packing((0.0, 0.0, 0.0), (0.06, 0.06, 0.06), 0.01, spread=0.2,
                                    jitter=0.8, seed=seed)
    scene.add_spheres(x=x, radius=radius)
    scene.add_plane((0, 0, 0), (0, 0, 1), name="floor")
    for axis in (0, 1):
        low, high = np.zeros(3), np.zeros(3)
        low[axis], high[axis] = 1.0, -1.0
        scene.add_plane((0, 0, 0), low)
        scene.add_plane(0.06 * np.abs(low), high)
    out = dem.simulate(scene, duration=0.1, record_every=0.02)
    return out.x[-1]


def square_or_raise(value: int) -> int:
    """``value**2``; raises ValueError for a negative value (a task that fails)."""
    if value < 0:
        raise ValueError(f"negative value {value}")
    return value * value


def record_attempt(marker_dir: str, value: int) -> int:
    """Count one attempt of the task for ``value``: create ``attempt-<value>-<k>`` in
    ``marker_dir`` atomically (``O_CREAT | O_EXCL``) for the first free k = 1, 2, ...;
    returns k. Atomic, so two processes can never claim the same attempt."""
    for attempt in range(1, 1000):
        try:
            fd = os.open(Path(marker_dir) / f"attempt-{value}-{attempt}",
                         os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            continue
        os.close(fd)
        return attempt
    raise RuntimeError("too many attempts")


def attempts(marker_dir, value: int) -> int:
    """Attempts recorded by :func:`record_attempt` for ``value``."""
    return len(list(Path(marker_dir).glob(f"attempt-{value}-*")))


def square_dying(job: tuple[str, int, int]) -> int:
    """``value**2``, but the first ``deaths`` attempts kill their own worker process.

    ``job`` is ``(marker_dir, value, deaths)``. A dying attempt sends itself SIGKILL, as the
    kernel's OOM killer would: no exception, no clean-up, the process is just gone.
    """
    marker_dir, value, deaths = job
    if record_attempt(marker_dir, value) <= deaths:
        os.kill(os.getpid(), signal.SIGKILL)
    return value * value


def square_flaky(job: tuple[str, int]) -> int:
    """``value**2``, but the first attempt raises OSError (transient trouble).
    ``job`` is ``(marker_dir, value)``."""
    marker_dir, value = job
    if record_attempt(marker_dir, value) == 1:
        raise OSError(f"transient trouble on attempt 1 of {value}")
    return value * value


def current_task_key(_item) -> str:
    """The Dask key of the task running this call."""
    from distributed import get_worker

    return str(get_worker().get_current_task())


def numba_threads(_item) -> int:
    """numba's thread pool size in the process running this call."""
    import numba

    return numba.config.NUMBA_NUM_THREADS


def log_on_worker(messages: list[str]) -> int:
    """Log each message at ERROR on the worker's ``distributed.worker`` logger."""
    import logging

    for message in messages:
        logging.getLogger("distributed.worker").error(message)
    return len(messages)


def tasks_on_scheduler(_item) -> int:
    """How many tasks the scheduler holds while this one runs (waiting, queued, running or
    done but not yet released)."""
    from distributed import get_client

    return get_client().run_on_scheduler(lambda dask_scheduler: len(dask_scheduler.tasks))


def mark_and_sleep(job: tuple[str, int]) -> int:
    """Write ``pid-<value>`` (this worker's pid) into ``marker_dir``, then sleep a minute (a long
    DEM task the user interrupts). ``job`` is ``(marker_dir, value)``."""
    import time

    marker_dir, value = job
    (Path(marker_dir) / f"pid-{value}").write_text(str(os.getpid()))
    time.sleep(60)
    return value
