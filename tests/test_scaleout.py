"""pipeline.scaleout.map_tasks: serial and on real Dask clusters of 2 worker processes on loopback.

The task functions live in ``tests/scaleout_tasks.py``: workers import them by name, and local
workers inherit this process's ``sys.path`` (which holds ``tests``). No mocks: the clusters are
real ``distributed.LocalCluster`` s and the dying worker really dies.
"""
from __future__ import annotations

import socket
import subprocess
import sys
import time

import numpy as np
import psutil
import pytest
import scaleout_tasks
from distributed import LocalCluster

from pipeline.scaleout import SHUTDOWN_RACE_MESSAGES, TaskFailure, map_tasks

SEEDS = [11, 12, 13, 14]


@pytest.fixture(scope="module")
def serial_settled():
    """Serial results of the DEM task; also fills numba's cache before any worker starts, so
    workers load the kernels instead of compiling them (and racing to write the cache)."""
    return map_tasks(scaleout_tasks.settle, SEEDS)


@pytest.fixture(scope="module")
def scheduler_address():
    """A running 2-worker cluster, used through ``scheduler=`` as a lab cluster would be."""
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None,
                      scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}) as cluster:
        yield cluster.scheduler_address


def _children() -> set[int]:
    """Child processes, but multiprocessing's resource tracker, which the first spawned
    worker starts and which lives as long as this process, by design."""
    return {p.pid for p in psutil.Process().children(recursive=True)
            if "resource_tracker" not in " ".join(p.cmdline())}


def test_serial_run_imports_no_dask():
    code = ("import sys; from pipeline.scaleout import map_tasks; "
            "assert map_tasks(abs, [-1, 2]) == [1, 2]; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_two_local_workers_match_serial_bit_for_bit_quietly_and_leave_no_process(
        serial_settled, capfd):
    assert all(isinstance(x, np.ndarray) for x in serial_settled)
    assert not np.array_equal(serial_settled[0], serial_settled[1])  # the seed matters
    capfd.readouterr()
    before = _children()
    settled = map_tasks(scaleout_tasks.settle, SEEDS, workers=2)
    assert len(settled) == len(SEEDS)
    for seed, serial, parallel in zip(SEEDS, serial_settled, settled, strict=True):
        assert np.array_equal(parallel, serial), f"seed {seed} differs from the serial run"
    assert capfd.readouterr().err == ""  # no distributed log lines on stderr
    assert _children() <= before  # the cluster's nanny and worker processes are gone


def test_running_cluster_matches_serial_bit_for_bit(serial_settled, scheduler_address):
    settled = map_tasks(scaleout_tasks.settle, SEEDS, scheduler=scheduler_address)
    for serial, parallel in zip(serial_settled, settled, strict=True):
        assert np.array_equal(parallel, serial)


def test_local_workers_run_one_numba_thread_each():
    """Two workers are the parallelism: a numba pool per worker would oversubscribe."""
    assert map_tasks(scaleout_tasks.numba_threads, [0, 1], workers=2) == [1, 1]


def test_local_workers_drop_only_the_shutdown_race_messages(capfd):
    """1 cluster shutdown in ~20 printed a heartbeat traceback; the workers' filter drops it
    and nothing else."""
    messages = [*SHUTDOWN_RACE_MESSAGES, "real trouble on a worker"]
    capfd.readouterr()
    assert map_tasks(scaleout_tasks.log_on_worker, [messages], workers=2) == [3]
    err = capfd.readouterr().err
    assert "real trouble on a worker" in err
    assert not any(message in err for message in SHUTDOWN_RACE_MESSAGES)


def test_a_worker_that_dies_mid_task_is_survived(tmp_path):
    jobs = [(str(tmp_path), value, 1 if value == 2 else 0) for value in range(4)]
    results = map_tasks(scaleout_tasks.square_dying, jobs, workers=2)
    assert results == [0, 1, 4, 9]
    # attempt 1 of value 2 killed its worker, attempt 2 ran on the other or restarted worker
    assert scaleout_tasks.attempts(tmp_path, 2) == 2
    assert all(scaleout_tasks.attempts(tmp_path, v) >= 1 for v in (0, 1, 3))


def test_a_task_that_kills_every_worker_fails_alone_with_killed_worker(tmp_path):
    """Distributed gives up after ALLOWED_WORKER_DEATHS deaths (3) rather than retry forever."""
    jobs = [(str(tmp_path), 0, 0), (str(tmp_path), 5, 99), (str(tmp_path), 3, 0)]
    results = map_tasks(scaleout_tasks.square_dying, jobs, labels=["a", "killer", "c"],
                        workers=2)
    assert results[0] == 0 and results[2] == 9
    failure = results[1]
    assert isinstance(failure, TaskFailure)
    assert (failure.label, failure.error_type) == ("killer", "KilledWorker")
    assert scaleout_tasks.attempts(tmp_path, 5) == 4  # first run + 3 allowed failures


@pytest.mark.parametrize("mode", ["serial", "cluster"])
def test_a_task_that_raises_becomes_a_failure_and_the_others_succeed(mode, scheduler_address):
    where = {"serial": {}, "cluster": {"scheduler": scheduler_address}}[mode]
    results = map_tasks(scaleout_tasks.square_or_raise, [3, -2, 4], labels=["p", "n", "q"],
                        **where)
    assert results[0] == 9 and results[2] == 16
    assert results[1] == TaskFailure("n", "ValueError", "negative value -2")
    assert str(results[1]) == "n: ValueError: negative value -2"


def test_retries_rerun_a_task_that_raised_on_the_cluster(tmp_path, scheduler_address):
    once, never = tmp_path / "once", tmp_path / "never"
    once.mkdir()
    never.mkdir()
    assert map_tasks(scaleout_tasks.square_flaky, [(str(once), 7)], retries=1,
                     scheduler=scheduler_address) == [49]
    assert scaleout_tasks.attempts(once, 7) == 2
    [failure] = map_tasks(scaleout_tasks.square_flaky, [(str(never), 7)], retries=0,
                          scheduler=scheduler_address)
    assert isinstance(failure, TaskFailure) and failure.error_type == "OSError"
    assert "transient trouble" in failure.message


def test_only_one_task_per_worker_thread_is_out_at_a_time(scheduler_address):
    """The next task goes out when one completes, so a free worker always gets it; submitted
    all at once they would sit in workers' queues (and 8 long replicates once split 5/3)."""
    held = map_tasks(scaleout_tasks.tasks_on_scheduler, range(8), scheduler=scheduler_address)
    assert max(held) <= 2 and min(held) >= 1


def test_keys_carry_the_label(scheduler_address):
    keys = map_tasks(scaleout_tasks.current_task_key, [0, 0], labels=["replicate-r03", "sweep7"],
                     scheduler=scheduler_address)
    assert keys[0].startswith("replicate-r03-") and keys[1].startswith("sweep7-")
    assert keys[0] != keys[1]


@pytest.mark.parametrize("mode", ["serial", "cluster"])
def test_on_done_is_called_once_per_item_with_its_index(mode, scheduler_address):
    where = {"serial": {}, "cluster": {"scheduler": scheduler_address}}[mode]
    calls = []
    values = [5, -1, 0, 2, 8]
    results = map_tasks(scaleout_tasks.square_or_raise, values, labels=[f"v{v}" for v in values],
                        on_done=lambda *call: calls.append(call), **where)
    assert sorted(index for index, _, _ in calls) == list(range(len(values)))
    for index, label, result in calls:
        assert label == f"v{values[index]}"
        assert result == results[index]
    assert results == [25, TaskFailure("v-1", "ValueError", "negative value -1"), 0, 4, 64]


def test_default_labels_name_the_function_and_index():
    [failure] = map_tasks(scaleout_tasks.square_or_raise, [-3])
    assert failure.label == "square_or_raise[0]"


def test_no_items_start_no_cluster():
    assert map_tasks(scaleout_tasks.square_or_raise, [], workers=2) == []


@pytest.mark.parametrize("kwargs, message", [
    ({"workers": 0}, "workers must be a whole number >= 1, got 0"),
    ({"workers": 1.5}, "workers must be a whole number >= 1"),
    ({"workers": 2, "scheduler": "tcp://127.0.0.1:8786"}, "not both"),
    ({"scheduler": "127.0.0.1:8786"}, "scheduler must be an address like tcp://host:8786"),
    ({"scheduler": "http://lab:8786"}, "got 'http://lab:8786'"),
    ({"retries": -1}, "retries must be a whole number >= 0"),
    ({"labels": ["only one"]}, "1 labels for 2 items"),
])
def test_argument_errors_are_clear(kwargs, message):
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(".", r"\.")):
        map_tasks(scaleout_tasks.square_or_raise, [1, 2], **kwargs)


def test_an_unreachable_scheduler_is_named_quickly():
    with socket.socket() as probe:  # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        address = f"tcp://127.0.0.1:{probe.getsockname()[1]}"
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=f"cannot reach the Dask scheduler at {address}"):
        map_tasks(scaleout_tasks.square_or_raise, [1], scheduler=address, connect_timeout_s=1.0)
    assert time.perf_counter() - start < 10.0


def test_ctrl_c_while_local_workers_run_ends_with_one_line_and_leaves_no_worker(tmp_path):
    """A command interrupted while its tasks run on local Dask workers ends as any command does
    (one line, exit 130, no traceback), and the workers it started are gone."""
    import signal

    code = (
        "import argparse, sys; sys.path.insert(0, 'tests')\n"
        "import scaleout_tasks\n"
        "from pipeline.cli.common import run_handler\n"
        "from pipeline.scaleout import map_tasks\n"
        f"jobs = [({str(tmp_path)!r}, i) for i in range(4)]\n"
        "handler = lambda args: len(map_tasks(scaleout_tasks.mark_and_sleep, jobs, workers=2))\n"
        "sys.exit(run_handler(argparse.Namespace(command='dem', log_out=None), handler))\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=str(scaleout_tasks.Path(scaleout_tasks.__file__).parents[1]),
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while len(list(tmp_path.glob("pid-*"))) < 2 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    workers = {int(p.read_text()) for p in tmp_path.glob("pid-*")}
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode in (130, -signal.SIGINT), err
    assert err.splitlines()[-1] == "pipeline dem: interrupted; outputs are intact; rerun to continue", err
    assert "Traceback" not in err, err
    deadline = time.monotonic() + 30
    while any(psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE for pid in workers) \
            and time.monotonic() < deadline:
        time.sleep(0.2)
    assert not [pid for pid in workers if psutil.pid_exists(pid) and psutil.Process(pid).status() != psutil.STATUS_ZOMBIE]
