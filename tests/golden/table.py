"""The golden table of the bundled example campaign: how it is built, read and compared.

The table holds, per run, the reduced values of ``pipeline example CAMPAIGN`` (the default seed,
sensor noise and video) after ``pipeline ingest CAMPAIGN --out OUT`` and ``pipeline reduce OUT``:
the columns of :data:`COLUMNS` as ``OUT/results.csv`` gives them (10 significant digits).
``test_golden.py`` compares a fresh reduction with it; ``regenerate.py`` rewrites it.
"""
from __future__ import annotations

import contextlib
import io
import math
from pathlib import Path

import pandas as pd

from pipeline import cli
from pipeline.reduce.results import csv_text

GOLDEN_CSV = Path(__file__).with_name("example_results.csv")

#: Measured values of the golden table (results.csv names), each followed by its ``_u``:
#: v, h, rho, Fr, P_peak, F'_peak, alpha1, alpha2, runup, runup/h and h1/h0.
MEASURED = ("velocity_m_s", "depth_m", "density_kg_m3", "froude", "p_peak_pa", "f_peak_n_per_m",
            "alpha1", "alpha2", "runup_m", "runup_ratio", "shock_depth_ratio")
#: Text columns, compared exactly.
TEXT = ("run_id", "flags", "velocity_source", "depth_source", "density_source")
COLUMNS = ("run_id", *(name for m in MEASURED for name in (m, f"{m}_u")), "flags",
           "velocity_source", "depth_source", "density_source")

#: Relative tolerance of the comparison: far tighter than any truth check of the reduction
#: (those allow 0.1 % and more), loose enough for the last of the 10 digits results.csv keeps
#: and for floating-point summation order.
REL_TOL = 1e-6
#: Absolute tolerance, for values that are exactly 0 (an uncertainty taken as exact).
ABS_TOL = 1e-12


def reduce_example(work: Path) -> pd.DataFrame:
    """Write the example campaign into ``work/campaign``, ingest and reduce it into
    ``work/out`` through the real command line; the golden columns of its results.csv."""
    campaign, out = work / "campaign", work / "out"
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()) as err:
        for argv in (["example", str(campaign)], ["ingest", str(campaign), "--out", str(out)],
                     ["reduce", str(out)]):
            code = cli.main(argv)
            if code != 0:
                raise RuntimeError(f"pipeline {' '.join(argv)} exited {code}: {err.getvalue()[-2000:]}")
    return read_table(out / "results.csv")


def read_table(path: Path) -> pd.DataFrame:
    """The golden columns of a results.csv-like file, sorted by run id: text columns as text
    (empty fields ""), the others as float (empty fields NaN)."""
    table = pd.read_csv(path, dtype=str, keep_default_na=False).loc[:, list(COLUMNS)]
    for column in COLUMNS:
        if column not in TEXT:
            table[column] = pd.to_numeric(table[column].replace("", None), errors="raise").astype(float)
    return table.sort_values("run_id", kind="stable").reset_index(drop=True)


def read_golden(path: Path = GOLDEN_CSV) -> pd.DataFrame:
    return read_table(path)


def write_golden(table: pd.DataFrame, path: Path = GOLDEN_CSV) -> None:
    path.write_text(csv_text(table), encoding="utf-8", newline="")


def differences(fresh: pd.DataFrame, golden: pd.DataFrame) -> list[str]:
    """Every cell where ``fresh`` departs from ``golden`` (rows by run id), in words."""
    problems = []
    if list(fresh["run_id"]) != list(golden["run_id"]):
        return [f"run ids differ: {list(fresh['run_id'])} vs golden {list(golden['run_id'])}"]
    for column in COLUMNS[1:]:
        for run_id, new, old in zip(golden["run_id"], fresh[column], golden[column], strict=True):
            if column in TEXT:
                same = new == old
            else:
                new, old = float(new), float(old)
                same = (math.isnan(new) and math.isnan(old)) or math.isclose(new, old, rel_tol=REL_TOL,
                                                                             abs_tol=ABS_TOL)
            if not same:
                problems.append(f"{run_id} {column}: {new!r}, golden {old!r}")
    return problems
