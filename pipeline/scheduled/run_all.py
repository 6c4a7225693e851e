"""``pipeline run CAMPAIGN --out OUT``: every stage, incrementally, under the lock on OUT.

Order: take the lock (:mod:`.lock`; a stale lock of a killed run is taken over and logged),
remove the temporaries killed writers left, ingest, reduce, the added per-run stages (the DEM
replicate is one, :class:`~pipeline.scheduled.stages.Stage`), the model fit
(``comparison.csv``), then the report when anything it reads changed (:mod:`.state`). Each run and stage is logged (:mod:`.logs`).

Recovery: every output is written to a hidden temporary and renamed into place
(:mod:`pipeline.store`, the tables, the report), and every stage is incremental, so a run
killed at any point leaves earlier outputs intact and the next run redoes exactly what was
not finished.
"""
from __future__ import annotations

import shlex
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from pipeline import __version__
from pipeline.day_log import LOG_DIR, RunLog, active, invocation_id
from pipeline.errors import INTERRUPTED
from pipeline.progress import Progress, StepProgress
from pipeline.scheduled.lock import Holder, LockHeld, RunLock
from pipeline.scheduled.stages import (
    REDUCE,
    ProgressFactory,
    Stage,
    StageResult,
    run_ingest,
    run_model,
    run_per_run_stage,
    run_report,
)
from pipeline.stages import campaign_runs
from pipeline.store import check_writable, remove_stale_temporaries

EXIT_OK, EXIT_RUN_FAILED = 0, 1


@dataclass
class RunSummary:
    """What one ``pipeline run`` did.

    Attributes
    ----------
    invocation : str
        Its id in the log.
    stages : list of StageResult
        ingest, reduce, added stages, report, in order.
    stale : Holder or None
        The holder of a stale lock that was taken over.
    seconds : float
    """

    invocation: str
    stages: list[StageResult] = field(default_factory=list)
    stale: Holder | None = None
    seconds: float = 0.0

    @property
    def failed(self) -> list[tuple[str, object]]:
        """(stage, outcome) of every run that failed or was partly done."""
        return [(s.name, o) for s in self.stages for o in s.failed]

    @property
    def wrote(self) -> bool:
        """Whether any stage changed anything in OUT."""
        return any(s.wrote for s in self.stages)

    @property
    def stopped(self) -> list[StageResult]:
        """The stages that failed as a whole (the report build, or a stage beyond its runs)."""
        return [s for s in self.stages if s.status == "failed"]

    @property
    def exit_code(self) -> int:
        """0 all good; 1 some run failed, or a stage (the report build) failed."""
        return EXIT_RUN_FAILED if self.failed or self.stopped else EXIT_OK

    def text(self) -> str:
        """The one-line summary (also the log's ``run summary`` line).

        Every run is counted once: failed (in any stage), else redone (in any stage), else
        unchanged; so the counts add up to the runs seen.
        """
        runs = {o.run_id for s in self.stages for o in s.outcomes}
        failed = sorted({o.run_id for _, o in self.failed})
        redone = {o.run_id for s in self.stages for o in s.outcomes if o.status in ("done", "partial")} - set(failed)
        unchanged = len(runs - redone - set(failed))
        if not self.wrote and not failed and not self.stopped:
            text = f"nothing to do: inputs unchanged, {_runs(unchanged)} up to date"
        else:
            text = f"{_runs(len(redone))} redone, {unchanged} unchanged"
        report = next((s for s in self.stages if s.name == "report"), None)
        if report is not None:
            text += f"; report {report.status}"
        stopped = [s.name for s in self.stopped if s.name != "report"]
        if stopped:
            text += f"; stopped: {', '.join(stopped)}"
        if failed:
            text += f"; {_runs(len(failed))} failed: {', '.join(failed)}"
        return text + f"; exit {self.exit_code}"


def _runs(n: int) -> str:
    return f"{n} run" if n == 1 else f"{n} runs"


def _stale_text(holder: Holder) -> str:
    alive = holder.alive()
    state = {False: "process no longer running", None: "held on another host; its lock was released",
             True: "its pid now belongs to another process"}[alive]
    return f"stale lock of {holder.text()} taken over ({state}); that run did not finish and is redone as needed"


def run_campaign(
    campaign: Path,
    out: Path,
    *,
    only: list[str] | None = None,
    force: bool = False,
    wait_s: float = 0.0,
    stages: Sequence[Stage] = (),
    report: bool = True,
    progress: ProgressFactory = Progress,
    steps: Callable[[str], object] = StepProgress,
    notify: Callable[[str], None] | None = None,
) -> RunSummary:
    """Run every stage on a campaign, incrementally, holding the lock on ``out``.

    Parameters
    ----------
    campaign : Path
        The campaign folder (read-only).
    out : Path
        The output folder (created if absent).
    only : list of str, optional
        Only these runs (the tables and the report still cover every run in OUT).
    force : bool
        Redo every stage of every run (and the report).
    wait_s : float
        How long to wait for another ``pipeline run`` holding the lock; 0 gives up at once.
    stages : sequence of Stage
        Per-run stages after reduce (the hook for the DEM replicate).
    report : bool
        Whether to rebuild the report when it is out of date.
    progress, steps : callable
        Progress output factories (default: bars on a terminal, plain lines elsewhere).
    notify : callable, optional
        Called with lock messages (waiting, stale lock taken over) as they happen.

    Returns
    -------
    RunSummary

    Raises
    ------
    LockHeld
        Another ``pipeline run`` still holds the lock after ``wait_s`` seconds (logged too).
    UsageError
        ``campaign`` holds no run folder or is a run folder, or ``out`` cannot be written
        (raised before anything is written).
    KeyboardInterrupt
        Ctrl-C: logged as ``run interrupted``, the lock released.
    """
    start = time.perf_counter()
    campaign, out = Path(campaign), Path(out)
    campaign_runs(campaign, exclude=out)  # before anything is written: a usage error names the fault
    check_writable(out, (LOG_DIR,))
    invocation = invocation_id()
    log = RunLog(out, invocation)
    notify = notify or (lambda text: None)
    lock = RunLock(out, invocation, " ".join(shlex.quote(a) for a in sys.argv))

    def waiting(holder: Holder | None) -> None:
        who = holder.text() if holder else "another process"
        notify(log.event("lock", "-", "waiting", f"up to {wait_s:g} s for {who}").split("\t")[-1])

    summary = RunSummary(invocation)
    with active(log):  # what the stages record on their own carries this invocation's id
        try:  # the lock is released however this ends (a clean release empties its file)
            try:
                lock.acquire(wait_s, on_wait=waiting)
            except LockHeld as exc:
                log.event("lock", "-", "busy", str(exc))
                raise
            summary.stale = lock.stale
            if lock.stale is not None:
                notify(log.event("lock", "-", "taken-over", _stale_text(lock.stale)).split("\t")[-1])
            log.event("run", "-", "start", f"campaign {campaign.resolve()} out {out.resolve()} runs "
                      f"{' '.join(only) if only else 'all'}{' force' if force else ''} version {__version__}")
            removed = [p for d in (out, out / "report", out / LOG_DIR) if d.is_dir()
                       for p in remove_stale_temporaries(d)]
            if removed:
                log.event("run", "-", "cleanup", f"removed {len(removed)} temporaries of killed writers: "
                          + ", ".join(p.name for p in removed))
            summary.stages.append(run_ingest(campaign, out, only, force, log, progress))
            for stage in (REDUCE, *stages):
                summary.stages.append(run_per_run_stage(stage, out, only, force, log, progress))
            summary.stages.append(run_model(campaign, out, log))
            if report:
                failures = {o.run_id: f"{name}: {o.message}" for name, o in summary.failed}
                summary.stages.append(run_report(campaign, out, failures, force, log, steps))
            summary.seconds = time.perf_counter() - start
            log.event("run", "-", "summary", summary.text(), summary.seconds)
        except KeyboardInterrupt:  # the outputs are intact (atomic writes); the next run goes on
            log.event("run", "-", "interrupted", INTERRUPTED, time.perf_counter() - start)
            raise
        finally:
            lock.release()
    return summary
