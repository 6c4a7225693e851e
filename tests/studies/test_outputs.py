"""dem_sweep.csv, dem_sweep_fit.json and dem_work_precision.csv: columns, atomic writes, errors."""
from __future__ import annotations

import json

import numpy as np
import pandas as pd
import pytest
from studies.support import synthetic_table

from pipeline.report.inputs import WORK_PRECISION_CSV as REPORT_WORK_PRECISION_CSV
from pipeline.scheduled.state import REPORT_TABLES
from pipeline.studies.convergence import (
    WORK_PRECISION_COLUMNS,
    WORK_PRECISION_CSV,
    work_precision_table,
    write_work_precision,
)
from pipeline.studies.sweep import SWEEP_COLUMNS, SWEEP_CSV, SWEEP_FIT_JSON, fit_sweep, write_sweep


def test_the_report_reads_the_files_the_studies_write():
    assert WORK_PRECISION_CSV == REPORT_WORK_PRECISION_CSV
    assert {SWEEP_CSV, WORK_PRECISION_CSV} <= set(REPORT_TABLES)  # the report's fingerprint


def test_sweep_csv_has_the_documented_columns_and_the_fit_json_its_fields(tmp_path):
    table, fit = fit_sweep(synthetic_table(alpha_u=0.5))
    csv, fit_json = write_sweep(tmp_path, table, fit, options={"k": 1.0})
    back = pd.read_csv(csv)
    assert list(back.columns) == list(SWEEP_COLUMNS)
    assert len(back) == len(table)
    np.testing.assert_allclose(back["alpha_u"], 0.5, atol=1e-6)
    record = json.loads(fit_json.read_text())
    assert fit_json.name == SWEEP_FIT_JSON
    assert record["alpha_u"] == pytest.approx(0.5, abs=1e-6)
    assert record["counts"]["yes"] == len(table) and record["paper_deviation"] == 0.156
    assert record["options"] == {"k": 1.0}
    assert [p.name for p in tmp_path.iterdir()] == sorted([SWEEP_CSV, SWEEP_FIT_JSON]) or \
        {p.name for p in tmp_path.iterdir()} == {SWEEP_CSV, SWEEP_FIT_JSON}  # no temporaries left


def _level(scale, fraction, time, f_peak, runup, velocity):
    return {"grain_scale": scale, "dt_fraction": fraction, "dt_s": fraction * 1e-3,
            "run_time_s": time, "f_peak_n_per_m": f_peak, "runup_m": runup,
            "front_velocity_m_s": velocity, "n_spheres": int(1000 / scale**3), "flags": ""}


def test_errors_are_relative_to_the_finest_run_which_has_none(tmp_path):
    rows = [_level(1.5, 0.1, 1.0, 110.0, 0.09, 1.0), _level(0.75, 0.05, 8.0, 101.0, 0.102, 1.0),
            _level(0.75, 0.01, 40.0, 100.0, 0.1, 1.0), _level(1.5, 0.01, 5.0, 104.0, 0.095, 1.01),
            {"grain_scale": 0.5, "dt_fraction": 0.01, "flags": "dem_failed: boom"}]
    table = work_precision_table(rows)
    assert list(table.columns) == list(WORK_PRECISION_COLUMNS)
    assert table["reference"].tolist() == [False, False, True, False, False]  # the failed level is not
    assert table.loc[2, ["error_f_peak", "error_runup", "error_front_velocity"]].tolist() == [0, 0, 0]
    assert table.loc[0, "error_f_peak"] == pytest.approx(0.10)
    assert table.loc[1, "error_runup"] == pytest.approx(0.02)
    assert table.loc[3, "error_front_velocity"] == pytest.approx(0.01)
    assert np.isnan(table.loc[4, "error_f_peak"])
    path = write_work_precision(tmp_path, table)
    assert list(pd.read_csv(path).columns) == list(WORK_PRECISION_COLUMNS)
