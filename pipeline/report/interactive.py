"""Series for the HTML page's zoomable views of a run's records (the static figure stays beside them).

A view is a JSON-able dict of panels; each panel holds its axis labels, lines (``y`` lists and
their times, each distinct time list once), point markers and vertical lines. The page's script (``reports/report.js``) draws them
on a canvas with zoom and pan. Records are kept at full resolution inside the impact window
(arrival - :data:`~pipeline.report.run_figures.ZOOM_BEFORE_S` to arrival +
:data:`~pipeline.report.run_figures.ZOOM_AFTER_S`), where the millisecond-scale peaks are, and
thinned to a min/max envelope elsewhere, which keeps every peak visible at any zoom.
"""
from __future__ import annotations

import numpy as np

from pipeline.report.inputs import RunInputs
from pipeline.report.run_figures import (
    ZOOM_AFTER_S,
    ZOOM_BEFORE_S,
    barrier_channels,
    envelope,
    filtered_channels,
    number,
)
from pipeline.report.style import SENSOR_COLOURS

#: Points of a record's envelope outside the impact window.
OUTSIDE_POINTS = 1500
#: Samples of a record kept inside the impact window (thinned by an envelope above this).
WINDOW_POINTS = 6000
#: Significant digits kept in the page (more than a screen can show, far less text than float64).
DIGITS = 5


def _rounded(values: np.ndarray) -> list[float | None]:
    """Values to :data:`DIGITS` significant digits of the largest; NaN as None (JSON null)."""
    values = np.asarray(values, dtype=float)
    finite = np.isfinite(values)
    scale = np.nanmax(np.abs(values[finite])) if finite.any() else 0.0
    decimals = int(DIGITS - 1 - np.floor(np.log10(scale))) if scale > 0 else 0
    return _listed(values, finite, decimals)


def _rounded_times(t: np.ndarray) -> list[float | None]:
    """Times to :data:`DIGITS` significant digits, and never coarser than a tenth of the smallest
    step: a record 10 s long sampled at 4 kHz keeps its 0.25 ms steps apart."""
    t = np.asarray(t, dtype=float)
    finite = np.isfinite(t)
    scale = np.nanmax(np.abs(t[finite])) if finite.any() else 0.0
    decimals = int(DIGITS - 1 - np.floor(np.log10(scale))) if scale > 0 else 0
    steps = np.diff(t[finite])
    steps = steps[steps > 0]
    if steps.size:
        decimals = max(decimals, int(np.ceil(-np.log10(steps.min()))) + 1)
    return _listed(t, finite, decimals)


def _listed(values: np.ndarray, finite: np.ndarray, decimals: int) -> list[float | None]:
    out = np.round(values, max(decimals, 0)).tolist()
    return [v if f else None for v, f in zip(out, finite.tolist(), strict=True)]


def thinned(t: np.ndarray, y: np.ndarray, t_arrival: float) -> tuple[np.ndarray, np.ndarray]:
    """A record at full resolution in the impact window and as an envelope outside it."""
    if not np.isfinite(t_arrival):
        return envelope(t, y, OUTSIDE_POINTS * 2)
    inside = (t >= t_arrival - ZOOM_BEFORE_S) & (t <= t_arrival + ZOOM_AFTER_S)
    before, after = t < t_arrival - ZOOM_BEFORE_S, t > t_arrival + ZOOM_AFTER_S
    share = OUTSIDE_POINTS * max(before.sum(), 1) // max(before.sum() + after.sum(), 1)
    parts = [envelope(t[before], y[before], max(share, 2)), envelope(t[inside], y[inside], WINDOW_POINTS),
             envelope(t[after], y[after], max(OUTSIDE_POINTS - share, 2))]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _line(name: str, t: np.ndarray, y: np.ndarray, colour: str, width: float, t_arrival: float) -> dict:
    tt, yy = thinned(np.asarray(t, dtype=float), np.asarray(y, dtype=float), t_arrival)
    return {"name": name, "colour": colour, "width": width, "x": _rounded_times(tt), "y": _rounded(yy)}


def shared_x(panel: dict) -> dict:
    """``panel`` with equal ``x`` lists stored once, in ``panel["xs"]``, each line's ``x`` then
    being its index there: the raw and filtered lines of sensors sampled alike have the same
    times, so this halves the page's data."""
    xs: list[list] = []
    index: dict[tuple, int] = {}
    for line in panel["lines"]:
        if not isinstance(line["x"], list):
            continue
        key = tuple(line["x"])
        if key not in index:
            index[key] = len(xs)
            xs.append(line["x"])
        line["x"] = index[key]
    return {**panel, "xs": xs}


def sensor_traces(run: RunInputs) -> dict:
    """The zoomable views of one run: barrier sensors (raw and filtered) and F'(t).

    Returns
    -------
    dict
        ``{"panels": [{"id", "title", "x_label", "y_label", "xs", "lines": [...], "markers": [...],
        "vlines": [...]}]}``; lines are ``{"name", "colour", "width", "x", "y"}`` with ``x`` the
        index of the line's times in ``xs`` (:func:`shared_x`), markers ``{"name", "x", "y"}``,
        vertical lines ``{"name", "x"}``.
    """
    reduced = run.reduced
    t_a = number(reduced, "arrival_time_s")
    filtered = filtered_channels(run)
    lines = []
    for i, channel in enumerate(barrier_channels(run)):
        colour = SENSOR_COLOURS[i % len(SENSOR_COLOURS)]
        lines.append(_line(f"{channel.name} raw", channel.t, channel.values / 1e3, colour, 0.6, t_a))
        if channel.name in filtered:
            lines.append(_line(f"{channel.name} filtered", channel.t, filtered[channel.name] / 1e3, colour, 1.6, t_a))
    markers, vlines = [], []
    if np.isfinite(t_a):
        vlines.append({"name": f"arrival {t_a:.4f} s", "x": t_a})
    t_p, p_p = number(reduced, "p_peak_time_s"), number(reduced, "p_peak_pa")
    if np.isfinite(t_p) and np.isfinite(p_p):
        markers.append({"name": f"P_peak {p_p / 1e3:.4g} kPa", "x": t_p, "y": p_p / 1e3})
    panels = [{"id": "pressure", "title": "barrier sensors", "x_label": "time after trigger t (s)",
               "y_label": "barrier pressure p (kPa)", "lines": lines, "markers": markers, "vlines": vlines}]
    series = run.series
    if "time_s" in series and "force_per_width_n_per_m" in series:
        force_markers = []
        t_f, f = number(reduced, "f_peak_time_s"), number(reduced, "f_peak_n_per_m")
        if np.isfinite(t_f) and np.isfinite(f):
            force_markers.append({"name": f"F'_peak {f:.4g} N/m", "x": t_f, "y": f})
        panels.append({"id": "force", "title": "force per unit width", "x_label": "time after trigger t (s)",
                       "y_label": "force per unit width F' (N/m)",
                       "lines": [_line("F'(t)", series["time_s"], series["force_per_width_n_per_m"], "#0072B2",
                                       1.2, t_a)],
                       "markers": force_markers, "vlines": list(vlines)})
    return {"panels": [shared_x(p) for p in panels if p["lines"]]}
