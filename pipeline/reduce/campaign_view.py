"""The campaign view behind the reference paper's Fig. 3: alpha1 and alpha2 against b/Dmax per
(inclination, solid fraction), and the change of alpha2 between the b/Dmax bands.

Pure functions on the results table (a DataFrame with the results.csv columns) and two small
writers, apart.

Paper section 3.3 (Fig. 3(b)), its numbers in :mod:`pipeline.paper`: up to b/Dmax =
``BAND_LOW_MAX`` the slit size has minimal influence on alpha2 (the slits act as a check dam);
between ``BAND_LOW_MAX`` and ``BAND_HIGH_MIN`` alpha2 drops (by ``ALPHA2_DROP`` per solid
fraction); from ``BAND_HIGH_MIN`` on it stays constant: that b/Dmax is the critical spacing
(``CRITICAL_B_OVER_DMAX``).

Rules
-----
* **Bands**: ``low`` b/Dmax <= ``BAND_LOW_MAX`` (check dams, b/Dmax = 0, included), ``mid``
  between, ``high`` b/Dmax >= ``BAND_HIGH_MIN`` (:func:`band_of`).
* **Band mean** of alpha2: the plain mean of the runs in the band with an alpha2; its standard
  uncertainty the larger of the standard error of the scatter (n >= 2) and the runs' own
  uncertainties propagated into the mean, sqrt(sum u_i^2)/n (taking the larger avoids counting
  measurement noise twice, and keeps a one-run band honest).
* **Drop** from band a to band b: ``1 - mean_b / mean_a`` (positive for a decrease), its
  uncertainty by linear propagation, ``(mean_b/mean_a) sqrt((u_a/mean_a)^2 + (u_b/mean_b)^2)``.
* **Shows the paper's drop**: the drop from ``low`` to ``high`` is consistent with the paper's
  range for the group's solid fraction (:data:`PAPER_DROP`, from ``pipeline.paper.ALPHA2_DROP``)
  when ``drop +- COVERAGE u`` overlaps it; ``n/a`` for other solid fractions or a missing band.
* **Critical spacing**: the plateau of alpha2 at large spacing, found from the largest b/Dmax
  down: a b/Dmax joins it while its mean alpha2 lies within ``COVERAGE`` combined standard
  uncertainties of the plateau's mean, the run-to-run scatter of alpha2 included (the
  standard deviation within the ``low`` band, where the paper finds alpha2 flat: runs of one
  geometry differ by more than their measurement uncertainty); the critical spacing is the smallest b/Dmax on the
  plateau, bracketed below by the largest b/Dmax tested off it. It is reported only when the
  plateau lies significantly (``COVERAGE`` u) below the ``low`` band, i.e. the slits do lower
  the load. The paper's critical spacing is matched when it lies in (bracket, critical].
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.paper import ALPHA2_DROP as PAPER_DROP
from pipeline.paper import BAND_HIGH_MIN, BAND_LOW_MAX
from pipeline.paper import CRITICAL_B_OVER_DMAX as PAPER_CRITICAL_B_OVER_DMAX

BANDS = ("low", "mid", "high")
COVERAGE = 2.0
_TOL = 1e-9

FIG3_COLUMNS = ("group", "inclination_deg", "solid_fraction", "run_id", "barrier_type", "b_over_dmax",
                "band", "alpha1", "alpha1_u", "alpha2", "alpha2_u", "flags")
BAND_COLUMNS = (
    "group", "inclination_deg", "solid_fraction",
    *(name.format(band) for band in BANDS for name in ("n_{}", "alpha2_{}", "alpha2_{}_u")),
    "drop_low_to_mid", "drop_low_to_mid_u", "drop_low_to_high", "drop_low_to_high_u",
    "drop_mid_to_high", "drop_mid_to_high_u", "paper_drop_min", "paper_drop_max", "shows_paper_drop",
    "critical_b_over_dmax", "critical_bracket_below", "critical_matches_paper",
)


def band_of(b_over_dmax: float) -> str:
    """``low`` (<= :data:`BAND_LOW_MAX`, check dams included), ``mid`` or ``high``
    (>= :data:`BAND_HIGH_MIN`); ``""`` for NaN."""
    if not math.isfinite(b_over_dmax):
        return ""
    if b_over_dmax <= BAND_LOW_MAX + _TOL:
        return "low"
    if b_over_dmax >= BAND_HIGH_MIN - _TOL:
        return "high"
    return "mid"


def group_label(inclination_deg: float, solid_fraction: float) -> str:
    """Fig. 3's legend: flume inclination - solid fraction, e.g. ``20-0.4``."""
    return f"{inclination_deg:g}-{solid_fraction:g}"


def _numbers(table: pd.DataFrame, column: str) -> np.ndarray:
    if column not in table:
        return np.full(len(table), np.nan)
    return pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=float)


def fig3_table(results: pd.DataFrame) -> pd.DataFrame:
    """alpha1 and alpha2 (with standard uncertainties) against b/Dmax, per group (Fig. 3 (a), (b)).

    Parameters
    ----------
    results : pandas.DataFrame
        The results table (results.csv columns; missing ones count as empty).

    Returns
    -------
    pandas.DataFrame
        :data:`FIG3_COLUMNS`, sorted by inclination, solid fraction and b/Dmax; check dams
        have b/Dmax = 0.
    """
    b = _numbers(results, "b_over_dmax")
    if "barrier_type" in results:
        b = np.where(np.isnan(b) & (results["barrier_type"].astype(str) == "check").to_numpy(), 0.0, b)
    incl, cs = _numbers(results, "inclination_deg"), _numbers(results, "solid_fraction")
    table = pd.DataFrame({
        "group": [group_label(i, c) for i, c in zip(incl, cs, strict=True)],
        "inclination_deg": incl, "solid_fraction": cs,
        "run_id": results.get("run_id", pd.Series([""] * len(results))).astype(str).to_numpy(),
        "barrier_type": results.get("barrier_type", pd.Series([""] * len(results))).astype(str).to_numpy(),
        "b_over_dmax": b, "band": [band_of(x) for x in b],
        **{name: _numbers(results, name) for name in ("alpha1", "alpha1_u", "alpha2", "alpha2_u")},
        "flags": results.get("flags", pd.Series([""] * len(results))).fillna("").astype(str).to_numpy(),
    }, columns=list(FIG3_COLUMNS))
    return table.sort_values(["inclination_deg", "solid_fraction", "b_over_dmax", "run_id"], kind="stable").reset_index(drop=True)


def mean_with_u(values: np.ndarray, u: np.ndarray) -> tuple[int, float, float]:
    """(n, mean, standard uncertainty of the mean) by the module docstring rule."""
    ok = np.isfinite(values)
    n = int(ok.sum())
    if n == 0:
        return 0, math.nan, math.nan
    x, ux = values[ok], np.where(np.isfinite(u[ok]), u[ok], 0.0)
    mean = float(x.mean())
    propagated = float(np.sqrt(np.sum(ux * ux)) / n)
    scatter = float(x.std(ddof=1) / math.sqrt(n)) if n >= 2 else 0.0
    return n, mean, max(propagated, scatter)


def relative_drop(mean_a: float, u_a: float, mean_b: float, u_b: float) -> tuple[float, float]:
    """``1 - b/a`` and its standard uncertainty (linear propagation)."""
    if not (math.isfinite(mean_a) and math.isfinite(mean_b)) or mean_a == 0:
        return math.nan, math.nan
    r = mean_b / mean_a
    return 1.0 - r, abs(r) * math.hypot(u_a / mean_a, u_b / mean_b if mean_b else 0.0)


def paper_drop_range(solid_fraction: float) -> tuple[float, float] | None:
    """The paper's low-to-high alpha2 drop for this solid fraction, or None."""
    for cs, span in PAPER_DROP.items():
        if abs(cs - solid_fraction) < 0.05:
            return span
    return None


def critical_spacing(b_over_dmax: np.ndarray, alpha2: np.ndarray, alpha2_u: np.ndarray,
                     low_mean: float, low_u: float, scatter: float = 0.0) -> tuple[float, float]:
    """(critical b/Dmax, largest b/Dmax below it off the plateau) by the module docstring rule;
    NaN where there is no plateau below the low band's level.

    ``scatter`` is the run-to-run standard deviation of alpha2 at a fixed geometry, added in
    quadrature to each b/Dmax's uncertainty.
    """
    ok = np.isfinite(b_over_dmax) & np.isfinite(alpha2) & (b_over_dmax > 0)
    levels = sorted({round(float(x), 9) for x in b_over_dmax[ok]}, reverse=True)
    if len(levels) < 2:
        return math.nan, math.nan
    at = {level: mean_with_u(alpha2[ok][np.isclose(b_over_dmax[ok], level)], alpha2_u[ok][np.isclose(b_over_dmax[ok], level)])
          for level in levels}
    plateau = [levels[0]]
    below = math.nan
    for level in levels[1:]:
        members = np.isin(np.round(b_over_dmax[ok], 9), plateau)
        _, mean, u = mean_with_u(alpha2[ok][members], alpha2_u[ok][members])
        _, value, u_value = at[level]
        if abs(value - mean) <= COVERAGE * math.hypot(u, u_value, scatter):
            plateau.append(level)
        else:
            below = level
            break
    members = np.isin(np.round(b_over_dmax[ok], 9), plateau)
    _, mean, u = mean_with_u(alpha2[ok][members], alpha2_u[ok][members])
    if not math.isfinite(below) or not (low_mean - mean > COVERAGE * math.hypot(low_u, u)):
        return math.nan, math.nan
    return float(min(plateau)), float(below)


def alpha2_bands(results: pd.DataFrame) -> pd.DataFrame:
    """Per (inclination, solid fraction): alpha2 band means, the drops between bands, whether
    the paper's drop shows, and the critical spacing (module docstring rules).

    Parameters
    ----------
    results : pandas.DataFrame
        The results table.

    Returns
    -------
    pandas.DataFrame
        :data:`BAND_COLUMNS`, one row per group.
    """
    fig3 = fig3_table(results)
    rows = []
    for (incl, cs), group in fig3.groupby(["inclination_deg", "solid_fraction"], sort=True, dropna=False):
        row: dict[str, object] = {"group": group_label(incl, cs), "inclination_deg": incl, "solid_fraction": cs}
        stats = {}
        for band in BANDS:
            part = group[group["band"] == band]
            stats[band] = mean_with_u(part["alpha2"].to_numpy(float), part["alpha2_u"].to_numpy(float))
            row[f"n_{band}"], row[f"alpha2_{band}"], row[f"alpha2_{band}_u"] = stats[band]
        for a, b in (("low", "mid"), ("low", "high"), ("mid", "high")):
            row[f"drop_{a}_to_{b}"], row[f"drop_{a}_to_{b}_u"] = relative_drop(stats[a][1], stats[a][2], stats[b][1], stats[b][2])
        span = paper_drop_range(float(cs))
        drop, u = row["drop_low_to_high"], row["drop_low_to_high_u"]
        row["paper_drop_min"], row["paper_drop_max"] = span if span else (math.nan, math.nan)
        if span is None or not math.isfinite(drop):
            row["shows_paper_drop"] = "n/a"
        else:
            row["shows_paper_drop"] = "yes" if drop + COVERAGE * u >= span[0] and drop - COVERAGE * u <= span[1] else "no"
        low = group.loc[group["band"] == "low", "alpha2"].to_numpy(float)
        low = low[np.isfinite(low)]
        scatter = float(low.std(ddof=1)) if low.size >= 2 else 0.0
        critical, bracket = critical_spacing(group["b_over_dmax"].to_numpy(float), group["alpha2"].to_numpy(float),
                                             group["alpha2_u"].to_numpy(float), stats["low"][1], stats["low"][2],
                                             scatter)
        row["critical_b_over_dmax"], row["critical_bracket_below"] = critical, bracket
        if math.isfinite(critical):
            row["critical_matches_paper"] = "yes" if bracket < PAPER_CRITICAL_B_OVER_DMAX <= critical + _TOL else "no"
        else:
            row["critical_matches_paper"] = "n/a"
        rows.append(row)
    return pd.DataFrame(rows, columns=list(BAND_COLUMNS))


def describe_bands(bands: pd.DataFrame) -> list[str]:
    """One line per group for a terminal or a report."""
    lines = []
    for row in bands.itertuples(index=False):
        drop, u = row.drop_low_to_high, row.drop_low_to_high_u
        text = f"{row.group}: alpha2 drop b/Dmax<={BAND_LOW_MAX:g} -> >={BAND_HIGH_MIN:g}: "
        text += f"{100 * drop:.1f} +- {100 * u:.1f} %" if math.isfinite(drop) else "n/a (a band has no run)"
        if row.shows_paper_drop != "n/a":
            text += f" (paper {100 * row.paper_drop_min:.0f}-{100 * row.paper_drop_max:.0f} %: {row.shows_paper_drop})"
        if math.isfinite(row.critical_b_over_dmax):
            text += (f"; critical spacing b/Dmax = {row.critical_b_over_dmax:g} (above {row.critical_bracket_below:g};"
                     f" paper {PAPER_CRITICAL_B_OVER_DMAX:g}: {row.critical_matches_paper})")
        else:
            text += "; no critical spacing found"
        lines.append(text)
    return lines


def write_campaign_view(out_dir: Path, results: pd.DataFrame) -> dict[Path, bool]:
    """Write ``OUT/fig3_alpha_vs_b_dmax.csv`` and ``OUT/alpha2_bands.csv`` (atomically, only when
    changed); returns each path and whether it was written."""
    from pipeline.reduce.results import csv_text, write_text_if_changed

    out_dir = Path(out_dir)
    written = {}
    for name, table in (("fig3_alpha_vs_b_dmax.csv", fig3_table(results)), ("alpha2_bands.csv", alpha2_bands(results))):
        path = out_dir / name
        written[path] = write_text_if_changed(path, csv_text(table))
    return written
