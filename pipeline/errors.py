"""Errors that name the file and the field at fault.

Every bad input (corrupt file, missing channel, wrong unit, manifest error) is reported as an
:class:`InputError` so the CLI can print one clear line per failed run and go on with the others.
:func:`isolated` is how every stage runs one run: whatever goes wrong (a bad input, an OS error,
a defect of the pipeline) fails that run alone with one line; a defect's traceback is kept in
``OUT/logs``. :class:`UsageError` is for what stops a whole command (exit 2).
"""
from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

T = TypeVar("T")


class InputError(Exception):
    """A raw input cannot be used as it is.

    Parameters
    ----------
    file : str or Path
        The file at fault (as the user knows it: a path relative to the campaign when possible).
    field : str
        Where in the file: a manifest field path (``sensors[2].unit``), a channel or column
        name, a header key (``Delta_X``), or ``""`` for the file as a whole.
    message : str
        What is wrong and, where possible, what was expected.
    """

    def __init__(self, file: str | Path, field: str, message: str):
        self.file = str(file)
        self.field = field
        self.message = message
        super().__init__(str(self))

    def __str__(self) -> str:
        where = f"{self.file}: {self.field}" if self.field else self.file
        return f"{where}: {self.message}"


class ManifestError(InputError):
    """A run.toml or campaign.toml is invalid (schema, paths, cross-references)."""


class UsageError(Exception):
    """The command cannot do anything as asked (a campaign folder without run folders, an OUT
    that cannot be written): the CLI prints the message on one line and exits 2."""


def os_error_text(exc: OSError) -> str:
    """An OS error as ``<path>: <reason>`` (permission denied, name too long, disk full, ...)."""
    if exc.filename is None:  # h5py and sockets say what went wrong in their message
        return str(exc) or type(exc).__name__
    reason = exc.strerror or str(exc)
    where = f"{exc.filename} -> {exc.filename2}" if exc.filename2 is not None else str(exc.filename)
    return f"{where}: {reason}"


def internal_error(exc: BaseException, *, stage: str, run_id: str, out_dir: Path | None) -> str:
    """Record an unexpected exception of one run and return its one-line message.

    The traceback is written to ``OUT/logs/<run_id>-<stage>-traceback.txt`` (``<stage>-traceback.txt``
    for a stage as a whole; replaced by a later failure of the same run and stage) and, as one line, to the day log of OUT
    (:mod:`pipeline.day_log`). The message names that file, so a user can send it.
    """
    import traceback

    text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
    message = f"internal error: {type(exc).__name__}: {exc}"
    if out_dir is None:
        return message
    from pipeline.day_log import LOG_DIR, current_log

    name = stage if run_id in ("", "-") else f"{run_id}-{stage}"  # "-": the stage as a whole
    safe = "".join(c if c.isalnum() or c in "._-" else "_" for c in name)[:200]
    path = Path(out_dir) / LOG_DIR / f"{safe}-traceback.txt"
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(f"{stage} {run_id}: {message}\n\n{text}", encoding="utf-8")
        current_log(out_dir).event(stage, run_id, "traceback", " | ".join(text.strip().splitlines()))
    except OSError as write_error:  # OUT itself is failing: the message must still get out
        return f"{message} (traceback not saved: {os_error_text(write_error)})"
    return f"{message} (traceback in {path})"


def isolated(func: Callable[[], T], *, stage: str, run_id: str, out_dir: Path | None) -> tuple[T | None, str]:
    """Run one run's work so that no failure of it can stop the other runs.

    Returns ``(value, "")`` on success, else ``(None, message)``: an :class:`InputError` as it
    reads, an :class:`OSError` as ``<path>: <reason>``, any other exception as
    :func:`internal_error` (traceback saved beside OUT). A :class:`UsageError`,
    ``KeyboardInterrupt`` and ``SystemExit`` are not caught: they end the command.

    Every stage (ingest, video analysis, reduce, the DEM replicate, the scheduled job's stages)
    runs each run through this one function.
    """
    stop_if_interrupted()
    try:
        value = func()
        stop_if_interrupted()
        return value, ""
    except UsageError:  # nothing of the command can go on (OUT cannot be written)
        raise
    except InputError as exc:
        return None, str(exc)
    except OSError as exc:
        return None, os_error_text(exc)
    except Exception as exc:  # noqa: BLE001 - the whole point: one run's failure is that run's alone
        return None, internal_error(exc, stage=stage, run_id=run_id, out_dir=out_dir)


class _Interrupt:
    pending = False


def on_interrupt(signum, frame) -> None:
    """SIGINT handler: Python's own (raise :class:`KeyboardInterrupt`), and remembered.

    CPython prints and drops an exception raised inside a finalizer or a weakref callback
    ("Exception ignored in ..."); a Ctrl-C that lands there during a garbage collection would be
    lost and the command would run to its end. Remembered, it is raised again by
    :func:`stop_if_interrupted` at the next run boundary (:func:`isolated` checks before and
    after each run)."""
    _Interrupt.pending = True
    raise KeyboardInterrupt


def stop_if_interrupted() -> None:
    """Raise :class:`KeyboardInterrupt` when a Ctrl-C came (:func:`on_interrupt`) and was dropped."""
    if _Interrupt.pending:
        raise KeyboardInterrupt


def interrupt_handled() -> None:
    """The command has answered the Ctrl-C: forget it."""
    _Interrupt.pending = False


#: What a command interrupted by Ctrl-C says (on one line) and logs: every output is written to
#: a temporary and renamed into place, and every stage is incremental.
INTERRUPTED = "interrupted; outputs are intact; rerun to continue"
