"""The lock on OUT: exclusive, names its holder, waits, takes over stale locks."""
from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import threading
import time

import pytest

from pipeline.scheduled.lock import LOCK_NAME, Holder, LockHeld, RunLock, read_holder


def _dead_pid() -> int:
    proc = subprocess.Popen([sys.executable, "-c", "pass"])
    proc.wait()
    return proc.pid


def test_lock_writes_holder_and_release_empties_the_file(tmp_path):
    lock = RunLock(tmp_path / "out", invocation="inv-1", command="pipeline run c --out out")
    with lock.acquire():
        holder = read_holder(tmp_path / "out" / LOCK_NAME)
        assert holder == lock.holder
        assert holder.pid == os.getpid() and holder.host == socket.gethostname()
        assert holder.started_utc.endswith("Z") and holder.invocation == "inv-1"
        assert lock.stale is None
    assert (tmp_path / "out" / LOCK_NAME).read_text() == ""  # clean release
    assert read_holder(tmp_path / "out" / LOCK_NAME) is None


def test_second_lock_fails_at_once_naming_the_holder(tmp_path):
    with RunLock(tmp_path, invocation="first").acquire():
        start = time.monotonic()
        with pytest.raises(LockHeld) as info:
            RunLock(tmp_path).acquire(wait_s=0)
        assert time.monotonic() - start < 0.5
    message = str(info.value)
    assert f"pid {os.getpid()}" in message and socket.gethostname() in message and "since" in message
    assert info.value.holder.invocation == "first"


def test_waiting_lock_gets_it_when_the_holder_finishes(tmp_path):
    first = RunLock(tmp_path).acquire()
    threading.Timer(0.4, first.release).start()
    told = []
    second = RunLock(tmp_path).acquire(wait_s=10, on_wait=told.append)
    try:
        assert second.held and told == [first.holder] and second.stale is None
    finally:
        second.release()


def test_waiting_lock_gives_up_after_wait_seconds(tmp_path):
    with RunLock(tmp_path).acquire():
        start = time.monotonic()
        with pytest.raises(LockHeld) as info:
            RunLock(tmp_path).acquire(wait_s=0.5)
        assert 0.5 <= time.monotonic() - start < 2.0
    assert "after waiting" in str(info.value)


def test_stale_lock_of_a_dead_process_is_taken_over(tmp_path):
    dead = Holder(_dead_pid(), socket.gethostname(), "2026-03-14T10:22:00Z", "old-inv", "pipeline run")
    (tmp_path / LOCK_NAME).write_text(json.dumps(dead.__dict__) + "\n")
    assert dead.alive() is False
    with RunLock(tmp_path).acquire() as lock:
        assert lock.stale == dead
        assert read_holder(tmp_path / LOCK_NAME).pid == os.getpid()


def test_lock_of_a_killed_holder_is_free(tmp_path):
    """A holder killed with SIGKILL leaves its name in the file but never blocks the next run."""
    code = ("import sys, time; from pipeline.scheduled.lock import RunLock; "
            f"RunLock({str(tmp_path)!r}).acquire(); print('held', flush=True); time.sleep(60)")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout.readline().strip() == "held"
        with pytest.raises(LockHeld):
            RunLock(tmp_path).acquire()
    finally:
        proc.kill()
        proc.wait()
    with RunLock(tmp_path).acquire() as lock:
        assert lock.stale is not None and lock.stale.pid == proc.pid and lock.stale.alive() is False


def test_unreadable_lock_content_is_not_a_holder(tmp_path):
    (tmp_path / LOCK_NAME).write_text('{"pid": 12')  # half a line
    with RunLock(tmp_path).acquire() as lock:
        assert lock.stale is None


def test_a_forked_child_of_a_killed_holder_does_not_keep_the_lock(tmp_path):
    """The report draws figures in forked processes: when the holder is killed, a child still
    running must not hold OUT (it shares the locked file, and flock is per shared file)."""
    import signal

    holder = subprocess.Popen([sys.executable, "-c", (
        "import os, time; from pipeline.scheduled.lock import RunLock; "
        f"lock = RunLock({str(tmp_path)!r}, 'killed').acquire(); "
        "child = os.fork()\n"
        "if child == 0:\n    time.sleep(30); os._exit(0)\n"
        "print(child, flush=True); time.sleep(60)")], stdout=subprocess.PIPE, text=True)
    child = int(holder.stdout.readline())
    try:
        holder.send_signal(signal.SIGKILL)
        holder.wait(timeout=30)
        os.kill(child, 0)  # the child is alive...
        # ...and the lock is free once the child has run at all (it closes its copy first thing;
        # on a loaded machine it may not have been scheduled yet when its parent dies)
        lock = RunLock(tmp_path, "next").acquire(wait_s=20)
        assert lock.stale is not None and lock.stale.invocation == "killed"
        lock.release()
    finally:
        os.kill(child, signal.SIGKILL)
