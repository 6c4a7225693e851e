"""The DEM replicates section of the report (``comparison.csv``'s ``dem_`` columns, ``pipeline dem``).

:func:`replicate_section` returns None when no run has a replicate (no ``dem_froude`` or
``dem_n_particles`` value),
so a campaign without DEM shows nothing; otherwise the fit of alpha_u on the replicates and the
largest eq. 5 deviation against them, a per-run table of experiment against DEM (v, h, Fr,
F'_peak, runup) and a figure of DEM against experiment with the 1:1 line; then, per run, whether
the replicate's approach flow matched the measured one, and the impact prediction against the
experiment (experiment ± u, DEM mean ± spread of the replicas and the verdict per quantity, as a
table and as 1:1 panels). Definitions: ``docs/dem_replicate.md`` and
:mod:`pipeline.analytical.verdict`. Only reads what :func:`pipeline.report.inputs.load_inputs`
read; columns an older comparison.csv lacks give a note, not an error.
"""
from __future__ import annotations

import math

import numpy as np
import pandas as pd

from pipeline.paper import DEVIATION_PERCENT
from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.figures import new_figure, numbers
from pipeline.report.formatting import MISSING, format_number, format_value_u, is_number
from pipeline.report.inputs import CampaignInputs

#: Experiment against DEM: (results.csv column, header stem with unit).
PAIRS = (("velocity_m_s", "v (m/s)"), ("depth_m", "h (m)"), ("froude", "Fr (–)"),
         ("f_peak_n_per_m", "F'_peak (N/m)"), ("runup_m", "runup (m)"))
#: The impact response the DEM predicts (``DEM_PREDICTED`` of pipeline.analytical.tables):
#: (quantity, symbol, unit shown, scale from the CSV's SI unit to the unit shown).
PREDICTED = (("p_peak_pa", "P_peak", "kPa", 1e-3), ("f_peak_n_per_m", "F'_peak", "N/m", 1.0),
             ("alpha1", "α1", "–", 1.0), ("alpha2", "α2", "–", 1.0), ("runup_m", "runup", "mm", 1e3),
             ("static_f_n_per_m", "F'_static", "N/m", 1.0))
#: The approach match: (comparison.csv column, symbol); v and h decide, rho is shown beside them.
APPROACH = (("dem_velocity_match_rel_dev", "v"), ("dem_depth_match_rel_dev", "h"),
            ("dem_density_match_rel_dev", "ρ"))
AGREES, DIFFERS, NOT_COMPARED = "agrees", "differs", "not compared"
#: Marker of each verdict in the 1:1 panels (Okabe & Ito colours).
VERDICT_STYLE = {
    AGREES: {"marker": "o", "color": "#009E73", "mfc": "#009E73"},
    DIFFERS: {"marker": "^", "color": "#D55E00", "mfc": "#D55E00"},
    NOT_COMPARED: {"marker": "s", "color": "0.45", "mfc": "none"},
}


def _experiment(inputs: CampaignInputs, run_ids: np.ndarray, column: str) -> np.ndarray:
    """The experiment's ``column`` for each run id (NaN where results.csv lacks it)."""
    results = inputs.results
    if results is None or column not in results or "run_id" not in results:
        return np.full(len(run_ids), np.nan)
    by_run = dict(zip(results["run_id"].astype(str), numbers(results, column), strict=True))
    return np.array([by_run.get(str(r), np.nan) for r in run_ids], dtype=float)


def replicate_figure(table, inputs: CampaignInputs):
    """DEM against experiment for v, h, F'_peak and runup, each with the 1:1 line."""
    fig = new_figure(6.0)
    axes = fig.subplots(2, 2).ravel()
    run_ids = table["run_id"].to_numpy()
    for ax, (column, label) in zip(axes, [p for p in PAIRS if p[0] != "froude"], strict=True):
        exp, dem = _experiment(inputs, run_ids, column), numbers(table, f"dem_{column}")
        ok = np.isfinite(exp) & np.isfinite(dem)
        ax.scatter(exp[ok], dem[ok], s=24, edgecolors="k", linewidths=0.5)
        top = 1.1 * max(np.nanmax(exp[ok]), np.nanmax(dem[ok])) if ok.any() else 1.0
        ax.plot([0, top], [0, top], "k--", lw=0.8)
        ax.set_xlim(0, top)
        ax.set_ylim(0, top)
        ax.set_xlabel(f"experiment {label}")
        ax.set_ylabel(f"DEM {label}")
    fig.suptitle("DEM replicates against the experiments (dashed: 1:1)")
    return fig


def replicate_section(inputs: CampaignInputs) -> Section | None:
    """The DEM replicates section, or None when ``comparison.csv`` has no DEM columns.

    Parameters
    ----------
    inputs : CampaignInputs
        As loaded for the report (``comparison`` and ``results`` tables).

    Returns
    -------
    Section or None
    """
    table = inputs.comparison
    if table is None:
        return None
    table = table[np.isfinite(numbers(table, "dem_froude")) | np.isfinite(numbers(table, "dem_n_particles"))]
    if table.empty:
        return None
    section = Section("DEM replicates of the runs", "dem-replicates")
    worst = numbers(table, "dem_max_abs_momentum_rel_dev")
    alpha = numbers(table, "alpha_u")
    walls, particles = numbers(table, "dem_wall_s"), numbers(table, "dem_n_particles")
    section.add(Paragraph(
        f"{len(table)} runs replicated in the DEM (“pipeline dem”; scene, virtual sensors and rules in "
        f"docs/dem_replicate.md), reduced by the same rules as the experiments: "
        f"{format_number(np.nanmin(particles))}–{format_number(np.nanmax(particles))} grains, "
        f"{format_number(np.nansum(walls), 3)} s of wall time in all. alpha_u of eq. 5 in comparison.csv "
        "(fitted on the replicates by “pipeline dem”, on the experiments by “pipeline model fit”): "
        f"{format_number(alpha[0], 3) if alpha.size else '—'}; the largest |eq. 5 − DEM| / DEM of the depth "
        f"behind the shock over the replicates is "
        f"{format_number(100 * worst[0], 3) if worst.size and np.isfinite(worst[0]) else '—'} % (the reference "
        f"paper reports < {DEVIATION_PERCENT} % on steady flows; short surges never form its steady shock, which the "
        "steady-inflow DEM runup sweep of docs/dem_studies.md tests)."))
    run_ids = table["run_id"].to_numpy()
    columns, cells = ["run"], [[str(r)] for r in run_ids]
    for column, label in PAIRS:
        exp, dem = _experiment(inputs, run_ids, column), numbers(table, f"dem_{column}")
        columns += [f"{label} exp.", f"{label} DEM"]
        for row, e, d in zip(cells, exp, dem, strict=True):
            row += [format_number(e), format_number(d)]
    columns += ["eq. 5 vs DEM h1/h0 (–)", "grains", "wall (s)"]
    for row, dev, n, wall in zip(cells, numbers(table, "dem_H_momentum_rel_dev"), particles, walls, strict=True):
        row += [format_number(dev), format_number(n), format_number(wall, 3)]
    section.add(Table(columns, cells, caption="Experiment against its DEM replicate (comparison.csv and "
                      "results.csv; relative deviations of every quantity are in comparison.csv)."))
    section.add(Figure(lambda: replicate_figure(table, inputs),
                       caption="Each point a run: its DEM replicate's value against the experiment's.",
                       alt="DEM replicates against experiments"))
    section.add(approach_section(table))
    section.add(prediction_section(table, inputs))
    return section


def stored_bool(value) -> bool | None:
    """A boolean as stored (a bool, or the text ``True``/``False`` read back from CSV), else None."""
    if isinstance(value, bool | np.bool_):
        return bool(value)
    if isinstance(value, str) and value.strip().lower() in ("true", "false"):
        return value.strip().lower() == "true"
    return None


def _percent(fraction) -> str:
    """A signed relative deviation in per cent, two significant digits: ``+2.1 %``, ``-14 %``."""
    if not is_number(fraction):
        return MISSING
    value = 100 * float(fraction)
    return f"{value:+.0f} %" if abs(value) >= 10 else f"{value:+.1f} %"


def approach_text(record: dict) -> str:
    """Whether a replicate's approach flow matched the measured one, with the deviations."""
    deviations = ", ".join(f"{symbol} {_percent(record.get(column))}" for column, symbol in APPROACH)
    ok, comparable = stored_bool(record.get("dem_approach_ok")), stored_bool(record.get("dem_comparable"))
    if ok is None:
        return f"approach not judged: {deviations}"
    if not ok:
        return f"approach MISSED: {deviations}: not compared"
    if comparable is False:
        return f"approach matched: {deviations}; flow under 3 grains deep: not compared"
    return f"approach matched: {deviations}"


def text_cell(value) -> str:
    """A text cell: the value, or :data:`MISSING` when empty or NaN."""
    return MISSING if value is None or value != value or str(value) == "" else str(value)


def approach_section(table: pd.DataFrame) -> Section:
    """Per replicated run: replicas, the approach match (v within 5 %, h within 10 %) and how many
    predicted quantities agree."""
    section = Section("Approach flow of the replicates", "dem-approach")
    missing = [c for c in ("dem_velocity_match_rel_dev", "dem_depth_match_rel_dev", "dem_approach_ok")
               if c not in table]
    if missing:
        section.add(Paragraph(f"comparison.csv lacks {', '.join(missing)}, as an older “pipeline dem” wrote it: "
                              "no approach match to show; run “pipeline dem OUT” again.", "missing"))
        return section
    rows, kinds = [], []
    for record in table.to_dict("records"):
        rows.append([str(record.get("run_id")), format_number(record.get("dem_replicas")), approach_text(record),
                     text_cell(record.get("dem_agreements"))])
        kinds.append("" if stored_bool(record.get("dem_comparable")) else "warning")
    section.add(Table(["run", "replicas", "approach flow (DEM − measured) / measured", "agreeing/compared"],
                      rows, text_columns={0, 2}, row_kinds=kinds,
                      caption="The approach flow matched when the DEM's v is within 5 % and h within 10 % of "
                      "the measured values in every replica (the worst replica's deviation is shown; ρ beside "
                      "them: the DEM flow dilates on leaving the inlet). Only then, and with the flow at least "
                      "3 grains deep, are the impact quantities compared."))
    return section


def _predicted(table: pd.DataFrame) -> tuple[list[tuple], list[str]]:
    """The quantities of :data:`PREDICTED` comparison.csv has (value and verdict), and those it lacks."""
    present = [p for p in PREDICTED if f"dem_{p[0]}" in table and f"dem_{p[0]}_verdict" in table]
    return present, [p[0] for p in PREDICTED if p not in present]


def _verdicts(table: pd.DataFrame, quantity: str) -> list[str]:
    """The verdict of ``quantity`` per row; anything else than agrees/differs counts as not compared."""
    values = table[f"dem_{quantity}_verdict"] if f"dem_{quantity}_verdict" in table else [None] * len(table)
    return [v if v in (AGREES, DIFFERS) else NOT_COMPARED for v in values]


def prediction_values(table: pd.DataFrame, inputs: CampaignInputs, quantity: str) -> dict[str, np.ndarray]:
    """Experiment, its u, DEM mean, spread and u_c of ``quantity`` per replicated run (SI units)."""
    run_ids = table["run_id"].to_numpy()
    exp_u = numbers(table, f"exp_{quantity}_u")
    if not np.isfinite(exp_u).any():
        exp_u = _experiment(inputs, run_ids, f"{quantity}_u")
    spread = numbers(table, f"dem_{quantity}_spread")
    u_c = numbers(table, f"dem_{quantity}_u_c")
    u_c = np.where(np.isfinite(u_c), u_c, np.hypot(np.nan_to_num(exp_u), np.nan_to_num(spread)))
    return {"exp": _experiment(inputs, run_ids, quantity), "exp_u": exp_u,
            "dem": numbers(table, f"dem_{quantity}"), "spread": spread, "u_c": u_c}


def _normalised(exp: float, dem: float, u_c: float) -> str:
    """(DEM − experiment) / u_c as text."""
    if not (is_number(exp) and is_number(dem) and is_number(u_c)) or u_c <= 0:
        return MISSING
    return f"{(dem - exp) / u_c:+.1f}"


def prediction_table(table: pd.DataFrame, inputs: CampaignInputs, present: list[tuple]) -> Table:
    """One row per replicated run and quantity: experiment ± u, DEM mean ± spread, verdict."""
    columns = {q: prediction_values(table, inputs, q) for q, *_ in present}
    verdicts = {q: _verdicts(table, q) for q, *_ in present}
    rows, kinds = [], []
    for i, run_id in enumerate(table["run_id"].astype(str)):
        for quantity, symbol, unit, scale in present:
            v = {k: a[i] for k, a in columns[quantity].items()}
            verdict = verdicts[quantity][i]
            rows.append([run_id, f"{symbol} ({unit})", format_value_u(v["exp"], v["exp_u"], scale),
                         format_value_u(v["dem"], v["spread"], scale), _normalised(v["exp"], v["dem"], v["u_c"]),
                         verdict])
            kinds.append({DIFFERS: "warning", NOT_COMPARED: "missing"}.get(verdict, ""))
    return Table(["run", "quantity", "experiment ± u", "DEM mean ± spread", "(DEM − exp.) / u_c", "verdict"],
                 rows, text_columns={0, 1, 5}, row_kinds=kinds,
                 caption="u: the experiment's standard uncertainty; spread: the standard deviation of the "
                 "DEM replicas (none shown with one replica); u_c = √(u² + spread²). agrees: |DEM − experiment| "
                 "≤ 2 u_c; differs: beyond; not compared: the approach flow missed, the flow was too shallow "
                 "or a value is missing.")


def _counts_text(table: pd.DataFrame, present: list[tuple]) -> str:
    every = [v for q, *_ in present for v in _verdicts(table, q)]
    counts = {v: every.count(v) for v in (AGREES, DIFFERS, NOT_COMPARED)}
    return (f"The DEM's prediction of the impact against the experiment over {len(table)} replicated runs and "
            f"{len(present)} quantities: agrees {counts[AGREES]}, differs {counts[DIFFERS]}, not compared "
            f"{counts[NOT_COMPARED]}. The replicate is fed the measured approach flow; what "
            "follows at the barrier is the DEM's own.")


def prediction_section(table: pd.DataFrame, inputs: CampaignInputs) -> Section:
    """The impact prediction against the experiment: counts, a table and the 1:1 panels."""
    section = Section("DEM prediction vs experiment", "dem-prediction")
    present, lacking = _predicted(table)
    if not present:
        section.add(Paragraph("comparison.csv has no DEM verdicts, as an older “pipeline dem” wrote it: run "
                              "“pipeline dem OUT” again to compare the prediction with the experiment.", "missing"))
        return section
    section.add(Paragraph(_counts_text(table, present)))
    if lacking:
        section.add(Paragraph(f"comparison.csv lacks the DEM value or verdict of {', '.join(lacking)}: not shown.",
                              "missing"))
    section.add(prediction_table(table, inputs, present))
    section.add(Figure(lambda: prediction_figure(table, inputs, present),
                       caption="Each point a replicated run: the DEM mean (error bar: spread of the replicas) "
                       "against the experiment (error bar: its standard uncertainty u); dashed: 1:1. Marker: "
                       "the verdict (agrees within 2 u_c, differs, not compared).",
                       alt="DEM prediction against experiment"))
    return section


def _one_to_one(ax, values: dict[str, np.ndarray], verdicts: list[str], scale: float) -> bool:
    """Draw one quantity's points by verdict and the 1:1 line; False when there is no point."""
    exp, dem = values["exp"] * scale, values["dem"] * scale
    exp_u, spread = np.nan_to_num(values["exp_u"] * scale), np.nan_to_num(values["spread"] * scale)
    ok = np.isfinite(exp) & np.isfinite(dem)
    if not ok.any():
        return False
    marks = np.array(verdicts)
    for verdict, style in VERDICT_STYLE.items():
        sel = ok & (marks == verdict)
        if sel.any():
            ax.errorbar(exp[sel], dem[sel], xerr=exp_u[sel], yerr=spread[sel], ls="none", ms=6, mec=style["color"],
                        ecolor=style["color"], elinewidth=0.8, capsize=2, zorder=3, **style)
    ends = np.concatenate([exp[ok] - exp_u[ok], exp[ok] + exp_u[ok], dem[ok] - spread[ok], dem[ok] + spread[ok]])
    low, high = min(0.0, float(ends.min())), float(ends.max())
    top = high + 0.1 * (high - low) if high > low else low + 1.0
    ax.plot([low, top], [low, top], "k--", lw=0.8, zorder=1)
    ax.set_xlim(low, top)
    ax.set_ylim(low, top)
    return True


def prediction_figure(table: pd.DataFrame, inputs: CampaignInputs, present: list[tuple] | None = None):
    """DEM mean against experiment per predicted quantity (error bars u and spread), the 1:1
    line, markers by verdict; one small panel per quantity."""
    from matplotlib.lines import Line2D

    present = _predicted(table)[0] if present is None else present
    ncols = min(3, max(len(present), 1))
    nrows = math.ceil(max(len(present), 1) / ncols)
    fig = new_figure(3.0 * nrows + 0.5)
    axes = np.atleast_1d(fig.subplots(nrows, ncols)).ravel()
    for ax, (quantity, symbol, unit, scale) in zip(axes, present, strict=False):
        ax.set_xlabel(f"experiment {symbol} ({unit})")
        ax.set_ylabel(f"DEM {symbol} ({unit})")
        if not _one_to_one(ax, prediction_values(table, inputs, quantity), _verdicts(table, quantity), scale):
            ax.text(0.5, 0.5, f"no run has both {symbol} values", ha="center", va="center",
                    transform=ax.transAxes, color="0.4")
    for ax in axes[len(present):]:
        ax.set_axis_off()
    handles = [Line2D([], [], ls="none", ms=6, mec=style["color"], label=verdict, **style)
               for verdict, style in VERDICT_STYLE.items()]
    handles.append(Line2D([], [], color="k", ls="--", lw=0.8, label="1:1"))
    axes[0].legend(handles=handles, loc="upper left", fontsize=7)  # a free corner of a 1:1 panel
    return fig
