"""The lock on an output folder: one ``pipeline run`` at a time writes to ``OUT``.

Design
------
``OUT/pipeline-run.lock`` is a small file that is created once and never deleted. Mutual
exclusion comes from an exclusive :func:`fcntl.flock` on it, which the kernel drops when the
holder exits in any way, ``kill -9`` included: a killed holder can never block later runs, a
takeover cannot race (two waiters cannot both win, as they can when a pid file is removed and
re-created), and a recycled pid cannot fake a live holder.

The file's *content* names the holder for people and messages: one JSON line with ``pid``,
``host``, ``started_utc``, ``invocation`` and ``command``. The holder writes it after taking the
lock and empties the file when it releases the lock cleanly. So a process that takes the lock
and finds a holder named in the file knows the previous holder died without releasing it (its
pid is then checked, and is not alive when the holder was on this host): it reports that
*stale lock* (:attr:`RunLock.stale`, a log line) and takes over. A process that cannot take
the lock reads the content to say who holds it (:class:`LockHeld`).

A forked child (the report draws its figures in forked processes) would share the locked file
and so keep the lock after its parent is killed; the child closes its copy at once
(:func:`os.register_at_fork`), which leaves the parent's lock as it is.

Do not delete the lock file by hand: an empty file means "free"; deleting it while a run
holds it would let a second run lock a new file beside the first.

Requires a POSIX system (``fcntl``) and, for an ``OUT`` on a network share, a file system
whose locks work across hosts (NFSv4 does).
"""
from __future__ import annotations

import errno
import fcntl
import json
import os
import socket
import sys
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass
from datetime import UTC, datetime
from pathlib import Path

#: The lock file, inside OUT.
LOCK_NAME = "pipeline-run.lock"
_HELD_FDS: set[int] = set()  # descriptors of locks this process holds


def _close_in_child() -> None:
    """In a forked child: drop the inherited lock descriptors (a close does not unlock the parent's)."""
    for fd in list(_HELD_FDS):
        try:
            os.close(fd)
        except OSError:
            pass
    _HELD_FDS.clear()


os.register_at_fork(after_in_child=_close_in_child)
#: Seconds between attempts while waiting for a held lock.
POLL_S = 0.2


@dataclass(frozen=True)
class Holder:
    """Who holds (or last held) a lock: what the lock file says."""

    pid: int
    host: str
    started_utc: str
    invocation: str = ""
    command: str = ""

    def text(self) -> str:
        """``pid 4242 on host lab-pc since 2026-03-14T10:22:00Z (invocation ...)``."""
        extra = f" (invocation {self.invocation})" if self.invocation else ""
        return f"pid {self.pid} on host {self.host} since {self.started_utc}{extra}"

    def alive(self) -> bool | None:
        """Whether the holder's process still runs: True/False on this host, None elsewhere."""
        if self.host != socket.gethostname():
            return None
        return pid_alive(self.pid)


class LockHeld(RuntimeError):
    """Another process holds the lock on OUT (after waiting, if asked to)."""

    def __init__(self, path: Path, holder: Holder | None, waited_s: float):
        self.path, self.holder, self.waited_s = Path(path), holder, waited_s
        who = holder.text() if holder else "a process that has not yet written its name"
        waited = f" after waiting {waited_s:.0f} s" if waited_s > 0 else ""
        super().__init__(f"{self.path.parent} is in use by another `pipeline run`: {who}{waited} "
                         f"(lock file {self.path})")


def pid_alive(pid: int) -> bool:
    """Whether a process with this pid runs on this host."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # it exists, under another user
        return True
    return True


def _parse(text: str) -> Holder | None:
    try:
        data = json.loads(text)
        return Holder(int(data["pid"]), str(data["host"]), str(data["started_utc"]),
                      str(data.get("invocation", "")), str(data.get("command", "")))
    except (ValueError, KeyError, TypeError):
        return None


def read_holder(path: Path) -> Holder | None:
    """The holder named in a lock file, or None (no file, empty, or unreadable content)."""
    try:
        return _parse(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError):
        return None


class RunLock:
    """An exclusive lock on an output folder (module docstring).

    Parameters
    ----------
    out_dir : Path
        The output folder; created if absent.
    invocation : str
        An id of this invocation, written into the lock file.
    command : str
        The command line, written into the lock file.

    Attributes
    ----------
    stale : Holder or None
        After :meth:`acquire`: the earlier holder that died holding the lock, if any.
    holder : Holder
        This process, as written into the lock file.

    Examples
    --------
    >>> with RunLock(out) as lock:  # doctest: +SKIP
    ...     if lock.stale:
    ...         print("took over from", lock.stale.text())
    """

    def __init__(self, out_dir: Path, invocation: str = "", command: str = ""):
        self.path = Path(out_dir) / LOCK_NAME
        self.holder = Holder(os.getpid(), socket.gethostname(),
                             datetime.now(UTC).isoformat(timespec="seconds").replace("+00:00", "Z"),
                             invocation, command or " ".join(sys.argv))
        self.stale: Holder | None = None
        self._fd: int | None = None

    def acquire(self, wait_s: float = 0.0, on_wait: Callable[[Holder | None], None] | None = None) -> RunLock:
        """Take the lock, waiting up to ``wait_s`` seconds for a holder to finish.

        Parameters
        ----------
        wait_s : float
            0 (default): give up at once when the lock is held.
        on_wait : callable, optional
            Called once with the current holder when the lock is held and we start waiting.

        Returns
        -------
        RunLock
            self, holding the lock.

        Raises
        ------
        LockHeld
            The lock is still held after ``wait_s`` seconds.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
        start = time.monotonic()
        told = False
        try:
            while True:
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except OSError as exc:
                    if exc.errno not in (errno.EWOULDBLOCK, errno.EAGAIN, errno.EACCES):
                        raise
                waited = time.monotonic() - start
                if waited >= wait_s:
                    raise LockHeld(self.path, read_holder(self.path), waited)
                if not told and on_wait is not None:
                    on_wait(read_holder(self.path))
                    told = True
                time.sleep(min(POLL_S, max(wait_s - waited, 0.0)))
        except BaseException:
            os.close(fd)
            raise
        self._fd = fd
        _HELD_FDS.add(fd)
        previous = _parse(os.pread(fd, 4096, 0).decode("utf-8", "replace"))
        self.stale = previous if previous is not None and previous.pid != os.getpid() else None
        self._write(json.dumps(asdict(self.holder), sort_keys=True) + "\n")
        return self

    def _write(self, text: str) -> None:
        os.ftruncate(self._fd, 0)
        os.pwrite(self._fd, text.encode("utf-8"), 0)

    def release(self) -> None:
        """Empty the lock file (a clean release) and drop the lock."""
        if self._fd is None:
            return
        try:
            self._write("")
        finally:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            _HELD_FDS.discard(self._fd)
            os.close(self._fd)
            self._fd = None

    @property
    def held(self) -> bool:
        """Whether this object holds the lock."""
        return self._fd is not None

    def __enter__(self) -> RunLock:
        return self if self.held else self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()
