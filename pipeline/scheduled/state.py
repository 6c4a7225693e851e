"""When the report must be rebuilt: the fingerprint of its inputs, kept in ``OUT``.

The report reads the run files, the campaign tables and the failures of the runs that could not
be ingested. Its *input fingerprint* is the sha256 of: the package version; each run file's
name, size and mtime (a stage that skips a run does not touch its file, one that redoes it
replaces it); the bytes of the tables in ``OUT``; and the failed runs with their messages.

``pipeline run`` rebuilds the report when the fingerprint differs from the one recorded after
the last successful build in ``OUT/.pipeline-run-state.json`` (written atomically), or when
``index.html`` or ``report.pdf`` is missing. A run killed during the report build never records
its fingerprint, so the next run builds the report again.
"""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

from pipeline import __version__
from pipeline.atomic import write_text

STATE_NAME = ".pipeline-run-state.json"
#: Tables in OUT that the report reads.
REPORT_TABLES = ("results.csv", "fig3_alpha_vs_b_dmax.csv", "alpha2_bands.csv", "comparison.csv",
                 "dem_results.csv", "dem_sweep.csv", "dem_work_precision.csv")
#: What the report writes (relative to OUT).
REPORT_FILES = ("report/index.html", "report/report.pdf")


def report_fingerprint(out_dir: Path, failures: dict[str, str]) -> str:
    """The sha256 of what the report is built from (module docstring).

    Parameters
    ----------
    out_dir : Path
    failures : dict of str to str
        Run id -> message, for runs that failed in a stage (they are shown in the report).
    """
    out_dir = Path(out_dir)
    runs = []
    for path in sorted((out_dir / "runs").glob("*.h5")):
        if not path.name.startswith("."):
            stat = path.stat()
            runs.append([path.name, stat.st_size, stat.st_mtime_ns])
    tables = {}
    for name in REPORT_TABLES:
        try:
            tables[name] = hashlib.sha256((out_dir / name).read_bytes()).hexdigest()
        except OSError:
            tables[name] = None
    text = json.dumps({"package_version": __version__, "runs": runs, "tables": tables,
                       "failures": failures}, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()


def read_state(out_dir: Path) -> dict:
    """The recorded state (``{}`` when absent or unreadable)."""
    try:
        data = json.loads((Path(out_dir) / STATE_NAME).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}
    return data if isinstance(data, dict) else {}


def write_state(out_dir: Path, state: dict) -> None:
    """Record the state atomically (temporary file + rename)."""
    write_text(Path(out_dir) / STATE_NAME, json.dumps(state, sort_keys=True, indent=1) + "\n")


def report_is_current(out_dir: Path, fingerprint: str) -> bool:
    """Whether the report exists and was built from inputs with this fingerprint."""
    out_dir = Path(out_dir)
    if not all((out_dir / name).is_file() for name in REPORT_FILES):
        return False
    return read_state(out_dir).get("report_fingerprint") == fingerprint
