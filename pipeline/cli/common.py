"""What every ``pipeline`` command shares: exit codes, the parser class, argument types, the
DEM work options, the stage summary, the aligned table printer, and how a command runs
(:func:`run_handler`: quiet third-party output, usage errors, Ctrl-C).

Exit codes (README, Commands): 0 all good, 1 some run failed, 2 usage error, 3 OUT is locked by
another ``pipeline run``; 130 interrupted (Ctrl-C; the shell's code for SIGINT).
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
#: another ``pipeline run`` holds the lock on OUT
EXIT_LOCKED = 3
#: 128 + SIGINT, what a shell reports for a program ended by Ctrl-C
EXIT_INTERRUPTED = 128 + signal.SIGINT
#: OpenCV's own log level on the terminal: errors only (its warnings, such as the per-video
#: "BGR conversion turned OFF" of a grey-level read, are about its internals, not the data)
OPENCV_LOG_LEVEL = "ERROR"


#: Most values one value-list option (:func:`value_list`) may stand for.
MAX_VALUES = 1_000_000
#: How :func:`format_table` shows a missing number (NaN, None).
MISSING = "—"


class Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors exit 2 with a short message.

    Two additions to :class:`argparse.ArgumentParser`, both keyword arguments:

    ``arguments``
        A function ``arguments(parser)`` that adds the parser's arguments, called the first
        time the parser parses or prints its help or usage. A subcommand whose defaults come
        from a heavy module (``pipeline dem convergence``) is registered without importing it,
        so that every other command starts as fast.
    ``default_subcommand``
        The subcommand meant when the first argument names none of the parser's subcommands
        (and is not ``-h``/``--help``): ``pipeline dem OUT`` is ``pipeline dem run OUT``. A
        first argument that names a subcommand is that subcommand, even when a folder of that
        name exists; should its arguments then be wrong, the error says how to give the folder
        (``pipeline dem run sweep``).
    """

    def __init__(self, *args, arguments: Callable[[Parser], None] | None = None,
                 default_subcommand: str | None = None, **kwargs):
        super().__init__(*args, **kwargs)
        self.pending_arguments = arguments
        self.default_subcommand = default_subcommand
        self.subcommands: argparse.Action | None = None
        #: a line after a usage error, set by the parent (a folder named like this subcommand)
        self.hint: str | None = None

    def add_subparsers(self, **kwargs):
        self.subcommands = super().add_subparsers(**kwargs)
        return self.subcommands

    def complete(self) -> None:
        """Add the arguments given as ``arguments`` (once)."""
        if self.pending_arguments is not None:
            arguments, self.pending_arguments = self.pending_arguments, None
            arguments(self)

    def parse_known_args(self, args=None, namespace=None):
        self.complete()
        if self.default_subcommand is not None and self.subcommands is not None:
            args = list(sys.argv[1:] if args is None else args)
            if not args or (args[0] not in self.subcommands.choices and args[0] not in ("-h", "--help")):
                args.insert(0, self.default_subcommand)
            elif args[0] in self.subcommands.choices and Path(args[0]).is_dir():
                self.subcommands.choices[args[0]].hint = (
                    f"note: {args[0]!r} is taken as the subcommand; for the folder {args[0]}: "
                    f"{self.prog} {self.default_subcommand} {args[0]}")
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self.complete()
        return super().format_usage()

    def format_help(self) -> str:
        self.complete()
        return super().format_help()

    def error(self, message: str):
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n" + (f"{self.hint}\n" if self.hint else ""))


def no_subcommand(parser: argparse.ArgumentParser, file=None) -> int:
    """The handler of a command given without its subcommand: its help (on ``file``, default
    stdout) and exit 2."""
    parser.print_help(file)
    return EXIT_USAGE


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


def run_files_or_say(command: str, out) -> list:
    """The run files of OUT; when there are none, says so (as ``pipeline COMMAND``) and returns []."""
    from pipeline.stages import run_files

    paths = run_files(out)
    if not paths:
        print(f"pipeline {command}: no run files in {Path(out) / 'runs'} (run `pipeline ingest` first)",
              file=sys.stderr)
    return paths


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


def particle_scale(text: str) -> float:
    """A particle-count scale in (0, 1]."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be a number in (0, 1], got {text!r}") from None
    if not 0.0 < value <= 1.0:
        raise argparse.ArgumentTypeError(f"must be in (0, 1], got {text!r}")
    return value


def parse_values(text: str, name: str, low: float, high: float = math.inf,
                 low_open: bool = False) -> list[float]:
    """Comma-separated numbers or inclusive ranges start:stop:step, checked against a domain
    (``name`` says which option in the message)."""
    values: list[float] = []
    for item in text.split(","):
        try:
            parts = [float(p) for p in item.split(":")]
        except ValueError:
            raise argparse.ArgumentTypeError(
                f"expected a number, a comma list (1,2,4) or a range start:stop:step "
                f"(0.5:8:0.5), got {text!r}") from None
        if len(parts) == 1:
            values += parts
            continue
        if len(parts) != 3:
            raise argparse.ArgumentTypeError(f"a range is start:stop:step, got {item!r}")
        start, stop, step = parts
        if not all(math.isfinite(v) for v in parts):
            raise argparse.ArgumentTypeError(f"range bounds must be finite, got {item!r}")
        if step <= 0 or stop < start:
            raise argparse.ArgumentTypeError(
                f"a range start:stop:step needs step > 0 and stop >= start, got {item!r}")
        count = math.floor((stop - start) / step + 1e-9) + 1  # stop included within rounding
        if len(values) + count > MAX_VALUES:
            raise argparse.ArgumentTypeError(f"{text!r} has more than {MAX_VALUES} values")
        values += [start + i * step for i in range(count)]
    bad = [v for v in values if not (v > low if low_open else v >= low) or not v <= high]
    if bad:
        domain = f"{'>' if low_open else '>='} {low:g}" + (f" and <= {high:g}" if math.isfinite(high) else "")
        raise argparse.ArgumentTypeError(f"{name} must be {domain}, got {bad[0]:g}")
    return values


def value_list(name: str, low: float, high: float = math.inf, low_open: bool = False):
    """Argument type: a number, a comma list (1,2,4) or a range start:stop:step, or a comma list
    of both (:func:`parse_values`), each value in [low, high] ((low, high] with ``low_open``)."""
    def parse(text: str) -> list[float]:
        return parse_values(text, name, low, high, low_open)
    parse.__name__ = name  # argparse names the type in its messages
    return parse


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


def format_table(table, columns=None, digits: int = 4) -> str:
    """An aligned text table of a DataFrame's ``columns`` (default all; those it lacks are left
    out), right-aligned under their names: numbers to ``digits`` significant digits, NaN and
    None as '—', infinities as '∞' / '-∞', anything else as its text."""
    def cell(value) -> str:
        if isinstance(value, float | int) and not isinstance(value, bool):
            if isinstance(value, float) and math.isnan(value):
                return MISSING
            if isinstance(value, float) and math.isinf(value):
                return "∞" if value > 0 else "-∞"
            return f"{value:.{digits}g}"
        return str(value) if value == value and value is not None else MISSING

    columns = list(table.columns) if columns is None else [c for c in columns if c in table]
    rows = [[cell(v) for v in record] for record in table[columns].itertuples(index=False)]
    widths = [max([len(c)] + [len(r[i]) for r in rows]) for i, c in enumerate(columns)]
    lines = ["  ".join(c.rjust(w) for c, w in zip(columns, widths, strict=True))]
    lines += ["  ".join(v.rjust(w) for v, w in zip(r, widths, strict=True)) for r in rows]
    return "\n".join(lines)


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
                from pipeline.day_log import current_log

                with contextlib.suppress(OSError):  # a warning must never fail the command
                    current_log(out_dir).event(command, "-", "warning",
                                               f"{category.__name__}: {message} ({filename}:{lineno})")

            warnings.showwarning = to_log
        yield


def run_handler(args, handler: Callable[[argparse.Namespace], int]) -> int:
    """Run a command's handler as every command runs: third-party output quiet, a
    :class:`~pipeline.errors.UsageError` as one line and exit 2, Ctrl-C as one line
    (:data:`pipeline.errors.INTERRUPTED`), a day-log entry in OUT and exit 130.

    OUT is ``args.log_out`` when the command sets it (``None``: no day log, as the DEM studies,
    whose ``--out`` may be any folder), else ``args.out``."""
    from pipeline.errors import INTERRUPTED, UsageError, interrupt_handled, stop_if_interrupted

    command = getattr(args, "command", None) or "pipeline"
    out = getattr(args, "log_out", getattr(args, "out", None))
    quiet_third_parties()
    try:
        with warnings_to_log(command, out), _interrupts_remembered():
            code = handler(args)
            stop_if_interrupted()  # a Ctrl-C dropped where no run boundary came after it
            return code
    except UsageError as exc:
        print(f"pipeline {command}: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        interrupt_handled()
        with _no_second_interrupt():
            if out is not None and command != "run" and Path(out).is_dir():  # `run` logs its own
                from pipeline.day_log import current_log

                with contextlib.suppress(OSError):
                    current_log(out).event(command, "-", "interrupted", INTERRUPTED)
            print(f"pipeline {command}: {INTERRUPTED}", file=sys.stderr, flush=True)
        return EXIT_INTERRUPTED


@contextlib.contextmanager
def _interrupts_remembered() -> Iterator[None]:
    """During the block, Ctrl-C is handled by :func:`pipeline.errors.on_interrupt` (so that one
    landing in a finalizer is not lost) and the "Exception ignored" report of such a drop is
    not printed (the interrupt is raised again at the next run boundary). Left alone where
    Ctrl-C is ignored (a job started in the background) or outside the main thread."""
    from pipeline.errors import on_interrupt

    previous_hook = sys.unraisablehook

    def hook(unraisable) -> None:
        if not isinstance(unraisable.exc_value, KeyboardInterrupt):
            previous_hook(unraisable)

    replace = signal.getsignal(signal.SIGINT) is signal.default_int_handler
    try:
        if replace:
            signal.signal(signal.SIGINT, on_interrupt)
    except ValueError:  # not the main thread
        replace = False
    sys.unraisablehook = hook
    try:
        yield
    finally:
        sys.unraisablehook = previous_hook
        if replace:
            signal.signal(signal.SIGINT, signal.default_int_handler)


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
