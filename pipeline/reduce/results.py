"""The reduction's outputs: the ``/reduced`` group of each run file and ``OUT/results.csv``
(+ ``results.parquet``), whose first columns are a contract (README, Commands).

``/reduced`` (format ``flume-reduced/1``; plain h5py, JSON text for nested metadata)::

    attrs     every value of the results row (numbers as float64, NaN when absent; text as
              text), format, reduce_fingerprint, package_version, reduced_utc,
              flags (JSON list), options (JSON: the [reduce] options in effect),
              details (JSON: per-sensor cutoff, noise, thresholds, NaN counts, windows,
              integration weights), rules (JSON: the rules, in words)
    time_s                      s, the lowest barrier sensor's sample times
    force_per_width_n_per_m     F'(t), N/m
    profile_rule                int8 per sample; attrs ``codes`` (JSON) names them
    lowest_sensor_filtered_pa   the lowest barrier sensor, low-passed, Pa
    pore_pressure_ratio/<sensor>/time_s, ratio   u/sigma at a basal station

``results.csv`` columns, in order: :data:`CONTRACT_COLUMNS` (contract), :data:`U_COLUMNS` (the
standard uncertainty of each measured value, ``<name>_u``), ``flags`` (short codes joined by
``;``), then :data:`EXTRA_COLUMNS`. Empty fields are values that could not be determined.
"""
from __future__ import annotations

import io
import json
import math
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pandas as pd

from pipeline import __version__
from pipeline.atomic import replacing, write_text
from pipeline.reduce import impact
from pipeline.reduce import signal as sig
from pipeline.reduce.impact import RULE_NAMES
from pipeline.reduce.reduction import BASAL_PAIR_TOLERANCE_M, ReducedRun
from pipeline.reduce.uncertainty import DEFAULT_GAIN_REL_U
from pipeline.store import atomic_h5, attr_text, attr_value, json_default, stored_fingerprint

REDUCED_GROUP = "reduced"
REDUCED_FORMAT = "flume-reduced/1"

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
    """Replace the ``/reduced`` group of a run file, atomically (:func:`pipeline.store.atomic_h5`)."""
    with atomic_h5(path, mode="a") as h5:
        if REDUCED_GROUP in h5:
            del h5[REDUCED_GROUP]
        write_reduced_group(h5.create_group(REDUCED_GROUP, track_order=True), reduced, fingerprint)


def write_reduced_group(group, reduced: ReducedRun, fingerprint: str | None = None) -> None:
    """Fill an empty HDF5 group with a reduction (the module docstring's layout): ``/reduced`` of
    an experiment, or ``/dem/reduced`` of its replicate (which has no fingerprint of its own)."""
    for key, value in reduced.values.items():
        group.attrs[key] = attr_value(value)
    group.attrs["format"] = REDUCED_FORMAT
    if fingerprint is not None:
        group.attrs["reduce_fingerprint"] = fingerprint
    group.attrs["package_version"] = __version__
    group.attrs["reduced_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
    group.attrs["flags"] = json.dumps(reduced.flags)
    group.attrs["options"] = json.dumps(reduced.options, sort_keys=True, default=str)
    group.attrs["details"] = json.dumps(reduced.details, sort_keys=True, default=json_default)
    group.attrs["rules"] = json.dumps(RULES, sort_keys=True)
    for name, data in reduced.datasets.items():
        ds = group.create_dataset(name, data=data)
        if name == "profile_rule":
            ds.attrs["codes"] = json.dumps({str(k): v for k, v in RULE_NAMES.items()})
        ds.attrs["unit"] = _unit_of(name)


def reduced_attrs(group) -> dict[str, Any]:
    """The attributes of a group written by :func:`write_reduced_group`, JSON ones parsed."""
    attrs = {key: attr_text(value) for key, value in group.attrs.items()}
    for key in ("flags", "options", "details", "rules"):
        if isinstance(attrs.get(key), str):
            try:
                attrs[key] = json.loads(attrs[key])
            except ValueError:
                pass
    return attrs


def _unit_of(name: str) -> str:
    leaf = name.rsplit("/", 1)[-1]
    for suffix, unit in (("_s", "s"), ("_pa", "Pa"), ("_n_per_m", "N/m")):
        if leaf.endswith(suffix):
            return unit
    return "1"


def read_reduced(path: Path) -> dict[str, Any] | None:
    """The ``/reduced`` attributes of a run file (JSON attributes parsed), or None when the
    file has none or cannot be read."""
    try:
        with h5py.File(path, "r") as h5:
            if REDUCED_GROUP not in h5:
                return None
            return reduced_attrs(h5[REDUCED_GROUP])
    except (OSError, KeyError):
        return None


def read_reduced_series(path: Path, names: tuple[str, ...]) -> dict[str, np.ndarray]:
    """The ``/reduced`` datasets ``names`` that a run file holds (empty when not reduced).

    Raises
    ------
    OSError
        The file cannot be read.
    """
    with h5py.File(path, "r") as h5:
        group = h5.get(REDUCED_GROUP)
        return {} if group is None else {name: group[name][()] for name in names if name in group}


def stored_reduce_fingerprint(path: Path) -> str | None:
    """The stored reduce fingerprint of a run file, or None."""
    return stored_fingerprint(path, REDUCED_GROUP, "reduce_fingerprint")


# --------------------------------------------------------------------------------------------
# results.csv
# --------------------------------------------------------------------------------------------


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
