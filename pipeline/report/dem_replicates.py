"""The DEM replicates section of the report (``comparison.csv``'s ``dem_`` columns, ``pipeline dem``).

:func:`replicate_section` returns None when no run has a replicate (no ``dem_froude`` column),
so a campaign without DEM shows nothing; otherwise the fit of alpha_u on the replicates and the
largest eq. 5 deviation against them, a per-run table of experiment against DEM (v, h, Fr,
F'_peak, runup) and a figure of DEM against experiment with the 1:1 line. Definitions:
``docs/dem_replicate.md``. Only reads what :func:`pipeline.report.inputs.load_inputs` read.
"""
from __future__ import annotations

import numpy as np

from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.figures import new_figure, numbers
from pipeline.report.formatting import format_number
from pipeline.report.inputs import CampaignInputs

#: Experiment against DEM: (results.csv column, header stem with unit).
PAIRS = (("velocity_m_s", "v (m/s)"), ("depth_m", "h (m)"), ("froude", "Fr (–)"),
         ("f_peak_n_per_m", "F'_peak (N/m)"), ("runup_m", "runup (m)"))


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
    if table is None or "dem_froude" not in table or not np.isfinite(numbers(table, "dem_froude")).any():
        return None
    table = table[np.isfinite(numbers(table, "dem_froude"))]
    section = Section("DEM replicates of the runs", "dem-replicates")
    worst = numbers(table, "dem_max_abs_momentum_rel_dev")
    alpha = numbers(table, "alpha_u")
    walls, particles = numbers(table, "dem_wall_s"), numbers(table, "dem_n_particles")
    section.add(Paragraph(
        f"{len(table)} runs replicated in the DEM (`pipeline dem`; scene, virtual sensors and rules in "
        f"docs/dem_replicate.md), reduced by the same rules as the experiments: "
        f"{format_number(np.nanmin(particles))}–{format_number(np.nanmax(particles))} grains, "
        f"{format_number(np.nansum(walls), 3)} s of wall time in all. alpha_u of eq. 5 in comparison.csv "
        "(fitted on the replicates by `pipeline dem`, on the experiments by `pipeline model fit`): "
        f"{format_number(alpha[0], 3) if alpha.size else '—'}; the largest |eq. 5 − DEM| / DEM of the depth "
        f"behind the shock over the replicates is "
        f"{format_number(100 * worst[0], 3) if worst.size and np.isfinite(worst[0]) else '—'} % (the reference "
        "paper reports < 15.6 % on steady flows; short surges never form its steady shock, see the sweep)."))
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
    return section
