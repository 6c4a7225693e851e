"""What every ``pipeline`` command shares: exit codes, argument types, the stage summary, and
how a command runs (:func:`run_handler`: quiet third-party output, usage errors, Ctrl-C).

Exit codes (README, Commands): 0 all good, 1 some run failed, 2 usage error; 130 interrupted
(Ctrl-C; the shell's code for SIGINT).
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

EXIT_OK, EXIT_RUN_FAILED, EXIT_USAGE = 0, 1, 2
#: 128 + SIGINT, what a shell reports for a program ended by Ctrl-C
EXIT_INTERRUPTED = 128 + signal.SIGINT
#: OpenCV's own log level on the terminal: errors only (its warnings, such as the per-video
#: "BGR conversion turned OFF" of a grey-level read, are about its internals, not the data)
OPENCV_LOG_LEVEL = "ERROR"


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit 2 with a short message."""

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def existing_dir(text: str) -> Path:
    path = Path(text)
    if not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text!r} is not a folder")
    return path


def positive(text: str) -> float:
    value = float(text)
    if not value > 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return value


def non_negative(text: str) -> float:
    value = float(text)
    if not value >= 0 or not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def whole(text: str) -> int:
    """A whole number >= 1 (counts of workers, threads)."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be a whole number >= 1, got {text!r}")
    return value


def scheduler_address(text: str) -> str:
    """A Dask scheduler address (``tcp://host:8786``), checked where it is parsed."""
    from pipeline.scaleout import SCHEDULER_SCHEMES

    if not text.startswith(SCHEDULER_SCHEMES) or not text.split("://", 1)[1]:
        raise argparse.ArgumentTypeError(f"must be an address like tcp://host:8786 (schemes "
                                         f"{', '.join(SCHEDULER_SCHEMES)}), got {text!r}")
    return text


def add_scaleout_arguments(parser, what: str = "the DEM runs") -> None:
    """``--workers N`` | ``--scheduler ADDR``: where DEM work runs (docs/scaleout.md)."""
    where = parser.add_mutually_exclusive_group()
    where.add_argument("--workers", type=whole, default=None, metavar="N",
                       help=f"run {what} on N local Dask worker processes (default: in this process)")
    where.add_argument("--scheduler", type=scheduler_address, default=None, metavar="ADDR",
                       help=f"run {what} on a lab Dask cluster, e.g. tcp://host:8786 (docs/scaleout.md)")


def task_runner(args):
    """:func:`pipeline.scaleout.map_tasks` bound to ``args.workers`` / ``args.scheduler``."""
    import functools

    from pipeline.scaleout import map_tasks

    if getattr(args, "workers", None) is None and getattr(args, "scheduler", None) is None:
        return map_tasks
    return functools.partial(map_tasks, workers=args.workers, scheduler=args.scheduler)


def summary(stage: str, outcomes) -> int:
    """Print a stage's counts and its failed runs (stderr); the exit code they call for."""
    failed = [o for o in outcomes if o.failed]
    if not outcomes:  # not "0 done, 0 failed": nothing was there to do
        print(f"{stage}: no runs to process")
        return EXIT_OK
    counts = {s: sum(o.status == s for o in outcomes) for s in ("done", "skipped", "partial", "failed")}
    partial = f", {counts['partial']} partly done" if counts["partial"] else ""
    print(f"{stage}: {counts['done']} done, {counts['skipped']} unchanged (skipped){partial}, {counts['failed']} failed")
    for outcome in failed:
        label = "FAILED" if outcome.status == "failed" else "PARTLY DONE"
        print(f"  {label} {outcome.run_id}: {outcome.message}", file=sys.stderr)
    return EXIT_RUN_FAILED if failed else EXIT_OK


def quiet_third_parties() -> None:
    """Keep libraries' notes off the terminal: OpenCV logs errors only (unless OPENCV_LOG_LEVEL
    is set); Python warnings go to the day log (:func:`warnings_to_log`)."""
    os.environ.setdefault("OPENCV_LOG_LEVEL", OPENCV_LOG_LEVEL)  # read when cv2 loads (here and in workers)
    cv2 = sys.modules.get("cv2")
    if cv2 is not None:  # already loaded (a caller in the same process)
        level = getattr(cv2.utils.logging, f"LOG_LEVEL_{os.environ['OPENCV_LOG_LEVEL'].upper()}",
                        cv2.utils.logging.LOG_LEVEL_ERROR)
        cv2.utils.logging.setLogLevel(level)


@contextlib.contextmanager
def warnings_to_log(command: str, out_dir: Path | None) -> Iterator[None]:
    """During the block, Python warnings (scipy's convergence notes, ...) are appended to OUT's
    day log as ``warning`` lines instead of being printed; without an OUT they are dropped.
    Warning options given by the user (``-W``, ``PYTHONWARNINGS``) keep Python's behaviour."""
    with warnings.catch_warnings():
        if not sys.warnoptions:
            def to_log(message, category, filename, lineno, file=None, line=None):
                if out_dir is None or not Path(out_dir).is_dir():
                    return
                from pipeline.scheduled.logs import current_log

                with contextlib.suppress(OSError):  # a warning must never fail the command
                    current_log(out_dir).event(command, "-", "warning",
                                               f"{category.__name__}: {message} ({filename}:{lineno})")

            warnings.showwarning = to_log
        yield


def run_handler(args, handler: Callable[[argparse.Namespace], int]) -> int:
    """Run a command's handler as every command runs: third-party output quiet, a
    :class:`~pipeline.errors.UsageError` as one line and exit 2, Ctrl-C as one line
    (:data:`pipeline.errors.INTERRUPTED`), a day-log entry in OUT and exit 130."""
    from pipeline.errors import INTERRUPTED, UsageError

    command = getattr(args, "command", None) or "pipeline"
    out = getattr(args, "out", None)
    quiet_third_parties()
    try:
        with warnings_to_log(command, out):
            return handler(args)
    except UsageError as exc:
        print(f"pipeline {command}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        with _no_second_interrupt():
            if out is not None and command != "run" and Path(out).is_dir():  # `run` logs its own
                from pipeline.scheduled.logs import current_log

                with contextlib.suppress(OSError):
                    current_log(out).event(command, "-", "interrupted", INTERRUPTED)
            print(f"pipeline {command}: {INTERRUPTED}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED


@contextlib.contextmanager
def _no_second_interrupt() -> Iterator[None]:
    """Ignore Ctrl-C while the interrupted command says so (a second press must not cut it short)."""
    try:
        previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    except ValueError:  # not the main thread: signals cannot be set here
        yield
        return
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
