"""The reduction's outputs: the ``/reduced`` group of each run file and ``OUT/results.csv``
(+ ``results.parquet``), whose first columns are a contract (README, Commands).

``/reduced`` is written by :func:`write_reduced` through :mod:`pipeline.store.reduced` (its
layout: docs/run_file.md), with this module's rules in words (:data:`RULES`) beside the values.

``results.csv`` columns, in order: :data:`CONTRACT_COLUMNS` (contract), :data:`U_COLUMNS` (the
standard uncertainty of each measured value, ``<name>_u``), ``flags`` (short codes joined by
``;``), then :data:`EXTRA_COLUMNS`. Empty fields are values that could not be determined.
"""
from __future__ import annotations

import io
import math
from pathlib import Path
from typing import Any

import pandas as pd

from pipeline.atomic import replacing, write_text
from pipeline.reduce import impact
from pipeline.reduce import signal as sig
from pipeline.reduce.impact import RULE_NAMES
from pipeline.reduce.reduction import BASAL_PAIR_TOLERANCE_M, ReducedRun
from pipeline.reduce.uncertainty import DEFAULT_GAIN_REL_U
from pipeline.store import reduced as store_reduced

#: README, Commands, in this order (contract).
CONTRACT_COLUMNS = (
    "run_id", "barrier_type", "inclination_deg", "solid_fraction", "B", "b_over_dmax",
    "density_kg_m3", "velocity_m_s", "depth_m", "froude", "p_peak_pa", "f_peak_n_per_m",
    "alpha1", "alpha2", "runup_m", "runup_ratio",
)
#: The measured values of the contract columns, whose standard uncertainty follows as ``<name>_u``.
MEASURED_COLUMNS = (
    "density_kg_m3", "velocity_m_s", "depth_m", "froude", "p_peak_pa", "f_peak_n_per_m",
    "alpha1", "alpha2", "runup_m", "runup_ratio",
)
U_COLUMNS = tuple(f"{name}_u" for name in MEASURED_COLUMNS)
FLAGS_COLUMN = "flags"
#: After the flags (not contract; kept stable): what else the reduction found.
EXTRA_COLUMNS = (
    "shock_depth_m", "shock_depth_m_u", "shock_depth_ratio", "shock_depth_ratio_u",
    "static_f_n_per_m", "static_f_n_per_m_u",
    "pore_pressure_ratio", "pore_pressure_ratio_u", "pore_pressure_ratio_time_s",
    "arrival_time_s", "impact_time_video_s", "p_peak_time_s", "f_peak_time_s",
    "p_peak_raw_pa", "p_peak_sensor", "n_barrier_sensors", "lowpass_hz",
    "velocity_source", "depth_source", "density_source",
)
RESULTS_COLUMNS = CONTRACT_COLUMNS + U_COLUMNS + (FLAGS_COLUMN,) + EXTRA_COLUMNS
TEXT_COLUMNS = ("run_id", "barrier_type", FLAGS_COLUMN, "p_peak_sensor", "velocity_source",
                "depth_source", "density_source")

#: The rules, in words, stored with every /reduced group (formatted from the constants they state).
RULES = {
    "filter": f"Butterworth order {sig.FILTER_ORDER}, zero phase (sosfiltfilt); cutoff [reduce] lowpass_hz or "
              f"min(rate/{1 / sig.DEFAULT_CUTOFF_FRACTION:g}, {sig.DEFAULT_CUTOFF_MAX_HZ:g} Hz)",
    "arrival": f"first t >= 0 where the filtered lowest barrier sensor exceeds max({impact.ARRIVAL_SIGMAS:g} sigma_noise, "
               f"{100 * impact.ARRIVAL_FRACTION:g} % of its max)",
    "p_peak": "max of the filtered lowest barrier sensor within frontal_window_s after arrival, 3-point parabola",
    "profile": "linear between sensors; two lowest extended to the bed (>= 0); two highest loaded extended to zero, "
               f"cut at the next sensor; unloaded sensors (< max({impact.LOAD_SIGMAS:g} sigma, "
               f"{100 * impact.LOAD_FLOOR_FRACTION:g} % of max)) count as zero; "
               "one loaded sensor: linear to zero at the video face height, else at the midpoint to the next sensor; "
               "clipped at the barrier height",
    "f_peak": f"vertex of a least-squares parabola within {1000 * impact.FORCE_FIT_HALF_WIDTH_S:g} ms of the highest "
              "F'(t) sample (narrowed for sharp peaks)",
    "static": "mean F' over the last static_window_s of the record, starting >= static_min_delay_s after arrival",
    "pore_pressure_ratio": f"u/sigma of basal sensors at the same x ({1000 * BASAL_PAIR_TOLERANCE_M:g} mm), "
                           "at the peak of sigma",
    "uncertainty": "linear propagation: sensor noise (pre-trigger, filtered), gain (gain_rel_u, default "
                   f"{100 * DEFAULT_GAIN_REL_U:g} %), video fit and pixel size, overrides' _u, bulk_density_kg_m3_u",
}


# --------------------------------------------------------------------------------------------
# /reduced in the run file
# --------------------------------------------------------------------------------------------


def write_reduced(path: Path, reduced: ReducedRun, fingerprint: str) -> None:
    """Replace ``/reduced`` of a run file with a reduction and the rules it followed (atomic)."""
    store_reduced.write_reduced(path, reduced, fingerprint, rules=RULES, rule_codes=RULE_NAMES)


def results_row(reduced: dict[str, Any], extra_flags: list[str] | tuple[str, ...] = ()) -> dict[str, Any]:
    """One results row (:data:`RESULTS_COLUMNS`) from ``/reduced`` attributes or a
    :class:`ReducedRun`'s values plus its flags."""
    row: dict[str, Any] = {}
    for column in RESULTS_COLUMNS:
        if column == FLAGS_COLUMN:
            continue
        value = reduced.get(column)
        if column in TEXT_COLUMNS:
            row[column] = "" if value is None else str(value)
        else:
            try:
                row[column] = float(value)
            except (TypeError, ValueError):
                row[column] = math.nan
    flags = list(reduced.get("flags") or [])
    flags += [f for f in extra_flags if f not in flags]
    row[FLAGS_COLUMN] = ";".join(flags)
    return row


def results_table(rows: list[dict[str, Any]]) -> pd.DataFrame:
    """The results table: exactly :data:`RESULTS_COLUMNS`, one row per run, sorted by run_id."""
    table = pd.DataFrame(rows, columns=list(RESULTS_COLUMNS))
    if len(table):
        table = table.sort_values("run_id", kind="stable").reset_index(drop=True)
    for column in RESULTS_COLUMNS:
        if column not in TEXT_COLUMNS:
            table[column] = pd.to_numeric(table[column], errors="coerce").astype(float)
    return table


def csv_text(table: pd.DataFrame) -> str:
    """The CSV text of a table: empty fields for NaN, 10 significant digits."""
    buffer = io.StringIO()
    table.to_csv(buffer, index=False, na_rep="", float_format="%.10g", lineterminator="\n")
    return buffer.getvalue()


def write_text_if_changed(path: Path, text: str) -> bool:
    """Write ``text`` atomically (temp file + rename) unless the file already holds it.

    Returns
    -------
    bool
        Whether the file was written.
    """
    path = Path(path)
    try:
        if path.read_text(encoding="utf-8") == text:
            return False
    except (OSError, UnicodeDecodeError):
        pass
    write_text(path, text)  # bytes as given: no newline translation
    return True


def write_parquet(path: Path, table: pd.DataFrame) -> bool:
    """Write the table as Parquet atomically when pyarrow is installed; returns whether written."""
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    with replacing(Path(path)) as tmp:
        table.to_parquet(tmp, index=False)
    return True
