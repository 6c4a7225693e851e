"""Run independent tasks serially, on local Dask workers, or on a lab Dask cluster.

Generic (no DEM knowledge): :func:`map_tasks` runs ``func(item)`` for every item and returns
the results in input order, a :class:`TaskFailure` in place of each task that raised. The DEM
replicates and parameter sweeps use it; ``docs/scaleout.md`` tells how to start a lab cluster.

``dask`` and ``distributed`` are imported only when workers or a scheduler are asked for, so the
serial default costs nothing at import.

Example
-------
>>> from pipeline.scaleout import map_tasks
>>> map_tasks(abs, [-1, 2, -3])
[1, 2, 3]
"""
from __future__ import annotations

import contextlib
import logging
import uuid
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any

#: Schemes of a scheduler address that :func:`map_tasks` accepts.
SCHEDULER_SCHEMES = ("tcp://", "tls://", "inproc://")

#: Times a task may be running on a worker that dies before the scheduler gives up on it
#: (distributed's ``distributed.scheduler.allowed-failures``; its default, made explicit).
ALLOWED_WORKER_DEATHS = 3

#: Worker log messages of distributed's shutdown race, not of trouble: a heartbeat in flight
#: while the cluster retires the worker (distributed/worker.py ``Worker.heartbeat``). Dropped in
#: the local cluster's workers by :func:`dask_setup`; about 1 shutdown in 20 printed one.
SHUTDOWN_RACE_MESSAGES = ("Failed to communicate with scheduler during heartbeat.",
                          "Scheduler was unaware of this worker; shutting down.")

#: Environment of local worker processes: one numba thread each, since the workers are the
#: parallelism (two workers with two threads each would oversubscribe a two-core machine).
WORKER_ENV = {"NUMBA_NUM_THREADS": "1"}


@dataclass(frozen=True)
class TaskFailure:
    """Returned by :func:`map_tasks` in place of the result of a task that raised.

    Attributes
    ----------
    label : str
        The task's label.
    error_type : str
        Class name of the exception (``KilledWorker`` when every worker that ran it died).
    message : str
        ``str()`` of the exception.
    """

    label: str
    error_type: str
    message: str

    @classmethod
    def from_exception(cls, label: str, exc: BaseException) -> TaskFailure:
        return cls(label, type(exc).__name__, str(exc))

    def __str__(self) -> str:
        return f"{self.label}: {self.error_type}: {self.message}"


def map_tasks(func: Callable[[Any], Any], items: Iterable, *, labels: Sequence[str] | None = None,
              workers: int | None = None, scheduler: str | None = None, retries: int = 2,
              on_done: Callable[[int, str, Any], None] | None = None,
              connect_timeout_s: float = 10.0) -> list:
    """Run ``func(item)`` for every item; return the results in input order.

    Parameters
    ----------
    func : callable
        A function of one argument. With workers or a scheduler it must be picklable by
        reference: a module-level function of a module that every worker can import (an
        installed package such as ``pipeline``, or a module on the workers' ``sys.path``).
        Local workers inherit this process's ``sys.path`` and environment; a lab cluster's
        workers need the same package installed (``docs/scaleout.md``).
    items : iterable
        The argument of each task (picklable; small, such as seeds or parameter dicts).
    labels : sequence of str, optional
        A name per item for keys, progress lines and failures; default ``"<func>[<index>]"``.
    workers : int, optional
        Start a ``distributed.LocalCluster`` of this many worker processes (one thread each,
        loopback only, no dashboard) for this call, and close it afterwards.
    scheduler : str, optional
        Address of a running Dask scheduler (``tcp://host:8786``; ``tls://`` and ``inproc://``
        are accepted too) to run the tasks on.
    retries : int
        Times Dask re-runs a task that raised before it counts as failed (transient trouble
        on a cluster). The serial run calls each task once: in one process a raise repeats.
    on_done : callable, optional
        ``on_done(index, label, result_or_failure)``, called in this process as each task
        completes (in completion order, once per item), for progress bars and log lines.
    connect_timeout_s : float, s
        How long to try to reach ``scheduler`` before giving up.

    Returns
    -------
    list
        ``func(item)`` for each item, in input order; a :class:`TaskFailure` for a task that
        raised (the other tasks go on).

    Raises
    ------
    ValueError
        ``workers`` < 1, both ``workers`` and ``scheduler`` given, a scheduler address that
        is not ``tcp://``, ``tls://`` or ``inproc://``, or labels that do not match the items.
    ConnectionError
        The scheduler cannot be reached within ``connect_timeout_s``.

    Notes
    -----
    Without ``workers`` and ``scheduler`` the tasks run one after the other in this process
    and Dask is not imported. Otherwise each task is submitted with ``pure=False`` (every item
    is distinct work) under a key carrying its label, and results are collected with
    ``distributed.as_completed``. Only as many tasks as the cluster has worker threads are
    out at a time; the next is submitted as one completes, so a free worker always gets the
    next task. (Submitted all at once, independent tasks are placed on workers up front and
    rebalanced by work stealing, which let 8 long replicates end split 5/3 on 2 workers.)
    Workers that join a lab cluster during a run get tasks from the next completion on.

    A task whose worker process dies while running it (killed, out of memory, a crash in
    compiled code) is re-run elsewhere by the scheduler, which gives up after
    ``distributed.scheduler.allowed-failures`` such deaths (then the task fails with
    ``KilledWorker``). For the local cluster this is set to :data:`ALLOWED_WORKER_DEATHS`
    and the nanny restarts the dead worker; a lab scheduler uses its own setting (default 3).
    The local workers also run without distributed's statistical profiler (no dashboard).

    Local workers are started with the ``spawn`` method: a script that calls this with
    ``workers`` must guard its entry point with ``if __name__ == "__main__":``.

    Messages of the ``distributed`` loggers below WARNING are silenced during the call.
    """
    items = list(items)
    labels = _check_arguments(func, items, labels, workers, scheduler, retries)
    if not items:
        return []
    if workers is None and scheduler is None:
        return _run_serial(func, items, labels, on_done)

    import dask
    import distributed  # noqa: F401  (loads its config defaults before the set below, whose
    # exit would otherwise delete the whole "distributed" section it found missing)

    settings = {"distributed.scheduler.allowed-failures": ALLOWED_WORKER_DEATHS,
                # the statistical profiler feeds only the dashboard (off here) and cost a DEM
                # task 4 % (measured): its 10 ms samples take the interpreter lock the kernels hold
                "distributed.worker.profile.enabled": False}
    with _quiet_distributed(), dask.config.set(settings), _client(workers, scheduler,
                                                                  connect_timeout_s) as client:
        return _run_on(client, func, items, labels, retries, on_done)


def _check_arguments(func, items, labels, workers, scheduler, retries) -> list[str]:
    if workers is not None and scheduler is not None:
        raise ValueError("give workers (a local cluster) or scheduler (a running cluster), "
                         "not both")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise ValueError(f"workers must be a whole number >= 1, got {workers!r}")
    if scheduler is not None and not (isinstance(scheduler, str)
                                      and scheduler.startswith(SCHEDULER_SCHEMES)):
        raise ValueError(f"scheduler must be an address like tcp://host:8786 (schemes "
                         f"{', '.join(SCHEDULER_SCHEMES)}), got {scheduler!r}")
    if isinstance(retries, bool) or not isinstance(retries, int) or retries < 0:
        raise ValueError(f"retries must be a whole number >= 0, got {retries!r}")
    if labels is None:
        name = getattr(func, "__name__", "task")
        return [f"{name}[{i}]" for i in range(len(items))]
    labels = [str(label) for label in labels]
    if len(labels) != len(items):
        raise ValueError(f"{len(labels)} labels for {len(items)} items")
    return labels


def _run_serial(func, items, labels, on_done) -> list:
    results = []
    for index, (item, label) in enumerate(zip(items, labels, strict=True)):
        try:
            result = func(item)
        except Exception as exc:  # one failed task must not stop the others
            result = TaskFailure.from_exception(label, exc)
        results.append(result)
        if on_done is not None:
            on_done(index, label, result)
    return results


def _run_on(client, func, items, labels, retries, on_done) -> list:
    from distributed import as_completed

    queue = list(enumerate(zip(items, labels, strict=True)))[::-1]  # pop() gives item 0 first
    index_of: dict = {}
    # the client's loop, given: as_completed would otherwise look for a default client
    done = as_completed(loop=client.loop)

    def submit_more() -> None:
        """Top the tasks out (``done.count()``) up to the cluster's worker threads."""
        slots = max(1, sum(client.nthreads().values()))
        while queue and done.count() < slots:
            index, (item, label) = queue.pop()
            # a fresh suffix: a shared scheduler may still hold keys of an earlier call
            future = client.submit(func, item, key=f"{label}-{uuid.uuid4().hex}", pure=False,
                                   retries=retries)
            index_of[future.key] = index
            done.add(future)

    results: list = [None] * len(items)
    submit_more()
    for future in done:
        index = index_of[future.key]
        try:
            result = future.result()
        except Exception as exc:  # the task's error, KilledWorker, or the future cancelled
            result = TaskFailure.from_exception(labels[index], exc)
        future.release()  # free the result on the worker now it is here
        results[index] = result
        submit_more()
        if on_done is not None:
            on_done(index, labels[index], result)
    return results


@contextlib.contextmanager
def _client(workers, scheduler, connect_timeout_s):
    """A ``distributed.Client`` on a new local cluster or on ``scheduler``, closed on exit."""
    from distributed import Client, LocalCluster

    if workers is not None:
        # no dashboard; the scheduler's HTTP routes (health, metrics) still start, on a free
        # loopback port rather than 8787, which another cluster may hold (a warning then)
        with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                          host="127.0.0.1", dashboard_address=None,
                          scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                          silence_logs=logging.WARNING, env=dict(WORKER_ENV),
                          preload=[__name__]) as cluster, \
                Client(cluster, set_as_default=False) as client:
            yield client
        return
    try:
        client = Client(scheduler, timeout=connect_timeout_s, set_as_default=False)
    except OSError as exc:  # distributed reports a refused or silent address as OSError
        raise ConnectionError(
            f"cannot reach the Dask scheduler at {scheduler} within {connect_timeout_s:g} s: "
            f"is `dask scheduler` running there, and is the port open to this host? ({exc})"
        ) from exc
    with client:
        yield client


@contextlib.contextmanager
def _quiet_distributed():
    """Raise the ``distributed`` loggers to WARNING for the block: distributed logs INFO to
    stderr by default (cluster start, worker joins), which would drown the pipeline's lines."""
    logger = logging.getLogger("distributed")
    level = logger.level
    if logger.getEffectiveLevel() < logging.WARNING:
        logger.setLevel(logging.WARNING)
    try:
        yield
    finally:
        logger.setLevel(level)


def dask_setup(worker) -> None:
    """Preload hook of the local cluster's workers (distributed calls it in each worker process
    as it starts): drop the :data:`SHUTDOWN_RACE_MESSAGES` from the worker's log."""
    logging.getLogger("distributed.worker").addFilter(_not_a_shutdown_race)


def _not_a_shutdown_race(record: logging.LogRecord) -> bool:
    return record.msg not in SHUTDOWN_RACE_MESSAGES
