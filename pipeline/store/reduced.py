"""``/reduced`` of a run file (format ``flume-reduced/1``; docs/run_file.md), and ``/dem/reduced``
of its replicate, written and read by the same functions.

Layout::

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
"""
from __future__ import annotations

import json
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pipeline import __version__
from pipeline.store.run_file import (
    atomic_h5,
    attr_text,
    attr_value,
    json_default,
    stored_fingerprint,
)

REDUCED_GROUP = "reduced"
REDUCED_FORMAT = "flume-reduced/1"


def write_reduced(path: Path, reduced, fingerprint: str, *, rules: dict | None = None,
                  rule_codes: dict | None = None) -> None:
    """Replace the ``/reduced`` group of a run file, atomically (:func:`atomic_h5`)."""
    with atomic_h5(path, mode="a") as h5:
        if REDUCED_GROUP in h5:
            del h5[REDUCED_GROUP]
        write_reduced_group(h5.create_group(REDUCED_GROUP, track_order=True), reduced, fingerprint,
                            rules=rules, rule_codes=rule_codes)


def write_reduced_group(group, reduced, fingerprint: str | None = None, *, rules: dict | None = None,
                        rule_codes: dict | None = None) -> None:
    """Fill an empty HDF5 group with a reduction: ``/reduced`` of an experiment, or
    ``/dem/reduced`` of its replicate (which has no fingerprint of its own).

    ``reduced`` is a :class:`pipeline.reduce.reduction.ReducedRun` (its ``values``, ``flags``,
    ``options``, ``details`` and ``datasets``); ``rules`` the reduction's rules in words and
    ``rule_codes`` the names of the ``profile_rule`` codes, stored beside them."""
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
    if rules is not None:
        group.attrs["rules"] = json.dumps(rules, sort_keys=True)
    for name, data in reduced.datasets.items():
        ds = group.create_dataset(name, data=data)
        if name == "profile_rule" and rule_codes is not None:
            ds.attrs["codes"] = json.dumps({str(k): v for k, v in rule_codes.items()})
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
