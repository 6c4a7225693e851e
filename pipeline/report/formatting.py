"""Numbers as text: values with uncertainties, units in headers, the results table's layout.

Presentation only: values are shown, scaled to a readable unit where the header says so
(e.g. ``P_peak (kPa)``), never recomputed.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from numbers import Integral
from typing import Any

#: Shown for a value that is absent or could not be determined.
MISSING = "—"

#: The results table: (column in results.csv, header with unit, scale to the shown unit).
#: Measured values are shown as "value ± u" from the column ``<name>_u`` when present.
RESULTS_LAYOUT: tuple[tuple[str, str, float], ...] = (
    ("run_id", "run", 1.0),
    ("barrier_type", "barrier", 1.0),
    ("inclination_deg", "θ (deg)", 1.0),
    ("solid_fraction", "Cs (–)", 1.0),
    ("B", "B (–)", 1.0),
    ("b_over_dmax", "b/Dmax (–)", 1.0),
    ("density_kg_m3", "ρ (kg/m³)", 1.0),
    ("velocity_m_s", "v (m/s)", 1.0),
    ("depth_m", "h (mm)", 1e3),
    ("froude", "Fr (–)", 1.0),
    ("p_peak_pa", "P_peak (kPa)", 1e-3),
    ("f_peak_n_per_m", "F'_peak (N/m)", 1.0),
    ("alpha1", "α1 (–)", 1.0),
    ("alpha2", "α2 (–)", 1.0),
    ("runup_m", "runup (mm)", 1e3),
    ("runup_ratio", "runup/h (–)", 1.0),
    ("shock_depth_ratio", "h1/h0 (–)", 1.0),
    ("flags", "flags", 1.0),
)
TEXT_COLUMNS = ("run_id", "barrier_type", "flags")


def is_number(value: Any) -> bool:
    """True for a finite real number (not NaN, not text)."""
    try:
        return math.isfinite(float(value))
    except (TypeError, ValueError):
        return False


def format_number(value: Any, digits: int = 4) -> str:
    """``value`` with ``digits`` significant digits; :data:`MISSING` when absent or NaN."""
    if is_number(value):
        return f"{float(value):.{digits}g}"
    if value is None or isinstance(value, float) or value == "":
        return MISSING if value is None or value == "" or math.isnan(value) else str(value)
    return str(value)


def format_value(value: Any, digits: int = 6) -> str:
    """Any stored value as plain text, never a Python repr.

    None, NaN and "" are :data:`MISSING`; booleans yes/no; integers in full, other numbers with
    ``digits`` significant digits; lists joined with ", "; mappings as "key: value" pairs joined
    with "; " (nested keys dotted, :func:`flatten`).

    Examples
    --------
    >>> format_value({"lowpass_hz": None, "window": {"s": 0.02}, "sensors": ["P1", "P2"]})
    'lowpass_hz: —; window.s: 0.02; sensors: P1, P2'
    """
    if hasattr(value, "tolist") and not isinstance(value, str):  # numpy scalars and arrays
        value = value.tolist()
    if value is None or value == "":
        return MISSING
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, Integral):
        return str(value)
    if isinstance(value, float):
        return format_number(value, digits)
    if isinstance(value, Mapping):
        return "; ".join(f"{key}: {text}" for key, text in flatten(value, digits=digits)) or MISSING
    if isinstance(value, list | tuple | set):
        return ", ".join(format_value(item, digits) for item in value) or MISSING
    return str(value)


def flatten(mapping: Mapping, prefix: str = "", digits: int = 6) -> list[tuple[str, str]]:
    """(dotted key, :func:`format_value` text) per leaf of a nested mapping, in its order.

    Examples
    --------
    >>> flatten({"video": {"fps": 240.0, "flags": []}, "seed": 7})
    [('video.fps', '240'), ('video.flags', '—'), ('seed', '7')]
    """
    rows: list[tuple[str, str]] = []
    for key, value in mapping.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping) and value:
            rows += flatten(value, f"{name}.", digits)
        else:
            rows.append((name, format_value(value, digits)))
    return rows


def format_value_u(value: Any, u: Any, scale: float = 1.0) -> str:
    """``"value ± u"``: u with two significant digits, the value rounded to the same place.

    Examples
    --------
    >>> format_value_u(2.49914, 0.014221)
    '2.499 ± 0.014'
    >>> format_value_u(21029.4, 211.1, 1e-3)
    '21.03 ± 0.21'
    """
    if not is_number(value):
        return MISSING
    value = float(value) * scale
    if not is_number(u) or float(u) == 0.0:
        return format_number(value)
    u = abs(float(u) * scale)
    place = 1 - math.floor(math.log10(u))  # decimals that keep two significant digits of u
    if place <= 0:
        return f"{round(value, place):.0f} ± {round(u, place):.0f}"
    return f"{value:.{place}f} ± {u:.{place}f}"


def results_rows(table) -> tuple[list[str], list[list[str]]]:
    """Header and text rows of the results table (:data:`RESULTS_LAYOUT`; absent columns skipped).

    Parameters
    ----------
    table : pandas.DataFrame
        results.csv as read.

    Returns
    -------
    header : list of str
    rows : list of list of str
    """
    layout = [entry for entry in RESULTS_LAYOUT if entry[0] in table.columns]
    header = [label for _, label, _ in layout]
    rows = []
    for record in table.to_dict("records"):
        row = []
        for name, _, scale in layout:
            value = record.get(name)
            if name == "flags":
                row.append(", ".join(f for f in str(value).split(";") if f) if isinstance(value, str) else "")
            elif name in TEXT_COLUMNS:
                row.append(MISSING if value is None or value != value else str(value))
            elif f"{name}_u" in record:
                row.append(format_value_u(value, record.get(f"{name}_u"), scale))
            else:
                row.append(format_number(float(value) * scale if is_number(value) else value))
        rows.append(row)
    return header, rows
