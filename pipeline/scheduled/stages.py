"""The stages ``pipeline run`` chains, each wrapped to one shape: outcomes and whether it wrote.

Per-run stages (ingest, reduce, and any :class:`Stage` added after them, such as the DEM
replicate) are incremental on their own (fingerprints in the run files); the report is rebuilt
from :mod:`pipeline.scheduled.state`. Every outcome goes to the log and to the progress output
as soon as it is known.
"""
from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from pipeline.day_log import RunLog
from pipeline.errors import isolated
from pipeline.ingest.campaign import ingest_campaign
from pipeline.reduce.stage import reduce_campaign
from pipeline.scheduled.state import report_fingerprint, report_is_current, write_state
from pipeline.stages import RunOutcome, campaign_runs, run_files

#: ``progress(stage, total)`` -> an object with ``line(text)`` and ``close()``.
ProgressFactory = Callable[[str, int], object]


@dataclass
class StageResult:
    """What one stage did.

    Attributes
    ----------
    name : str
    outcomes : list of RunOutcome
        Per run (empty for the report).
    wrote : bool
        Whether the stage changed anything in OUT.
    status : str
        For the report: ``built``, ``unchanged`` or ``failed``; for the model step (the fit):
        ``fitted``, ``unchanged``, ``skipped`` or ``failed``; else ``ran``, or ``failed``
        when the stage stopped as a whole (its note says why).
    note : str
        What to tell the user beyond the outcomes (e.g. why the report was skipped).
    seconds : float
    """

    name: str
    outcomes: list[RunOutcome] = field(default_factory=list)
    wrote: bool = False
    status: str = "ran"
    note: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> list[RunOutcome]:
        """The outcomes that need attention (failed or partly done)."""
        return [o for o in self.outcomes if o.failed]


@dataclass(frozen=True)
class Stage:
    """A per-run stage run after reduce: the hook for the DEM replicate.

    ``func(out_dir, *, only, force, report)`` must do the stage's runs incrementally and return
    a list of :class:`~pipeline.ingest.campaign.RunOutcome` (``report`` is called with each as
    soon as it is known), as :func:`~pipeline.reduce.stage.reduce_campaign` does; it may hand its
    runs to a Dask client of its own (in-process, LocalCluster or a lab scheduler).
    """

    name: str
    func: Callable[..., list[RunOutcome]]


def _runner(stage: str, total: int, log: RunLog, progress: ProgressFactory):
    bar = progress(stage, total)

    def report(outcome: RunOutcome) -> None:
        log.outcome(stage, outcome)
        text = f"{outcome.run_id}: {outcome.status}" + (f" ({outcome.message})" if outcome.message else "")
        bar.line(text + f" [{outcome.seconds:.2f} s]")

    return bar, report


def _finish(result: StageResult, log: RunLog, start: float) -> StageResult:
    result.seconds = time.perf_counter() - start
    counts = {s: sum(o.status == s for o in result.outcomes) for s in ("done", "skipped", "partial", "failed")}
    text = ", ".join(f"{n} {s}" for s, n in counts.items()) + (f"; {result.note}" if result.note else "")
    log.event(result.name, "-", "summary", text, result.seconds)
    return result


def run_ingest(campaign: Path, out: Path, only, force: bool, log: RunLog, progress: ProgressFactory) -> StageResult:
    """Ingest the campaign's runs (those in ``only``) into ``OUT/runs``."""
    start = time.perf_counter()
    total = len(only) if only else len(campaign_runs(campaign, exclude=out))
    result = StageResult("ingest")
    value = _guarded(result, lambda report: ingest_campaign(campaign, out, only=only, force=force, report=report),
                     out, _runner("ingest", total, log, progress))
    if value is not None:
        result.outcomes = value
    result.wrote = any(o.status in ("done", "partial") for o in result.outcomes)
    return _finish(result, log, start)


def _guarded(result: StageResult, func: Callable, out: Path, runner) -> object | None:
    """Call a stage's ``func(report)``; when the stage fails as a whole (beyond its runs, which
    it isolates itself), keep the outcomes reported so far and say why in ``result``."""
    bar, report = runner
    reported: list[RunOutcome] = []

    def keep(outcome: RunOutcome) -> None:
        reported.append(outcome)
        report(outcome)

    try:
        value, error = isolated(lambda: func(keep), stage=result.name, run_id="-", out_dir=out)
    finally:
        bar.close()
    if error:
        result.outcomes, result.status, result.note = reported, "failed", f"{result.name} stopped: {error}"
        return None
    return value


def run_per_run_stage(stage: Stage, out: Path, only, force: bool, log: RunLog,
                      progress: ProgressFactory) -> StageResult:
    """Run reduce, or an added :class:`Stage`, over the run files (those in ``only``)."""
    start = time.perf_counter()
    paths = run_files(out)
    if only is not None:  # runs without a file failed ingest (and are reported there)
        only = [r for r in only if any(p.stem == r for p in paths)]
    result = StageResult(stage.name)
    if not paths:
        result.note = f"no run files in {out / 'runs'}"
        return _finish(result, log, start)
    value = _guarded(result, lambda report: stage.func(out, only=only, force=force, report=report), out,
                     _runner(stage.name, len(only) if only is not None else len(paths), log, progress))
    if value is None:
        return _finish(result, log, start)
    result.outcomes = list(getattr(value, "outcomes", value))
    written = getattr(value, "written", {})
    result.wrote = any(o.status in ("done", "partial") for o in result.outcomes) or any(written.values())
    if written:
        changed = [Path(p).name for p, w in written.items() if w]
        result.note = f"written: {', '.join(changed)}" if changed else "tables unchanged"
    return _finish(result, log, start)


#: reduce, as a per-run stage
REDUCE = Stage("reduce", reduce_campaign)


def run_model(campaign: Path, out: Path, log: RunLog) -> StageResult:
    """Fit eq. 5 to ``OUT/results.csv`` with the campaign's ``[model]`` constants and write
    ``OUT/comparison.csv`` (:mod:`pipeline.analytical.campaign_fit`), so the report has it.

    Status ``fitted`` (comparison.csv changed), ``unchanged``, ``skipped`` (nothing to fit: no
    results, or no run with a measured h1/h0; not a failure, a campaign without video has
    none) or ``failed`` (campaign.toml invalid, or a defect; the earlier comparison.csv stays).
    """
    from pipeline.analytical.campaign_fit import NothingToFit, campaign_model_settings, fit_campaign

    def fit():
        try:
            return fit_campaign(out, campaign_model_settings(campaign))
        except NothingToFit as exc:
            return exc

    start = time.perf_counter()
    result = StageResult("model")
    if not (out / "results.csv").is_file():
        result.status, result.note = "skipped", "no results.csv to fit (no run reduced)"
    else:
        fitted, error = isolated(fit, stage="model", run_id="-", out_dir=out)
        if error:
            result.status, result.note = "failed", f"{error}; the earlier comparison.csv, if any, is kept"
        elif isinstance(fitted, NothingToFit):
            result.status, result.note = "skipped", f"nothing to fit: {fitted}"
        else:
            result.status = "fitted" if fitted.written else "unchanged"
            result.wrote = fitted.written
            result.note = f"{fitted.headline}; {fitted.path.name} {'written' if fitted.written else 'unchanged'}"
    result.seconds = time.perf_counter() - start
    log.event("model", "-", result.status, result.note, result.seconds)
    return result


def run_report(campaign: Path, out: Path, failures: dict[str, str], force: bool, log: RunLog,
               steps: Callable[[str], object]) -> StageResult:
    """Rebuild the report when its inputs changed or it is missing (:mod:`.state`)."""
    start = time.perf_counter()
    result = StageResult("report", status="unchanged")
    fingerprint = report_fingerprint(out, failures)
    if not force and report_is_current(out, fingerprint):
        result.note = "up to date, inputs unchanged"
    else:
        bar = steps("report")

        def build():
            from pipeline.report import build_report

            return build_report(out, campaign_dir=campaign, progress=bar.line)

        try:  # a report failure must not hide the runs' outcomes
            built, error = isolated(build, stage="report", run_id="-", out_dir=out)
        finally:
            bar.close()
        if error:
            result.status, result.note = "failed", f"report build failed ({error}); the earlier report, if any, is kept"
        else:
            write_state(out, {"report_fingerprint": fingerprint})
            result.status, result.wrote = "built", True
            result.note = f"wrote {built.html_path} and {built.pdf_path} ({built.pdf_pages} pages)"
    result.seconds = time.perf_counter() - start
    log.event("report", "-", result.status, result.note, result.seconds)
    return result
