"""The day log of OUT: ``OUT/logs/pipeline-run-YYYY-MM-DD.log``, one file per UTC day, written by
``pipeline run`` and by every command that meets a warning, a crash or Ctrl-C.

Every line is one event, tab-separated, so that it reads well and splits with
``awk -F'\\t'`` or ``pandas.read_csv(sep="\\t", header=None)``::

    timestamp (UTC)           invocation            stage   subject      status  seconds  message
    2026-03-14T10:22:00.123Z  20260314T102200Z-4242  ingest  I20-C04-chk  done    1.42     3 logs, ...

``subject`` is a run id, or ``-`` for the stage or the invocation as a whole; ``seconds`` is
empty where it does not apply. Each invocation writes a ``run start`` line, one line per run and
stage, a ``summary`` line per stage and a ``run summary`` line at the end (a process killed
before the end has none: the next invocation's ``lock taken-over`` line names it).

Files are only ever appended to (``O_APPEND``, one ``write`` per line, so lines of processes
writing at the same moment never interleave and a kill never leaves half a line) and never
rotated, truncated or deleted by the pipeline: no earlier line is lost. A file per day keeps
each file small; prune old days yourself if you must (``find OUT/logs -name '*.log' -mtime +365``).
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path

LOG_DIR = "logs"
LOG_PREFIX = "pipeline-run-"


def utc_stamp(moment: datetime | None = None) -> str:
    """``2026-03-14T10:22:00.123Z``."""
    moment = moment or datetime.now(UTC)
    return moment.isoformat(timespec="milliseconds").replace("+00:00", "Z")


def invocation_id(moment: datetime | None = None, pid: int | None = None) -> str:
    """An id for one ``pipeline run`` invocation: ``20260314T102200Z-4242``."""
    moment = moment or datetime.now(UTC)
    return f"{moment:%Y%m%dT%H%M%SZ}-{os.getpid() if pid is None else pid}"


def _clean(text: object) -> str:
    return " ".join(str(text).split())  # no tab or newline inside a field


def log_path(out_dir: Path, moment: datetime | None = None) -> Path:
    """The day's log file of an output folder."""
    moment = moment or datetime.now(UTC)
    return Path(out_dir) / LOG_DIR / f"{LOG_PREFIX}{moment:%Y-%m-%d}.log"


def log_files(out_dir: Path) -> list[Path]:
    """Every log file of an output folder, oldest first."""
    return sorted((Path(out_dir) / LOG_DIR).glob(f"{LOG_PREFIX}*.log"))


class RunLog:
    """Appends event lines to the day's log file of ``OUT`` (module docstring).

    Parameters
    ----------
    out_dir : Path
        The output folder; ``OUT/logs`` is created when the first line is written.
    invocation : str, optional
        This invocation's id (default: :func:`invocation_id`).
    """

    def __init__(self, out_dir: Path, invocation: str | None = None):
        self.out_dir = Path(out_dir)
        self.invocation = invocation or invocation_id()

    def event(self, stage: str, subject: str, status: str, message: str = "",
              seconds: float | None = None) -> str:
        """Append one line; returns it (without the newline).

        Parameters
        ----------
        stage : str
            ``run``, ``lock``, ``ingest``, ``reduce``, ``report``, ...
        subject : str
            A run id, or ``-``.
        status : str
            ``done``, ``skipped``, ``partial``, ``failed``, ``start``, ``summary``, ...
        message : str
        seconds : float, optional
        """
        now = datetime.now(UTC)
        fields = [utc_stamp(now), self.invocation, stage, subject or "-", status,
                  "" if seconds is None else f"{seconds:.2f}", message]
        line = "\t".join(_clean(f) for f in fields)
        path = log_path(self.out_dir, now)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, (line + "\n").encode("utf-8"))
        finally:
            os.close(fd)
        return line

    def outcome(self, stage: str, outcome) -> str:
        """Log a :class:`~pipeline.ingest.campaign.RunOutcome` of a stage."""
        return self.event(stage, outcome.run_id, outcome.status, outcome.message, outcome.seconds)


#: The log of the invocation in progress (set by :func:`active`), so that what a stage records
#: on its own (a traceback, a warning) carries that invocation's id.
_ACTIVE: RunLog | None = None


@contextlib.contextmanager
def active(log: RunLog) -> Iterator[RunLog]:
    """Make ``log`` the one :func:`current_log` returns for its OUT during the block."""
    global _ACTIVE
    previous, _ACTIVE = _ACTIVE, log
    try:
        yield log
    finally:
        _ACTIVE = previous


def current_log(out_dir: Path) -> RunLog:
    """The active log when it is OUT's, else a new one for OUT (a new invocation id)."""
    if _ACTIVE is not None and _ACTIVE.out_dir.resolve() == Path(out_dir).resolve():
        return _ACTIVE
    return RunLog(out_dir)
