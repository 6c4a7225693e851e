"""The fuzz harness: mutated seeds run through the targets under a time and memory limit.

Each case is (seed, mutator, case seed). Cases run in worker processes (forked, so the
readers are imported once) that each hold a memory limit (``RLIMIT_AS``: the worker's size
at start plus :data:`MEMORY_LIMIT_BYTES`) and give every case :data:`TIME_LIMIT_S` of CPU
time (``RLIMIT_CPU``, reset before each case: the kernel ends a worker that spins past it).
CPU time, not wall time, because the machine may be shared: a niced worker on a busy machine
gets little of it. The parent also gives every case :data:`WALL_LIMIT_S` of wall time (a case
blocked without spinning), and replaces a worker that overruns or dies. Outcomes:

``ok``           the target returned and its result met the invariants (and, after a
                 preserving mutation, equals the seed's read);
``input_error``  a clean :class:`~pipeline.errors.InputError`;
``invalid``      a read that broke an invariant, or a preserving mutation read differently;
``crash``        any other exception, or the worker died (signal);
``hang``         over the CPU or the wall-time limit;
``memory``       ``MemoryError`` under the memory limit.

The last four are failures. :func:`run` returns the counts per target and outcome, and one
example per failure *class* (outcome, exception type and the innermost frame of the pipeline
in its traceback), with the case's bytes to reproduce it.
"""
from __future__ import annotations

import faulthandler
import math
import multiprocessing as mp
import multiprocessing.connection
import os
import re
import resource
import shutil
import signal
import tempfile
import time
import traceback
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from fuzz.mutators import FOR_TARGET, PRESERVING
from fuzz.seeds import Seed
from fuzz.targets import EXTRA_TARGETS, TARGETS, Invalid, fingerprint
from pipeline.errors import InputError

OUTCOMES = ("ok", "input_error", "invalid", "crash", "hang", "memory")
FAILURES = ("invalid", "crash", "hang", "memory")
#: CPU time a case may take, s (a seed reads in milliseconds).
TIME_LIMIT_S = 10
#: Wall time a case may take, s: a backstop for a case blocked without using CPU, generous for
#: a niced worker on a loaded machine.
WALL_LIMIT_S = 600.0
#: Address space a case may add to the warmed-up worker, bytes.
MEMORY_LIMIT_BYTES = 1 << 30


@dataclass
class Case:
    seed_index: int
    mutator: str
    rng_seed: int


@dataclass
class Failure:
    outcome: str
    site: str  # exception type and innermost pipeline frame: the failure's class
    message: str
    target: str
    seed: str
    mutator: str
    rng_seed: int
    data: bytes = field(repr=False)


@dataclass
class Report:
    counts: Counter = field(default_factory=Counter)  # (target, outcome) -> n
    failures: dict[str, Failure] = field(default_factory=dict)  # site -> first example
    n_cases: int = 0
    seconds: float = 0.0

    def failed(self) -> int:
        return sum(n for (_, outcome), n in self.counts.items() if outcome in FAILURES)

    def table(self) -> str:
        targets = sorted({t for t, _ in self.counts})
        width = max(len("format"), *map(len, targets)) + 2
        lines = [f"{'format':<{width}}" + "".join(f"{o:>12}" for o in OUTCOMES) + f"{'total':>9}"]
        for t in targets:
            row = [self.counts[(t, o)] for o in OUTCOMES]
            lines.append(f"{t:<{width}}" + "".join(f"{n:>12}" for n in row) + f"{sum(row):>9}")
        return "\n".join(lines)


def make_cases(seeds: list[Seed], n: int, seed: int) -> list[Case]:
    """``n`` cases drawn evenly over the targets, then over their seeds and mutators."""
    rng = np.random.default_rng(seed)
    by_target: dict[str, list[int]] = {}
    for i, s in enumerate(seeds):
        by_target.setdefault(s.target, []).append(i)
    targets = sorted(by_target)
    cases = []
    for k in range(n):
        name = targets[k % len(targets)]
        index = by_target[name][int(rng.integers(len(by_target[name])))]
        mutators = FOR_TARGET[name]
        mutator = mutators[int(rng.integers(len(mutators)))]
        cases.append(Case(index, mutator.__name__, int(rng.integers(2**63))))
    return cases


def mutate(seeds: list[Seed], case: Case) -> bytes:
    seed = seeds[case.seed_index]
    mutator = _mutators()[case.mutator]
    return mutator(np.random.default_rng(case.rng_seed), seed.data)


def _mutators() -> dict:
    return {m.__name__: m for ms in FOR_TARGET.values() for m in ms}  # name -> mutator


def run(seeds: list[Seed], cases: list[Case], *, workers: int = 2,
        time_limit_s: int = TIME_LIMIT_S, wall_limit_s: float = WALL_LIMIT_S,
        warm_up: bool = True, max_seconds: float | None = None, progress=None) -> Report:
    """Run ``cases`` on ``workers`` processes; see the module docstring. With ``max_seconds``
    no case is started after that long from the first (``Report.n_cases`` then counts the
    cases run).

    With ``warm_up`` the seeds are first read here, in the parent: their reads anchor the
    preserving mutations, and the workers forked afterwards start with every reader imported.
    """
    report = Report(n_cases=len(cases))
    start = time.monotonic()
    context = mp.get_context("fork")
    seed_reads = _seed_reads(seeds) if warm_up else {}
    pool = [_Worker(context, seeds, seed_reads, time_limit_s) for _ in range(max(1, workers))]
    fuzzing = time.monotonic()
    pending = list(reversed(cases))
    busy: dict[int, tuple[Case, float]] = {}
    done = 0
    try:
        while pending or busy:
            if max_seconds is not None and time.monotonic() - fuzzing > max_seconds:
                pending.clear()
            for k, worker in enumerate(pool):
                if k not in busy and pending:
                    case = pending.pop()
                    worker.send(case)
                    busy[k] = (case, time.monotonic())
            ready = mp.connection.wait([pool[k].conn for k in busy], timeout=0.2)
            now = time.monotonic()
            for k in list(busy):
                case, began = busy[k]
                worker = pool[k]
                if worker.conn in ready:
                    try:
                        outcome, site, message = worker.conn.recv()
                    except (EOFError, OSError):
                        code = worker.stop()
                        outcome, site, message = ("hang", f"over {time_limit_s} s of CPU", "") if (
                            code == -signal.SIGXCPU) else (
                            "crash", f"worker died (exit code {code})", "")
                        pool[k] = _Worker(context, seeds, seed_reads, time_limit_s)
                elif now - began > wall_limit_s:
                    worker.stop()
                    pool[k] = _Worker(context, seeds, seed_reads, time_limit_s)
                    outcome, site, message = "hang", f"over {wall_limit_s:g} s of wall time", ""
                else:
                    continue
                del busy[k]
                done += 1
                _record(report, seeds, case, outcome, site, message)
                if progress is not None and done % 1000 == 0:
                    progress(done, report)
    finally:
        for worker in pool:
            worker.stop()
    report.seconds = time.monotonic() - start
    report.n_cases = done
    return report


def _record(report: Report, seeds: list[Seed], case: Case, outcome: str, site: str,
            message: str) -> None:
    seed = seeds[case.seed_index]
    report.counts[(seed.target, outcome)] += 1
    if outcome in FAILURES:
        key = f"{seed.target}: {outcome}: {site}"
        if key not in report.failures:
            report.failures[key] = Failure(outcome, site, message, seed.target, seed.name,
                                           case.mutator, case.rng_seed, mutate(seeds, case))


class _Worker:
    def __init__(self, context, seeds: list[Seed], seed_reads: dict, cpu_limit_s: int):
        self.conn, child = context.Pipe()
        self.process = context.Process(target=_serve, args=(child, seeds, seed_reads,
                                                            cpu_limit_s), daemon=True)
        self.process.start()
        child.close()

    def send(self, case: Case) -> None:
        self.conn.send(case)

    def stop(self) -> int | None:
        """End the worker; its exit code (negative: the signal that ended it)."""
        if self.process.is_alive():
            self.process.join(0.05)
        if self.process.is_alive():
            self.process.kill()
        self.process.join()
        self.conn.close()
        return self.process.exitcode


def _serve(conn, seeds: list[Seed], seed_reads: dict, cpu_limit_s: int) -> None:
    """A worker: set the memory limit, then run cases, each under the CPU limit, until the
    pipe closes."""
    # the native libraries (libpng, libtiff, FFmpeg, OpenCV) print their complaints straight
    # to file descriptor 2: silenced here, the outcome says what happened
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 2)
    os.close(devnull)
    faulthandler.disable()  # a native crash is an outcome here, not a dump on the terminal
    resource.setrlimit(resource.RLIMIT_CORE, (0, 0))  # nor a core file
    workdir = Path(tempfile.mkdtemp(prefix="fuzz-"))
    try:
        _limit_memory()
        while True:
            try:
                case = conn.recv()
            except EOFError:
                return
            usage = resource.getrusage(resource.RUSAGE_SELF)
            used = math.ceil(usage.ru_utime + usage.ru_stime)
            resource.setrlimit(resource.RLIMIT_CPU, (used + cpu_limit_s, resource.RLIM_INFINITY))
            conn.send(run_case(seeds, case, workdir, seed_reads))
    finally:
        shutil.rmtree(workdir, ignore_errors=True)


def _limit_memory() -> None:
    with open("/proc/self/statm") as f:
        size = int(f.read().split()[0]) * resource.getpagesize()
    limit = size + MEMORY_LIMIT_BYTES
    resource.setrlimit(resource.RLIMIT_AS, (limit, limit))


def _seed_reads(seeds: list[Seed]) -> dict:
    """What each seed reads as (its fingerprint), or the exception it raises."""
    reads = {}
    with tempfile.TemporaryDirectory(prefix="fuzz-seeds-") as tmp:
        for i, seed in enumerate(seeds):
            try:
                reads[i] = fingerprint(_call(seed.target, seed.data, Path(tmp), seed.options))
            except Exception as exc:  # a seed that does not read cannot anchor a comparison
                reads[i] = exc
    return reads


def _call(target: str, data: bytes, workdir: Path, options: dict):
    case_dir = workdir / "case"
    shutil.rmtree(case_dir, ignore_errors=True)
    case_dir.mkdir()
    try:
        return {**TARGETS, **EXTRA_TARGETS}[target](data, case_dir, options)
    finally:
        shutil.rmtree(case_dir, ignore_errors=True)


def run_case(seeds: list[Seed], case: Case, workdir: Path,
             seed_reads: dict | None = None) -> tuple[str, str, str]:
    """``(outcome, site, message)`` of one case, run in this process."""
    seed = seeds[case.seed_index]
    try:
        data = mutate(seeds, case)
        result = _call(seed.target, data, workdir, seed.options)
        if seed_reads and _mutators()[case.mutator] in PRESERVING:
            expected = seed_reads.get(case.seed_index)
            if not isinstance(expected, Exception | None) and fingerprint(result) != expected:
                raise Invalid(f"{case.mutator} changed what was read")
        return "ok", "", ""
    except InputError as exc:
        return "input_error", "", str(exc)[:300]
    except Invalid as exc:  # its class: the message without names and numbers
        kind = re.sub(r"\d+(\.\d+)?(e[-+]?\d+)?", "N", re.sub(r"'[^']*'", "'…'", str(exc)))
        return "invalid", kind[:100], str(exc)[:500]
    except MemoryError as exc:
        return "memory", _site(exc), repr(exc)[:300]
    except Exception as exc:  # the point of the harness: everything else is a crash
        return "crash", _site(exc), f"{type(exc).__name__}: {exc}"[:500]


def _site(exc: BaseException) -> str:
    """The exception type and the innermost frame in the pipeline (else the innermost)."""
    frames = traceback.extract_tb(exc.__traceback__)
    ours = [f for f in frames if f"{os.sep}pipeline{os.sep}" in f.filename] or frames
    where = f"{Path(ours[-1].filename).name}:{ours[-1].lineno} {ours[-1].name}" if ours else "?"
    return f"{type(exc).__name__} at {where}"


def save_failures(report: Report, folder: Path) -> list[Path]:
    """Write each failure class's example input (and a note of how it was made) to ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    paths = []
    for k, failure in enumerate(report.failures.values()):
        path = folder / f"{k:03d}-{failure.target}-{failure.outcome}.bin"
        path.write_bytes(failure.data)
        path.with_suffix(".txt").write_text(
            f"{failure.site}\n{failure.message}\nseed {failure.seed}\nmutator "
            f"{failure.mutator} rng {failure.rng_seed}\n")
        paths.append(path)
    return paths
