"""``pipeline dem OUT``: a DEM replicate of every run file -> ``/dem`` in it, then
``OUT/dem_results.csv`` and ``OUT/comparison.csv``. One run at a time (or through a task
runner), isolated, incremental.

* **Tasks**: a run's replicate is :func:`pipeline.replicate.replica.replicate_task` on a plain
  spec (manifest, [dem] settings, measured pore-pressure ratio), so a task runner such as
  :func:`pipeline.scaleout.map_tasks` can run it elsewhere; the file I/O (reading the run file,
  writing ``/dem`` and the tables) stays in this process. Default: serial, in this process, with
  per-run progress.
* **Incremental**: a run's DEM fingerprint is the sha256 of its run file's ``input_fingerprint``
  (manifest with its ``[dem]`` table, raw files, package version, ingest options), the resolved
  [dem] settings (with ``--scale``), the measured pore-pressure ratio of a wet run, the package
  version and :data:`DEM_VERSION`. A run whose ``/dem`` holds the same fingerprint is skipped
  (``force`` redoes it).
* **Isolation**: a bad ``[dem]`` value (named as ``<run>/run.toml: dem.scale: ...``, or
  ``campaign.toml: ...`` when the campaign set it), a blow-up or any failure of one run is
  reported; its run file is left as it was and the others go on.
* **Tables** (rewritten only when their content changes): ``dem_results.csv`` has the
  results.csv columns (:data:`pipeline.reduce.results.RESULTS_COLUMNS`, the replicate's values,
  reduced by the same rules) then :data:`DEM_EXTRA_COLUMNS`, one row per run file with a
  ``/dem`` (flag ``dem_stale`` when it predates the run's current inputs). ``comparison.csv``:
  :func:`pipeline.analytical.tables.comparison_table` of results.csv with the DEM columns, with
  alpha_u fitted (:func:`pipeline.analytical.calibration.fit_alpha_u`, k = 1, rho1/rho0 = 1) on
  the replicates' shock-depth ratios h1/h0; with no replicate shock to fit on, on the
  experiments'; with neither, alpha_u is NaN and eq. 5's columns are empty.
"""
from __future__ import annotations

import hashlib
import json
import math
import time
import tomllib
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline import __version__
from pipeline.analytical import verdict
from pipeline.errors import InputError, internal_error, isolated
from pipeline.paper import DEVIATION_PERCENT
from pipeline.reduce import impact
from pipeline.reduce.results import (
    RESULTS_COLUMNS,
    RULES,
    csv_text,
    results_row,
    results_table,
    write_text_if_changed,
)
from pipeline.reduce.stage import collect_results
from pipeline.replicate import inflow
from pipeline.replicate.config import FIELDS, DemConfig, dem_config
from pipeline.replicate.replica import ReplicateError, reduce_replicate, replicate, replicate_task
from pipeline.stages import RunOutcome, run_files
from pipeline.store import (
    dem_fingerprint_of,
    read_dem,
    read_reduced,
    read_run_header,
    read_tracks,
    remove_stale_temporaries,
    write_dem,
)

#: Bump when the replicate's rules change, so every run is redone.
DEM_VERSION = 4
DEM_RESULTS_CSV = "dem_results.csv"
COMPARISON_CSV = "comparison.csv"
#: After the results columns of dem_results.csv: what the replicate was (from ``/dem``).
DEM_EXTRA_COLUMNS = (
    "dem_n_particles", "dem_d_max_m", "dem_scale", "dem_width_m", "dem_periodic",
    "dem_pore_pressure_ratio", "dem_bed_friction", "dem_dt_s", "dem_simulated_s",
    "dem_settle_s", "dem_wall_s", "dem_stopped_early", "dem_stop_reason",
    "dem_approach", "dem_replicas",
    *(f"dem_{q}_spread" for q in verdict.AVERAGED),
    "dem_target_velocity_m_s", "dem_target_depth_m", "dem_target_density_kg_m3", "dem_approach_source",
    "dem_velocity_match_rel_dev", "dem_depth_match_rel_dev", "dem_density_match_rel_dev", "dem_approach_ok",
    "dem_depth_over_dmax",
)
_EXTRA_SOURCES = {
    "dem_n_particles": ("n_particles", None), "dem_d_max_m": ("geometry", "d_max_m"),
    "dem_scale": ("geometry", "scale"), "dem_width_m": ("geometry", "width_m"),
    "dem_periodic": ("geometry", "periodic"), "dem_pore_pressure_ratio": ("geometry", "pore_pressure_ratio"),
    "dem_bed_friction": ("geometry", "bed_friction"), "dem_dt_s": ("dt_s", None),
    "dem_simulated_s": ("simulated_s", None), "dem_settle_s": ("settle_s", None),
    "dem_wall_s": ("wall_s", None), "dem_stopped_early": ("stopped_early", None),
    "dem_stop_reason": ("stop_reason", None),
}

#: ``run_task(func, specs, labels=..., on_done=...)``: runs ``func(spec)`` for every spec and
#: calls ``on_done(index, label, result)`` as each finishes (``pipeline.scaleout.map_tasks``'s
#: signature); a result may be a failure object (any object with a ``message``) or an exception.
TaskRunner = Callable[..., Any]


@dataclass
class DemTables:
    """What the stage wrote after the runs: the tables and the fit."""

    dem_results: pd.DataFrame | None = None
    comparison: pd.DataFrame | None = None
    written: dict[Path, bool] = field(default_factory=dict)
    lines: list[str] = field(default_factory=list)


def campaign_origin(manifest_text: str, run_id: str) -> Callable[[str], str]:
    """A function naming the file that set a manifest field: ``campaign.toml`` when only the
    campaign defaults hold it, else ``<run_id>/run.toml`` (from the stored manifest text)."""
    run_file = f"{run_id}/run.toml"
    marker = f"# --- {run_file} ---"
    if "# --- campaign.toml ---" not in manifest_text or marker not in manifest_text:
        return lambda _field: run_file
    campaign_part, run_part = manifest_text.split(marker, 1)
    try:
        campaign, own = tomllib.loads(campaign_part), tomllib.loads(run_part)
    except tomllib.TOMLDecodeError:
        return lambda _field: run_file

    def holds(table: dict, field_path: str) -> bool:
        for part in field_path.split("."):
            if not isinstance(table, dict) or part not in table:
                return False
            table = table[part]
        return True

    return lambda field_path: "campaign.toml" if holds(campaign, field_path) and not holds(own, field_path) else run_file


def dem_fingerprint(input_fingerprint: str | None, config: DemConfig, pore_pressure_ratio: float | None,
                    approach: dict[str, Any] | None = None) -> str:
    """The fingerprint a run's ``/dem`` must hold to be current (module docstring)."""
    text = json.dumps({
        "input_fingerprint": input_fingerprint, "config": config.to_dict(),
        "pore_pressure_ratio": pore_pressure_ratio, "approach": approach, "package_version": __version__,
        "dem_version": DEM_VERSION,
    }, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def _is_wet(manifest: dict[str, Any]) -> bool:
    return float(manifest.get("material", {}).get("fluid_density_kg_m3", 0.0) or 0.0) > 0


def _measured_ratio(path: Path, manifest: dict[str, Any]) -> float | None:
    """The experiment's basal pore-pressure ratio of a wet run (None if dry or not measured)."""
    if not _is_wet(manifest):
        return None
    reduced = read_reduced(path) or {}
    try:
        value = float(reduced.get("pore_pressure_ratio"))
    except (TypeError, ValueError):
        return None
    return value if math.isfinite(value) else None


def _approach(path: Path) -> dict[str, Any]:
    """The run's measured approach flow (:func:`pipeline.replicate.inflow.measured_approach`)."""
    reduced = read_reduced(path)
    if reduced is None:
        raise InputError(path.name, "reduced", "no measured approach flow to feed the DEM replicate: "
                         "run `pipeline reduce` first (or set dem.approach = \"release\")")
    tracks, video = read_tracks(path)
    approach = inflow.measured_approach(reduced, tracks, video)
    if approach is None:
        raise InputError(path.name, "reduced.velocity_m_s",
                         "the run has no measured frontal velocity, approach depth and bulk density "
                         f"to feed (v = {reduced.get('velocity_m_s')}, h = {reduced.get('depth_m')}); "
                         "give them as [reduce] velocity_m_s and depth_m, or set dem.approach = \"release\"")
    return approach.to_dict()


def run_spec(path: Path, *, scale: float | None = None) -> tuple[dict[str, Any], str]:
    """The task spec of one run file and its DEM fingerprint.

    Raises
    ------
    InputError
        A bad ``[dem]`` value, naming the file and field, or (inflow) no measured approach flow.
    OSError, ValueError
        The run file cannot be read.
    """
    input_fingerprint, manifest, text, _ = read_run_header(path)
    origin = campaign_origin(text, path.stem)
    config = dem_config(manifest, file=origin, scale=scale)
    ratio = None if config.inflow else _measured_ratio(path, manifest)
    approach = _approach(path) if config.inflow else None
    spec = {"run_id": path.stem, "manifest": manifest, "config": config.to_dict(), "pore_pressure_ratio": ratio,
            "approach": approach, "files": {f"dem.{name}": origin(f"dem.{name}") for name in FIELDS}}
    return spec, dem_fingerprint(input_fingerprint, config, ratio, approach)


def summary_text(results: list[dict[str, Any]], summary: dict[str, Any]) -> str:
    """One line per run: replicas, particles, simulated and wall time, DEM v, h (with the match
    against the measured approach flow), Fr, F'_peak, runup (replica means)."""
    values = summary["mean"]

    def show(key: str, fmt: str) -> str:
        value = values.get(key)
        return "—" if value is None or value != value else format(value, fmt)

    first = results[0]
    match = ""
    if summary.get("target"):
        worst_v = max(abs(r["match"]["velocity_rel_dev"]) for r in summary["replicas"])
        worst_h = max(abs(r["match"]["depth_rel_dev"]) for r in summary["replicas"])
        match = (f"; approach {'matched' if summary['approach_ok'] else 'MISSED'} "
                 f"(|dv| <= {100 * worst_v:.1f} %, |dh| <= {100 * worst_h:.1f} %)")
    return (f"{len(results)} replica{'s' if len(results) > 1 else ''}, {first['n_particles']} particles, "
            f"{first['simulated_s']:.2f} s simulated, {summary['wall_s']:.1f} s wall; DEM v "
            f"{show('velocity_m_s', '.3g')} m/s, h {show('depth_m', '.3g')} m{match}, Fr {show('froude', '.3g')}, "
            f"F'_peak {show('f_peak_n_per_m', '.4g')} N/m, runup {show('runup_m', '.3g')} m")


def _serial(progress: Callable[[str, float, float], None] | None):
    """The default task runner: in this process, one run after another, with progress."""
    def run(func, specs, labels, on_done):
        for index, (spec, label) in enumerate(zip(specs, labels, strict=True)):
            tick = None if progress is None else (lambda t, total, _label=label: progress(_label, t, total))
            try:
                result = replicate(spec, progress=tick)
            except Exception as exc:  # noqa: BLE001 - one run's failure must not stop the campaign
                result = exc
            on_done(index, label, result)
    return run


def replica_spec(spec: dict[str, Any], replica: int) -> dict[str, Any]:
    """The task spec of one replica of a run: its seed is ``[dem] seed`` + the replica's index."""
    config = dict(spec["config"], seed=int(spec["config"]["seed"]) + replica)
    return {**spec, "config": config, "replica": replica}


def replica_label(run_id: str, replica: int, replicas: int) -> str:
    """A replica's task label (the run id alone for a single replica)."""
    return run_id if replicas == 1 else f"{run_id} replica {replica + 1}/{replicas}"


def _finish_run(path: Path, spec: dict[str, Any], fingerprint: str, results: list[Any]) -> tuple[str, str]:
    """Reduce a run's replicas, check their approach flow and write ``/dem``: (status, message)."""
    out_dir = path.parent.parent
    for result in results:
        message = _failure_message(result, path.stem, out_dir)
        if message is not None:
            return "failed", message

    def reduce_and_write() -> str:
        try:
            reduced_all = [reduce_replicate(spec["manifest"], result) for result in results]
        except InputError as exc:
            raise InputError(exc.file, exc.field, f"DEM replicate could not be reduced: {exc.message}") from exc
        summary = replicas_record(spec, results, [reduced for _, reduced in reduced_all])
        run, reduced = reduced_all[0]
        if not summary["approach_ok"] and "dem_approach_mismatch" not in run.flags:
            run.flags.append("dem_approach_mismatch")
        write_dem(path, results[0], run, reduced, fingerprint, replicas=summary, rules=RULES,
                  rule_codes=impact.RULE_NAMES)
        return summary_text(results, summary)

    text, error = isolated(reduce_and_write, stage="dem", run_id=path.stem, out_dir=out_dir)
    return ("failed", error) if error else ("done", text)


def replicas_record(spec: dict[str, Any], results: list[dict[str, Any]], reduced: list[Any]) -> dict[str, Any]:
    """What ``/dem`` keeps of all the replicas: each one's predicted and approach values, seed,
    cost and approach match; the mean and spread of each quantity; whether the approach flow
    matched in every replica (:mod:`pipeline.analytical.verdict`)."""
    target = spec.get("approach")
    rows = []
    for result, red in zip(results, reduced, strict=True):
        values = {key: verdict.number(red.values.get(key)) for key in verdict.AVERAGED}
        row = {"seed": int(result["config"]["seed"]), "values": values, "wall_s": result["wall_s"],
               "n_particles": result["n_particles"], "simulated_s": result["simulated_s"]}
        if target:
            row["match"] = verdict.approach_match(target, values)
        rows.append(row)
    stats = verdict.summarise([r["values"] for r in rows])
    ok = all(r["match"]["ok"] for r in rows) if target else True
    return {"replicas": rows, "mean": {k: m for k, (m, _) in stats.items()},
            "spread": {k: s for k, (_, s) in stats.items()}, "target": target, "approach_ok": ok,
            "wall_s": float(sum(r["wall_s"] for r in rows))}


def _failure_message(result: Any, run_id: str, out_dir: Path) -> str | None:
    if isinstance(result, InputError | ReplicateError):
        return str(result)
    if isinstance(result, BaseException):  # raised in this process: its traceback is kept
        return f"DEM replicate failed: {internal_error(result, stage='dem', run_id=run_id, out_dir=out_dir)}"
    if not isinstance(result, dict):  # a task runner's failure, e.g. pipeline.scaleout.TaskFailure
        kind, message = getattr(result, "error_type", ""), getattr(result, "message", str(result))
        return message if kind == ReplicateError.__name__ else f"DEM replicate failed ({kind}: {message})"
    return None


def dem_campaign(
    out_dir: Path,
    *,
    only: list[str] | None = None,
    force: bool = False,
    scale: float | None = None,
    report: Callable[[RunOutcome], None] | None = None,
    run_task: TaskRunner | None = None,
    progress: Callable[[str, float, float], None] | None = None,
    describe: Callable[[str], None] | None = None,
) -> list[RunOutcome]:
    """Replicate every run file of ``OUT/runs`` (or those in ``only``), then write the tables.

    Parameters
    ----------
    out_dir : Path
        The output folder of ``pipeline ingest`` (and ``pipeline reduce``).
    only : list of str, optional
        Run ids to replicate; the tables still list every replicate.
    force : bool
        Redo runs whose ``/dem`` is current.
    scale : float, optional
        Particle-count scale for every run, overriding ``[dem] scale``.
    report : callable, optional
        Called with each run's outcome as soon as it is known.
    run_task : callable, optional
        A task runner with :func:`pipeline.scaleout.map_tasks`'s signature
        (``run_task(func, specs, labels=..., on_done=...)``), e.g.
        ``functools.partial(map_tasks, workers=2)``; default serial in this process.
    progress : callable, optional
        ``progress(run_id, t_s, duration_s)`` while a run simulates (serial runner only).
    describe : callable, optional
        Called with each line describing the tables and the fit.

    Returns
    -------
    list of RunOutcome
    """
    out_dir = Path(out_dir)
    outcomes: list[RunOutcome] = []
    if (out_dir / "runs").is_dir():
        remove_stale_temporaries(out_dir / "runs")
    paths = run_files(out_dir)
    if only is not None:
        known = {p.stem for p in paths}
        outcomes += [RunOutcome(r, "failed", f"no run file {r}.h5 in {out_dir / 'runs'} (ingest it first)")
                     for r in only if r not in known]
        paths = [p for p in paths if p.stem in set(only)]

    def emit(outcome: RunOutcome) -> None:
        outcomes.append(outcome)
        if report:
            report(outcome)

    todo: list[tuple[Path, dict[str, Any], str]] = []
    def spec_of(path: Path) -> tuple[dict[str, Any], str]:
        try:
            return run_spec(path, scale=scale)
        except (OSError, ValueError, KeyError) as exc:
            raise OSError(f"{path}: cannot read the run file ({exc}); ingest the run again") from exc

    for path in paths:
        found, error = isolated(lambda path=path: spec_of(path), stage="dem", run_id=path.stem, out_dir=out_dir)
        if error:
            emit(RunOutcome(path.stem, "failed", error))
            continue
        spec, fingerprint = found
        if not force and dem_fingerprint_of(path) == fingerprint:
            emit(RunOutcome(path.stem, "skipped", "unchanged inputs"))
            continue
        todo.append((path, spec, fingerprint))

    started = time.perf_counter()
    tasks = [(i, k) for i, (_, spec, _) in enumerate(todo) for k in range(int(spec["config"]["replicas"]))]
    done: dict[int, dict[int, Any]] = {}

    def on_done(index: int, label: str, result: Any) -> None:
        nonlocal started
        run_index, replica = tasks[index]
        path, spec, fingerprint = todo[run_index]
        done.setdefault(run_index, {})[replica] = result
        if len(done[run_index]) < int(spec["config"]["replicas"]):
            return
        finished = done.pop(run_index)
        results = [finished[k] for k in range(len(finished))]
        status, message = _finish_run(path, spec, fingerprint, results)
        now = time.perf_counter()
        emit(RunOutcome(path.stem, status, message, seconds=now - started))
        started = now

    if todo:
        specs = [replica_spec(todo[i][1], k) for i, k in tasks]
        labels = [replica_label(todo[i][0].stem, k, int(todo[i][1]["config"]["replicas"])) for i, k in tasks]
        runner = run_task or _serial(progress)
        runner(replicate_task, specs, labels=labels, on_done=on_done)

    if run_files(out_dir):
        tables = write_dem_tables(out_dir)
        for line in tables.lines:
            if describe:
                describe(line)
    return outcomes


def _extras(attrs: dict[str, Any]) -> dict[str, Any]:
    row = {}
    for column, (key, sub) in _EXTRA_SOURCES.items():
        value = attrs.get(key)
        if sub is not None:
            value = (value or {}).get(sub)
        row[column] = value
    config, geometry = attrs.get("config") or {}, attrs.get("geometry") or {}
    replicas = attrs.get("replicas") or {}
    row["dem_approach"] = config.get("approach", "release")
    row["dem_replicas"] = len(replicas.get("replicas", [])) or 1
    row["dem_wall_s"] = replicas.get("wall_s", row["dem_wall_s"])
    for q in verdict.AVERAGED:
        row[f"dem_{q}_spread"] = (replicas.get("spread") or {}).get(q)
    target = replicas.get("target") or {}
    row.update(dem_target_velocity_m_s=target.get("velocity_m_s"), dem_target_depth_m=target.get("depth_m"),
               dem_target_density_kg_m3=target.get("bulk_density_kg_m3"), dem_approach_source=target.get("source"),
               dem_depth_over_dmax=geometry.get("depth_over_dmax"))
    if target:
        matches = [r["match"] for r in replicas.get("replicas", [])]
        for key in ("velocity", "depth", "density"):  # the worst replica's
            devs = [m[f"{key}_rel_dev"] for m in matches if verdict.number(m[f"{key}_rel_dev"]) == m[f"{key}_rel_dev"]]
            row[f"dem_{key}_match_rel_dev"] = max(devs, key=abs) if devs else None
        row["dem_approach_ok"] = bool(replicas.get("approach_ok"))
    return row


def _replica_means(reduced: dict[str, Any], attrs: dict[str, Any]) -> dict[str, Any]:
    """The stored replica's results row with the replicas' means of the averaged quantities."""
    return {**reduced, **((attrs.get("replicas") or {}).get("mean") or {})}


def collect_dem_results(out_dir: Path) -> pd.DataFrame:
    """``dem_results.csv``: one row per run file with a ``/dem`` (module docstring). A replicate
    is stale when the fingerprint of its run's current inputs, at the scale it was run with,
    differs from the one it holds."""
    rows = []
    for path in run_files(out_dir):
        record = read_dem(path)
        if record is None:
            continue
        extra = []
        try:
            _, fingerprint = run_spec(path, scale=record.attrs.get("config", {}).get("scale"))
            if record.attrs.get("dem_fingerprint") != fingerprint:
                extra.append("dem_stale")
        except (InputError, OSError, ValueError, KeyError):
            extra.append("dem_stale")
        replicas = record.attrs.get("replicas") or {}
        if replicas.get("target") and not replicas.get("approach_ok"):
            extra.append("dem_approach_mismatch")
        rows.append({**results_row(_replica_means(record.reduced, record.attrs), extra), **_extras(record.attrs)})
    table = results_table(rows)
    extras = pd.DataFrame([{c: r.get(c) for c in DEM_EXTRA_COLUMNS} for r in sorted(rows, key=lambda r: r["run_id"])],
                          columns=list(DEM_EXTRA_COLUMNS))
    return pd.concat([table, extras], axis=1)[list(RESULTS_COLUMNS) + list(DEM_EXTRA_COLUMNS)]


def fit_on_replicates(dem_results: pd.DataFrame, results: pd.DataFrame) -> tuple[float, str]:
    """alpha_u of eq. 5 fitted on the replicates' h1/h0, else on the experiments'; with where from."""
    from pipeline.analytical.calibration import fit_alpha_u
    from pipeline.analytical.tables import numeric_column, open_fraction

    for table, source in ((dem_results, "the DEM replicates"), (results, "the experiments")):
        try:
            fit = fit_alpha_u(numeric_column(table, "froude"), open_fraction(table),
                              numeric_column(table, "shock_depth_ratio"))
        except ValueError:
            continue
        return fit.alpha_u, f"alpha_u = {fit.alpha_u:.4g} ± {fit.alpha_u_se:.2g} fitted on {fit.n_points} of {source}"
    return math.nan, "alpha_u not fitted: no shock-depth ratio h1/h0 in the replicates or the experiments"


def write_dem_tables(out_dir: Path) -> DemTables:
    """Write ``OUT/dem_results.csv`` and ``OUT/comparison.csv`` (module docstring)."""
    from pipeline.analytical.tables import comparison_table

    out_dir = Path(out_dir)
    tables = DemTables()
    dem_results = collect_dem_results(out_dir)
    tables.dem_results = dem_results
    path = out_dir / DEM_RESULTS_CSV
    tables.written[path] = write_text_if_changed(path, csv_text(dem_results))
    results = collect_results(out_dir)
    alpha_u, how = fit_on_replicates(dem_results, results)
    comparison = comparison_table(results, alpha_u=alpha_u, dem_results=dem_results)
    tables.comparison = comparison
    path = out_dir / COMPARISON_CSV
    tables.written[path] = write_text_if_changed(path, csv_text(comparison))
    deviation = comparison["dem_max_abs_momentum_rel_dev"].dropna()
    tables.lines.append(how)
    if len(deviation):
        tables.lines.append(f"maximum |eq. 5 - DEM| / DEM over the replicates: {100 * float(deviation.iloc[0]):.1f} % "
                            f"(reference paper: < {DEVIATION_PERCENT} %)")
    for written_path, written in tables.written.items():
        tables.lines.append(f"{written_path}: {'written' if written else 'unchanged'}")
    return tables


