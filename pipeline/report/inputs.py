"""What the report reads from an output folder OUT, and what it found missing.

Everything is optional: a run file may be absent (ingest failed), unreadable, or lack
``/reduced``; the campaign tables (``results.csv``, ``fig3_alpha_vs_b_dmax.csv``,
``alpha2_bands.csv``, ``comparison.csv``) may not have been written. :func:`load_inputs`
collects what exists and a list of what is missing, in words, for the report to show.
Nothing here is written, and the campaign folder is only read (run.toml of a run whose ingest
failed, to show why; the video for key frames).
"""
from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.run import Run
from pipeline.store import DEM_GROUP, group_names, read_reduced, read_reduced_series, read_run

RESULTS_CSV = "results.csv"
FIG3_CSV = "fig3_alpha_vs_b_dmax.csv"
BANDS_CSV = "alpha2_bands.csv"
COMPARISON_CSV = "comparison.csv"
#: Where a DEM work-precision study would be read from (absent until the DEM stage writes it).
WORK_PRECISION_CSV = "dem_work_precision.csv"
#: Flags of results.csv that mean a run failed or was not reduced (pipeline.reduce.stage).
FAILURE_FLAGS = ("reduce_failed", "not_reduced", "unreadable_run_file", "reduced_stale")
#: Datasets of ``/reduced`` the per-run figures plot.
REDUCED_SERIES = ("time_s", "force_per_width_n_per_m", "lowest_sensor_filtered_pa")


@dataclass
class RunInputs:
    """One run as the report sees it.

    Attributes
    ----------
    run_id : str
    path : Path or None
        The run file, if one exists.
    run : Run or None
        The run file's content (None when absent or unreadable).
    reduced : dict or None
        ``/reduced`` attributes (JSON ones parsed), None when not reduced.
    series : dict of ndarray
        ``/reduced`` time series (:data:`REDUCED_SERIES`), empty when not reduced.
    has_dem : bool
        Whether the run file holds a ``/dem`` replicate.
    error : str
        Why the run could not be read or was not ingested ("" when it was).
    """

    run_id: str
    path: Path | None = None
    run: Run | None = None
    reduced: dict[str, Any] | None = None
    series: dict[str, np.ndarray] = field(default_factory=dict)
    has_dem: bool = False
    error: str = ""

    @property
    def failed(self) -> bool:
        """True when the run has no readable run file."""
        return self.run is None


@dataclass
class CampaignInputs:
    """Everything the report found in OUT (and the campaign folder, when given)."""

    out_dir: Path
    campaign_dir: Path | None = None
    runs: list[RunInputs] = field(default_factory=list)
    results: pd.DataFrame | None = None
    fig3: pd.DataFrame | None = None
    bands: pd.DataFrame | None = None
    comparison: pd.DataFrame | None = None
    work_precision: pd.DataFrame | None = None
    missing: list[str] = field(default_factory=list)
    table_hashes: dict[str, str] = field(default_factory=dict)

    def run(self, run_id: str) -> RunInputs | None:
        """The run of that id, or None."""
        return next((r for r in self.runs if r.run_id == run_id), None)


def sha256_of(path: Path) -> str:
    """sha256 of a (small) file, hex."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def load_run(path: Path) -> RunInputs:
    """Read one run file; an unreadable one gives a :class:`RunInputs` with ``error`` set."""
    run_id = path.stem
    try:
        run = read_run(path)
        reduced = read_reduced(path)
        series = read_reduced_series(path, REDUCED_SERIES) if reduced is not None else {}
        has_dem = DEM_GROUP in group_names(path)
    except (OSError, KeyError, ValueError) as exc:
        return RunInputs(run_id, path=path, error=f"cannot read {path.name} ({exc}); ingest the run again")
    return RunInputs(run.run_id or run_id, path=path, run=run, reduced=reduced, series=series, has_dem=has_dem)


def recorded_campaign(runs: list[RunInputs]) -> Path | None:
    """The campaign folder the run files were ingested from (their ``campaign_dir`` attribute),
    when they all name the same one and it still exists; else None."""
    named = {str(r.run.attrs.get("campaign_dir", "")) for r in runs if r.run is not None}
    if len(named) == 1 and (folder := named.pop()) and Path(folder).is_dir():
        return Path(folder)
    return None


def _read_table(out_dir: Path, name: str, missing: list[str], hint: str, hashes: dict[str, str]) -> pd.DataFrame | None:
    path = out_dir / name
    if not path.is_file():
        missing.append(f"{name} is absent ({hint})")
        return None
    try:
        table = pd.read_csv(path, keep_default_na=True)
    except (OSError, ValueError) as exc:
        missing.append(f"{name} cannot be read ({exc})")
        return None
    hashes[name] = sha256_of(path)
    return table


def _ingest_failure(campaign_dir: Path, run_id: str) -> str:
    """Why a campaign run folder has no run file: its manifest error, or a general message."""
    from pipeline.errors import InputError
    from pipeline.manifest import load_run_manifest

    try:
        load_run_manifest(campaign_dir / run_id, campaign_dir)
    except InputError as exc:
        return f"not ingested: {exc}"
    except Exception as exc:  # noqa: BLE001 - the report only shows the reason
        return f"not ingested: {type(exc).__name__}: {exc}"
    return "no run file in OUT/runs: ingest failed or was not run (see the ingest log)"


def load_inputs(out_dir: Path, campaign_dir: Path | None = None) -> CampaignInputs:
    """Collect the report's inputs from ``out_dir`` (and run folders of ``campaign_dir``).

    Parameters
    ----------
    out_dir : Path
        The output folder (``OUT``).
    campaign_dir : Path, optional
        The campaign folder, read-only: run folders without a run file are listed as failed
        runs, and videos are read for key frames.

    Returns
    -------
    CampaignInputs
    """
    out_dir = Path(out_dir)
    inputs = CampaignInputs(out_dir=out_dir, campaign_dir=campaign_dir)
    runs_dir = out_dir / "runs"
    paths = sorted(p for p in runs_dir.glob("*.h5") if not p.name.startswith(".")) if runs_dir.is_dir() else []
    if not paths:
        inputs.missing.append("OUT/runs holds no run files (run “pipeline ingest CAMPAIGN --out OUT”)")
    inputs.runs = [load_run(p) for p in paths]
    if campaign_dir is None:
        campaign_dir = inputs.campaign_dir = recorded_campaign(inputs.runs)
    known = {r.run_id for r in inputs.runs}
    if campaign_dir is not None:
        from pipeline.stages import discover_runs

        if Path(campaign_dir).is_dir():
            for folder in discover_runs(Path(campaign_dir), exclude=out_dir):
                if folder.name not in known:
                    inputs.runs.append(RunInputs(folder.name, error=_ingest_failure(Path(campaign_dir), folder.name)))
                    known.add(folder.name)
        else:
            inputs.missing.append(f"the campaign folder {campaign_dir} does not exist (key frames are skipped)")
    hashes = inputs.table_hashes
    inputs.results = _read_table(out_dir, RESULTS_CSV, inputs.missing, "run “pipeline reduce OUT”", hashes)
    inputs.fig3 = _read_table(out_dir, FIG3_CSV, inputs.missing, "written by “pipeline reduce OUT”", hashes)
    inputs.bands = _read_table(out_dir, BANDS_CSV, inputs.missing, "written by “pipeline reduce OUT”", hashes)
    inputs.comparison = _read_table(out_dir, COMPARISON_CSV, inputs.missing, "run “pipeline model fit OUT”", hashes)
    if (out_dir / WORK_PRECISION_CSV).is_file():
        inputs.work_precision = _read_table(out_dir, WORK_PRECISION_CSV, inputs.missing, "", hashes)
    if inputs.results is not None and "run_id" in inputs.results:
        for run_id in inputs.results["run_id"].astype(str):
            if run_id not in known:  # listed in results but without a run file now
                inputs.runs.append(RunInputs(run_id, error="listed in results.csv but has no run file in OUT/runs"))
                known.add(run_id)
    inputs.runs.sort(key=lambda r: r.run_id)
    return inputs


def result_flags(inputs: CampaignInputs, run_id: str) -> list[str]:
    """The flags of a run's results.csv row (empty without one)."""
    table = inputs.results
    if table is None or "run_id" not in table or "flags" not in table:
        return []
    rows = table.loc[table["run_id"].astype(str) == run_id, "flags"]
    if rows.empty or not isinstance(rows.iloc[0], str):
        return []
    return [f for f in rows.iloc[0].split(";") if f]


def failure_of(inputs: CampaignInputs, run: RunInputs) -> str:
    """Why a run failed, in words; ``""`` when it did not."""
    if run.error:
        return run.error
    bad = [f for f in result_flags(inputs, run.run_id) if f in FAILURE_FLAGS]
    if bad:
        return "results.csv flags: " + ", ".join(bad)
    return ""
