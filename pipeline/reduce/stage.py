"""``pipeline reduce OUT``: every run file -> its ``/reduced`` group, then ``OUT/results.csv``
(+ parquet) and the Fig. 3 campaign view. One run at a time, isolated, incremental.

* **Incremental**: a run's reduce fingerprint is the sha256 of its run file's
  ``input_fingerprint`` (which covers its manifest, hence its ``[reduce]`` table, raw files,
  package version and ingest options), the reduce options in effect, the package version and
  :data:`REDUCE_VERSION`. A run whose ``/reduced`` holds the same fingerprint is skipped
  (``--force`` redoes it).
* **Isolation**: a run that fails (an :class:`InputError` such as v = 0, a file that cannot
  be read, or a defect: :func:`pipeline.errors.isolated`) is reported with its message; its run file, with any earlier ``/reduced``, is left
  as it was, and the others go on. The CLI exits 1 when any run failed.
* **Tables**: ``results.csv`` has one row per run file in ``OUT/runs``: the values of its
  ``/reduced``; a run without one has its identity columns only and the flag ``not_reduced``;
  ``reduce_failed`` marks a run whose reduction failed this time (its row, if any, is from an
  earlier reduction), ``reduced_stale`` one whose ``/reduced`` predates its current inputs.
  Tables are rewritten only when their content changes, so a second ``reduce`` writes nothing.
"""
from __future__ import annotations

import hashlib
import json
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline import __version__
from pipeline.errors import isolated
from pipeline.reduce import campaign_view
from pipeline.reduce.flow import barrier_geometry
from pipeline.reduce.reduction import ReducedRun, reduce_options, reduce_run
from pipeline.reduce.results import (
    csv_text,
    results_row,
    results_table,
    write_parquet,
    write_reduced,
    write_text_if_changed,
)
from pipeline.stages import RunOutcome, run_files
from pipeline.store import (
    check_writable,
    read_reduced,
    read_run,
    read_run_header,
    remove_stale_temporaries,
    stored_reduce_fingerprint,
)

#: Bump when the reduction's rules change, so every run is redone.
REDUCE_VERSION = 2
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"


@dataclass
class ReduceReport:
    """What a reduce stage did: per-run outcomes, the results table and the files written."""

    outcomes: list[RunOutcome] = field(default_factory=list)
    table: pd.DataFrame | None = None
    written: dict[Path, bool] = field(default_factory=dict)
    view_lines: list[str] = field(default_factory=list)


def current_reduce_fingerprint(input_fingerprint: str | None, manifest: dict[str, Any]) -> str:
    """The fingerprint a run's ``/reduced`` must hold to be current (module docstring)."""
    text = json.dumps({
        "input_fingerprint": input_fingerprint,
        "options": reduce_options(manifest),
        "package_version": __version__,
        "reduce_version": REDUCE_VERSION,
    }, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _summary_text(reduced: ReducedRun) -> str:
    v = reduced.values

    def show(key: str, fmt: str, scale: float = 1.0) -> str:
        value = v.get(key)
        return "—" if value is None or value != value else format(value * scale, fmt)

    text = (f"P_peak {show('p_peak_pa', '.3g', 1e-3)} kPa, F'_peak {show('f_peak_n_per_m', '.4g')} N/m, "
            f"alpha1 {show('alpha1', '.3g')}, alpha2 {show('alpha2', '.3g')}, Fr {show('froude', '.3g')}")
    return text + (f", flags: {', '.join(reduced.flags)}" if reduced.flags else "")


def reduce_one(path: Path, *, force: bool = False) -> RunOutcome:
    """Reduce one run file (skipped when its ``/reduced`` is current)."""
    run_id = path.stem
    shown = f"{run_id}/run.toml"
    try:
        input_fingerprint, manifest, _, _ = read_run_header(path)
    except (OSError, ValueError) as exc:
        return RunOutcome(run_id, "failed", f"{path}: cannot read the run file ({exc}); ingest the run again")
    fingerprint = current_reduce_fingerprint(input_fingerprint, manifest)
    if not force and stored_reduce_fingerprint(path) == fingerprint:
        return RunOutcome(run_id, "skipped", "unchanged inputs")

    def reduce_and_write() -> ReducedRun:
        try:
            run = read_run(path)
        except (OSError, KeyError) as exc:  # a damaged or foreign file: what ingest wrote is gone
            raise OSError(f"{path}: cannot read the run file ({exc}); ingest the run again") from exc
        reduced = reduce_run(run, file=shown)
        write_reduced(path, reduced, fingerprint)
        return reduced

    reduced, error = isolated(reduce_and_write, stage="reduce", run_id=run_id, out_dir=path.parent.parent)
    if error:
        return RunOutcome(run_id, "failed", error)
    return RunOutcome(run_id, "done", _summary_text(reduced))


def _identity_row(path: Path, manifest: dict[str, Any], flags: list[str]) -> dict[str, Any]:
    kind, open_fraction, b_over_dmax = barrier_geometry(manifest)
    return {
        "run_id": path.stem, "barrier_type": kind,
        "inclination_deg": manifest.get("flume", {}).get("inclination_deg"),
        "solid_fraction": manifest.get("material", {}).get("solid_fraction"),
        "B": open_fraction, "b_over_dmax": b_over_dmax, "flags": flags,
    }


def collect_results(out_dir: Path, failed: set[str] = frozenset()) -> pd.DataFrame:
    """The results table of every run file in ``OUT/runs`` (module docstring rules)."""
    rows = []
    for path in run_files(out_dir):
        extra = ["reduce_failed"] if path.stem in failed else []
        try:
            input_fingerprint, manifest, _, flags = read_run_header(path)
        except (OSError, ValueError):
            rows.append(results_row({"run_id": path.stem, "flags": ["unreadable_run_file"]}, extra))
            continue
        reduced = read_reduced(path)
        if reduced is None:
            rows.append(results_row(_identity_row(path, manifest, flags), ["not_reduced", *extra]))
            continue
        if reduced.get("reduce_fingerprint") != current_reduce_fingerprint(input_fingerprint, manifest):
            extra.append("reduced_stale")
        rows.append(results_row(reduced, extra))
    return results_table(rows)


def reduce_campaign(
    out_dir: Path,
    *,
    only: list[str] | None = None,
    force: bool = False,
    report: Callable[[RunOutcome], None] | None = None,
) -> ReduceReport:
    """Reduce every run file of ``OUT/runs`` (or those in ``only``), then write the tables.

    Parameters
    ----------
    out_dir : Path
        The output folder of ``pipeline ingest``.
    only : list of str, optional
        Run ids to reduce; the tables still list every run.
    force : bool
        Redo runs whose ``/reduced`` is current.
    report : callable, optional
        Called with each run's outcome as soon as it is known (progress output).

    Returns
    -------
    ReduceReport
    """
    out_dir = Path(out_dir)
    check_writable(out_dir)
    result = ReduceReport()
    remove_stale_temporaries(out_dir)  # of the tables, left by a killed reduce
    if (out_dir / "runs").is_dir():
        remove_stale_temporaries(out_dir / "runs")
    paths = run_files(out_dir)
    if only is not None:
        known = {p.stem for p in paths}
        result.outcomes += [RunOutcome(r, "failed", f"no run file {r}.h5 in {out_dir / 'runs'} (ingest it first)")
                            for r in only if r not in known]
        paths = [p for p in paths if p.stem in set(only)]
    for path in paths:
        start = time.perf_counter()
        outcome = reduce_one(path, force=force)
        outcome.seconds = time.perf_counter() - start
        result.outcomes.append(outcome)
        if report:
            report(outcome)
    if not run_files(out_dir):
        return result
    failed = {o.run_id for o in result.outcomes if o.failed}
    table = collect_results(out_dir, failed)
    result.table = table
    text = csv_text(table)
    csv_path, parquet_path = out_dir / RESULTS_CSV, out_dir / RESULTS_PARQUET
    changed = write_text_if_changed(csv_path, text)
    result.written[csv_path] = changed
    result.written[parquet_path] = (changed or not parquet_path.exists()) and write_parquet(parquet_path, table)
    result.written.update(campaign_view.write_campaign_view(out_dir, table))
    result.view_lines = campaign_view.describe_bands(campaign_view.alpha2_bands(table))
    return result
