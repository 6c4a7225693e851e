"""The numerics section: residuals of the analytical solver, and the DEM work-precision study
when one exists (a placeholder that says it is absent otherwise: no invented numbers)."""
from __future__ import annotations

import numpy as np

from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.figures import (
    ModelParameters,
    legend_outside,
    new_figure,
    numbers,
    open_fraction,
)
from pipeline.report.formatting import format_number, format_value
from pipeline.report.inputs import WORK_PRECISION_CSV, CampaignInputs

#: The grid of the residual table: Froude numbers and open fractions.
RESIDUAL_FROUDE = (0.25, 0.5, 1.0, 2.0, 4.0, 8.0)
RESIDUAL_B = (0.0, 0.1, 0.2, 0.3, 0.5)


def residual_rows(params: ModelParameters) -> list[list[str]]:
    """Per B of :data:`RESIDUAL_B`: admissible cases and the largest and median residual of eq. 5.

    The residual is :func:`pipeline.analytical.momentum_residual` (a backward error: |LHS - RHS|
    over the sum of the terms' magnitudes) at the solver's root.
    """
    from pipeline.analytical import momentum_residual, solve_momentum

    fr = np.asarray(RESIDUAL_FROUDE)
    rows = []
    for b in RESIDUAL_B:
        solution = solve_momentum(fr, b, params.alpha_u, params.k, params.density_ratio)
        residual = np.asarray(momentum_residual(solution.H_root, fr, b, params.alpha_u, params.k,
                                                params.density_ratio), dtype=float)
        ok = np.isfinite(residual)
        rows.append([f"{b:g}", f"{int(solution.admissible.sum())} of {len(fr)}",
                     f"{residual[ok].max():.2e}" if ok.any() else "—",
                     f"{np.median(residual[ok]):.2e}" if ok.any() else "—"])
    return rows


def campaign_residual(inputs: CampaignInputs, params: ModelParameters) -> str:
    """The largest residual of eq. 5 at the campaign's (Fr, B), in words."""
    from pipeline.analytical import momentum_residual, solve_momentum

    if inputs.results is None:
        return "No results.csv: no residual at the campaign's runs."
    fr, b = numbers(inputs.results, "froude"), open_fraction(inputs.results)
    ok = np.isfinite(fr) & np.isfinite(b)
    if not ok.any():
        return "No run has both Fr and B: no residual at the campaign's runs."
    solution = solve_momentum(fr[ok], b[ok], params.alpha_u, params.k, params.density_ratio)
    residual = np.asarray(momentum_residual(solution.H_root, fr[ok], b[ok], params.alpha_u, params.k,
                                            params.density_ratio), dtype=float)
    return (f"At the campaign's {int(ok.sum())} (Fr, B) pairs the largest residual is "
            f"{np.nanmax(residual):.2e}; {int(solution.admissible.sum())} have an upstream shock.")


#: Error columns of dem_work_precision.csv the work-precision figure plots, with their titles.
WORK_PRECISION_ERRORS = (("error_f_peak", "F'_peak"), ("error_runup", "face runup"),
                         ("error_front_velocity", "front velocity"))


def work_precision_figure(table):
    """Each error column against wall time, log-log, one marker series per particle scale.

    Errors of exactly 0 (the finest run, by definition) cannot be drawn on a log axis; the
    finest run is named in the caption instead. A panel whose column is absent says so.
    """
    from matplotlib.ticker import LogFormatter

    fig = new_figure(3.6)
    axes = fig.subplots(1, len(WORK_PRECISION_ERRORS))
    time = numbers(table, "run_time_s")
    scale = numbers(table, "grain_scale")
    dt_fraction = numbers(table, "dt_fraction")
    scales = np.unique(scale[np.isfinite(scale)]) if np.isfinite(scale).any() else np.array([np.nan])
    markers = ("o", "s", "^", "D", "v", "P")
    legend = None
    for ax, (column, title) in zip(axes, WORK_PRECISION_ERRORS, strict=True):
        ax.set_title(title)
        ax.set_xlabel("wall time (s)")
        error = numbers(table, column)
        drawn = False
        for i, value in enumerate(scales):
            sel = (np.isclose(scale, value) if np.isfinite(value) else np.ones(len(table), bool))
            sel &= np.isfinite(time) & (time > 0) & np.isfinite(error) & (error > 0)
            if not sel.any():
                continue
            order = np.argsort(time[sel])
            label = f"grains × {value:g}" if np.isfinite(value) else "runs"
            ax.plot(time[sel][order], error[sel][order], marker=markers[i % len(markers)], ls="-",
                    label=label)
            for x, y, f in zip(time[sel], error[sel], dt_fraction[sel], strict=True):
                if np.isfinite(f):
                    ax.annotate(f"{f:g}", (x, y), textcoords="offset points", xytext=(3, 3), fontsize=6)
            drawn = True
        if drawn:
            ax.set_xscale("log")
            ax.set_yscale("log")
            # wall time in plain numbers ("2", "40"): labels of the form 2×10⁰ overlap within a decade
            ax.xaxis.set_major_formatter(LogFormatter())
            ax.xaxis.set_minor_formatter(LogFormatter(minor_thresholds=(1, 0.4)))
            legend = ax
        else:
            ax.text(0.5, 0.5, f"no {column} > 0", ha="center", va="center", transform=ax.transAxes,
                    color="0.4")
    axes[0].set_ylabel("relative error vs the finest run (–)")
    if legend is not None:  # the series are the same in every panel: one legend, outside the data
        legend_outside(legend, fontsize=7, title="particle scale", title_fontsize=7)
    return fig


def _work_precision(inputs: CampaignInputs, section: Section) -> None:
    table = inputs.work_precision
    if table is None:
        section.add(Paragraph(
            f"Absent: no DEM work-precision study in OUT ({WORK_PRECISION_CSV} not found; “pipeline dem "
            "convergence” writes it). The table of error against run time and its plot will appear here "
            "when it exists.", "missing"))
        return
    columns = [str(c) for c in table.columns]
    text = {i for i, c in enumerate(columns) if c in ("flags", "reference")}
    rows = [[format_value(v) if i in text or isinstance(v, bool) else format_number(v) for i, v in enumerate(record)]
            for record in table.itertuples(index=False)]
    section.add(Table(columns, rows, caption=f"{WORK_PRECISION_CSV} as written by “pipeline dem convergence”.",
                      text_columns=text))
    if "run_time_s" in columns and any(c in columns for c, _ in WORK_PRECISION_ERRORS):
        finest = ""
        if "reference" in columns:
            ref = table[table["reference"].astype(str).str.lower() == "true"]
            if len(ref):
                finest = (f" The finest run (grains × {format_number(ref['grain_scale'].iloc[0], 3)}, "
                          f"dt = {format_number(ref['dt_fraction'].iloc[0], 3)} of the contact time) is the "
                          "reference: its errors are 0 and are not drawn.")
        section.add(Figure(lambda: work_precision_figure(table),
                           caption="DEM relative error of F'_peak, face runup and front velocity against "
                           "wall time, log-log; one series per particle scale (grain size over the "
                           "reference Dmax), points labelled with dt as a fraction of the contact time."
                           + finest, alt="DEM work-precision"))


def numerics_section(inputs: CampaignInputs, params: ModelParameters) -> Section:
    """Section 3: the analytical solver's residuals and the DEM work-precision study."""
    section = Section("Numerics", "numerics")
    solver = section.add(Section("Analytical solver (eq. 5) residuals", "solver-residuals"))
    solver.add(Paragraph(
        "Relative residual of eq. 5 at the solver's root (closed-form cubic root polished by Newton's "
        "method): |LHS − RHS| over the sum of the terms' magnitudes, i.e. a backward error, about 1e-16 "
        f"at rounding level, on the grid Fr = {', '.join(f'{f:g}' for f in RESIDUAL_FROUDE)} for each B "
        f"of the table. Model parameters: {params.text()}. The root is evaluated also where it is not "
        "admissible (no upstream shock)."))
    solver.add(Table(["B (–)", "admissible (Fr grid)", "max residual (–)", "median residual (–)"],
                     residual_rows(params), text_columns=set()))
    solver.add(Paragraph(campaign_residual(inputs, params)))
    dem = section.add(Section("DEM work-precision", "dem-work-precision"))
    _work_precision(inputs, dem)
    return section
