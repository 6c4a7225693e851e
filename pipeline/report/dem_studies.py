"""The DEM runup sweep section of the report (``OUT/dem_sweep.csv``, ``pipeline dem sweep``).

:func:`sweep_section` returns None when the sweep has not been run, so the report shows nothing
rather than an empty section; otherwise the fit of alpha_u, the map (Fr x B) of where eq. 5 is
within the reference paper's deviation (:data:`pipeline.paper.DEVIATION`), the case table and a
figure of h1/h0 and face runup/h0 against Fr per B with eq. 5 at the fitted alpha_u and that
band. Definitions: ``docs/dem_studies.md``. Only reads OUT.
"""
from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.paper import DEVIATION as PAPER_DEVIATION
from pipeline.paper import DEVIATION_PERCENT
from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.figures import legend_outside, new_figure, numbers
from pipeline.report.formatting import MISSING, format_number, format_value
from pipeline.studies.sweep import SWEEP_CSV, SWEEP_FIT_JSON, WITHIN_COLUMN

#: Case table: (column of dem_sweep.csv, header with unit).
CASE_LAYOUT = (
    ("froude_set", "Fr set (–)"), ("B", "B (–)"), ("n_spheres", "spheres"), ("froude", "Fr (–)"),
    ("h0_m", "h0 (m)"), ("shock_depth_ratio", "h1/h0 (–)"), ("face_runup_ratio", "face runup/h0 (–)"),
    ("density_ratio", "φ1/φ0 (–)"), ("h1_drift", "h1 drift (–)"), ("shock_speed_m_s", "s (m/s)"),
    ("shock_speed_mass_m_s", "s mass bal. (m/s)"), ("H_model", "eq. 5 h1/h0 (–)"),
    ("deviation", "deviation (–)"), (WITHIN_COLUMN, f"within {DEVIATION_PERCENT} %"), ("wall_time_s", "wall (s)"),
    ("flags", "flags"),
)
TEXT_COLUMNS = (WITHIN_COLUMN, "flags")


def _read_fit(path: Path) -> dict:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return {}


def _fit_text(fit: dict, table: pd.DataFrame) -> str:
    alpha = numbers(table, "alpha_u")
    alpha_u = fit.get("alpha_u", float(alpha[0]) if alpha.size else float("nan"))
    if alpha_u is None or not np.isfinite(alpha_u):
        why = str(fit.get("message") or "no case has a DEM h1/h0 (see the flags)").rstrip(". ")
        return f"No fit: {why}."
    ci = fit.get("alpha_u_ci") or [None, None]
    ratio = fit.get("density_ratio", "measured")
    ratio_text = "each case's measured φ1/φ0" if ratio == "measured" else format_value(ratio, 3)
    k = fit.get("k", float(numbers(table, "k")[0]) if len(table) else 1.0)
    ci_text = (f", 95 % CI [{format_number(ci[0], 3)}, {format_number(ci[1], 3)}]"
               if ci[0] is not None else "")
    return (f"alpha_u = {format_number(alpha_u, 3)} fitted by least squares on the DEM h1/h0{ci_text}; "
            f"k = {format_number(k, 3)}; ρ1/ρ0 = {ratio_text}.")


def _within_text(table: pd.DataFrame) -> str:
    verdict = table[WITHIN_COLUMN].astype(str)

    def where(value: str) -> str:
        sel = table[verdict == value]
        return "; ".join(f"Fr {format_number(r.froude_set, 3)}, B {format_number(r.B, 3)}"
                         for r in sel.itertuples()) or "none"

    dev = numbers(table, "deviation")
    worst = (f" (largest |deviation| {100 * np.nanmax(np.abs(dev)):.1f} %)"
             if np.isfinite(dev).any() else "")
    return (f"Within {DEVIATION_PERCENT} % of the DEM h1/h0{worst}: {where('yes')}. Outside: {where('no')}. "
            f"No model shock (eq. 5 has no admissible root at the fitted alpha_u: Fr above the Froude "
            f"limit): {where('no model shock')}. No DEM h1 (a measurement rule found none; see the "
            f"flags): {where('no DEM h1')}.")


def _map_table(table: pd.DataFrame) -> Table:
    b_values = sorted(set(numbers(table, "B")[np.isfinite(numbers(table, "B"))]))
    fr_values = sorted(set(numbers(table, "froude_set")[np.isfinite(numbers(table, "froude_set"))]))
    rows = []
    for fr in fr_values:
        row = [format_number(fr, 3)]
        for b in b_values:
            sel = table[(numbers(table, "froude_set") == fr) & (numbers(table, "B") == b)]
            if sel.empty:
                row.append(MISSING)
                continue
            case = sel.iloc[0]
            verdict = str(case[WITHIN_COLUMN])
            if verdict in ("yes", "no"):
                mark = "" if verdict == "yes" else ", out"
                row.append(f"{100 * float(case['deviation']):+.1f} %{mark}")
            else:
                row.append(verdict)
        rows.append(row)
    return Table(["Fr set (–)"] + [f"B = {format_number(b, 3)}" for b in b_values], rows,
                 caption=f"Deviation (eq. 5 − DEM)/DEM of h1/h0 per case; “out”: beyond ±{DEVIATION_PERCENT} %; "
                 "“no model shock”: eq. 5 has no admissible root; “no DEM h1”: not measured; —: no case.",
                 text_columns=set(range(1, 1 + len(b_values))))


def _case_table(table: pd.DataFrame) -> Table:
    layout = [(c, h) for c, h in CASE_LAYOUT if c in table]
    rows = []
    for record in table.to_dict("records"):
        rows.append([format_value(record[c]) if c in TEXT_COLUMNS else format_number(record[c])
                     for c, _ in layout])
    text = {i for i, (c, _) in enumerate(layout) if c in TEXT_COLUMNS}
    return Table([h for _, h in layout], rows, text_columns=text,
                 caption=f"{SWEEP_CSV}: one steady-inflow DEM case per row (all columns in the CSV).")


def sweep_figure(table: pd.DataFrame):
    """h1/h0 (filled) and face runup/h0 (open) against the measured Fr, per B, with eq. 5 at the
    fitted alpha_u (mean measured rho1/rho0 of that B when the fit used measured ratios) and
    the band where a DEM point is within :data:`pipeline.paper.DEVIATION` of it."""
    import matplotlib as mpl

    from pipeline.analytical import momentum_runup

    fig = new_figure(4.6)
    ax = fig.subplots()
    fr, b = numbers(table, "froude"), numbers(table, "B")
    h1, face = numbers(table, "shock_depth_ratio"), numbers(table, "face_runup_ratio")
    alpha = numbers(table, "alpha_u")
    alpha_u = float(alpha[np.isfinite(alpha)][0]) if np.isfinite(alpha).any() else np.nan
    kk = numbers(table, "k")
    k = float(kk[np.isfinite(kk)][0]) if np.isfinite(kk).any() else 1.0
    ratio = numbers(table, "model_density_ratio")
    top = np.nanmax(numbers(table, "froude_set")) if np.isfinite(numbers(table, "froude_set")).any() else 1.0
    grid = np.linspace(0.05, 1.15 * max(top, np.nanmax(fr) if np.isfinite(fr).any() else top), 200)
    values = np.unique(np.round(b[np.isfinite(b)], 4))
    cmap = mpl.colormaps["viridis"]
    for i, value in enumerate(values):
        colour = cmap(i / max(len(values) - 1, 1) * 0.85)
        sel = np.isclose(b, value)
        if np.isfinite(alpha_u):
            r = np.nanmean(ratio[sel]) if np.isfinite(ratio[sel]).any() else 1.0
            model = np.asarray(momentum_runup(grid, value, alpha_u, k, r), dtype=float)
            ax.plot(grid, model, color=colour, lw=1.3, label=f"eq. 5, B = {value:g} (φ1/φ0 = {r:.2f})")
            ax.fill_between(grid, model / (1 + PAPER_DEVIATION), model / (1 - PAPER_DEVIATION),
                            color=colour, alpha=0.15, lw=0)
        ax.scatter(fr[sel], h1[sel], color=colour, edgecolors="k", linewidths=0.5, s=34, zorder=3,
                   label=f"DEM h1/h0, B = {value:g}")
        ax.scatter(fr[sel], face[sel], facecolors="none", edgecolors=colour, linewidths=1.2, s=34,
                   marker="s", zorder=3, label=f"DEM face runup/h0, B = {value:g}")
    ax.set_xlabel("Froude number of the inflow Fr = u0 / √(g h0) (–)")
    ax.set_ylabel("h1/h0 and face runup/h0 (–)")
    title = f"alpha_u = {alpha_u:.3g}" if np.isfinite(alpha_u) else "no fit"
    ax.set_title(f"DEM runup sweep (steady inflow) and eq. 5, {title}")
    ax.set_xlim(0, grid[-1])
    ax.set_ylim(bottom=0)
    if ax.get_legend_handles_labels()[0]:
        legend_outside(ax, fontsize=7)
    return fig


def sweep_section(inputs_dir: Path) -> Section | None:
    """The DEM sweep section, or None when ``inputs_dir/dem_sweep.csv`` does not exist.

    Parameters
    ----------
    inputs_dir : Path
        The output folder (``OUT``) holding ``dem_sweep.csv`` (and ``dem_sweep_fit.json``).

    Returns
    -------
    Section or None
    """
    path = Path(inputs_dir) / SWEEP_CSV
    if not path.is_file():
        return None
    section = Section("DEM runup sweep under eq. 5's assumptions", "dem-sweep")
    try:
        table = pd.read_csv(path)
    except (OSError, ValueError) as exc:
        section.add(Paragraph(f"{SWEEP_CSV} cannot be read: {exc}", "warning"))
        return section
    missing = [c for c in ("froude_set", "B", "froude", "shock_depth_ratio", WITHIN_COLUMN) if c not in table]
    if missing:
        section.add(Paragraph(f"{SWEEP_CSV} lacks the columns {', '.join(missing)}: written by another "
                              "version? Run “pipeline dem sweep” again.", "warning"))
        return section
    section.add(Paragraph(
        "Steady-inflow DEM runup tests (“pipeline dem sweep”): horizontal frictionless bed, a periodic "
        "slice of one slit period, grains fed at depth h0 and velocity u0 by a conveyor, as eq. 5 "
        "assumes. h0 and u0: means at the approach station before the shock (or grains it throws "
        "upstream) arrive; h1: mean depth at the shock station once the shock has passed the approach "
        "station; face runup: maximum height at the dam face; depths by the centroid rule h = 2 Σ V z / "
        "Σ V. Definitions: docs/dem_studies.md. " + _fit_text(_read_fit(Path(inputs_dir) / SWEEP_FIT_JSON), table)))
    section.add(Paragraph(_within_text(table)))
    section.add(_map_table(table))
    section.add(Figure(lambda: sweep_figure(table),
                       caption="Filled circles: DEM h1/h0 (depth behind the shock); open squares: DEM face "
                       "runup/h0 (eq. 5 does not predict it: shown for comparison); lines: eq. 5 at the fitted "
                       f"alpha_u, ending at the Froude limit; shaded: where a DEM h1/h0 is within {DEVIATION_PERCENT} % of eq. 5 "
                       "(the reference paper's largest deviation against its DEM).",
                       alt="DEM runup sweep against eq. 5"))
    section.add(_case_table(table))
    return section
