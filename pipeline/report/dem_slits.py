"""The DEM slit-size study section of the report (``OUT/dem_slits_summary.csv``, ``pipeline dem slits``).

:func:`slits_section` returns None when the study has not been run, so the report shows nothing;
otherwise a figure of alpha1, alpha2, the passed fraction and the runup ratio against b/Dmax per
group (the check dam at 0, the paper's critical spacing, :data:`pipeline.paper.CRITICAL_B_OVER_DMAX`,
dashed), the table of the paper's
claims as the DEM finds them, and the summary table. The DEM result is shown as it is: nothing
here is fitted or scaled to the paper. A missing, unreadable or malformed file gives a warning
naming it. Definitions: ``docs/dem_studies.md``. Only reads OUT.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.paper import CRITICAL_B_OVER_DMAX
from pipeline.report.dem_replicates import stored_bool, text_cell
from pipeline.report.document import Figure, Paragraph, Section, Table
from pipeline.report.figures import legend_outside, line_labels, new_figure, numbers
from pipeline.report.formatting import MISSING, format_number, format_value_u
from pipeline.report.style import GROUP_COLOURS, GROUP_MARKERS, group_key, group_text
from pipeline.studies.slits import CLAIMS_COLUMNS, SLITS_CLAIMS_CSV, SLITS_CSV, SLITS_SUMMARY_CSV

#: Columns without which the summary cannot be shown.
SUMMARY_REQUIRED = ("group", "b_over_dmax", "alpha1", "alpha2")
#: The figure's panels: (column, axis label, title).
PANELS = (
    ("alpha1", "α1 = P_peak / (ρ v²) (–)", "(a) frontal dynamic pressure coefficient"),
    ("alpha2", "α2 = F'_peak / (ρ v² h) (–)", "(b) peak dynamic pressure coefficient"),
    ("passed_fraction", "passed fraction (–)", "(c) share of the grains past the barrier"),
    ("runup_ratio", "runup ratio R/h (–)", "(d) face runup over the approach depth"),
)
#: Summary table: (column, header, its spread column or None).
SUMMARY_LAYOUT = (
    ("group", "group (θ-Cs)", None), ("barrier_type", "barrier", None), ("b_over_dmax", "b/Dmax (–)", None),
    ("B", "B (–)", None), ("n", "replicas", None), ("alpha1", "α1 ± spread (–)", "alpha1_spread"),
    ("alpha2", "α2 ± spread (–)", "alpha2_spread"),
    ("passed_fraction", "passed ± spread (–)", "passed_fraction_spread"),
    ("runup_m", "runup ± spread (m)", "runup_m_spread"), ("runup_ratio", "R/h (–)", None),
    ("approach_ok", "approach ok", None), ("flags", "flags", None),
)
SUMMARY_TEXT = ("group", "barrier_type", "approach_ok", "flags")


def _read(path: Path, required: tuple[str, ...], *, text: bool = False) -> tuple[pd.DataFrame | None, str]:
    """The table at ``path`` and ``""``, or None and why it cannot be shown. ``text``: every cell
    as written (``n/a`` stays text)."""
    if not path.is_file():
        return None, f"{path.name} is absent: “pipeline dem slits” writes it with the summary."
    try:
        table = pd.read_csv(path, dtype=str, keep_default_na=False) if text else pd.read_csv(path)
    except (OSError, ValueError) as exc:
        return None, f"{path.name} cannot be read: {exc}"
    missing = [c for c in required if c not in table]
    if missing:
        return None, (f"{path.name} lacks the columns {', '.join(missing)}: written by another version? "
                      "Run “pipeline dem slits” again.")
    if table.empty:
        return None, f"{path.name} holds no rows."
    return table, ""


def spacing(table: pd.DataFrame) -> np.ndarray:
    """b/Dmax per row, 0 for a check dam left empty."""
    x = numbers(table, "b_over_dmax")
    if "barrier_type" in table:
        x = np.where(np.isnan(x) & (table["barrier_type"].astype(str).str.lower() == "check").to_numpy(), 0.0, x)
    return x


def groups(table: pd.DataFrame) -> list[tuple[str, str]]:
    """(group text, legend label) in the order of the groups' (inclination, solid fraction), as the
    experiment's Fig. 3 orders them (so the same groups get the same colours)."""
    keys = {}
    for name, incl, cs in zip(table["group"].astype(str), numbers(table, "inclination_deg"),
                              numbers(table, "solid_fraction"), strict=True):
        keys.setdefault(name, group_key(incl, cs))
    order = sorted(keys, key=lambda name: (keys[name], name))
    return [(name, name if keys[name] == (-1.0, -1.0) else f"{name}: {group_text(keys[name])}") for name in order]


def _spread(table: pd.DataFrame, column: str) -> np.ndarray:
    """The error bar of ``column``: its spread over the replicas (0 where unknown)."""
    return np.nan_to_num(numbers(table, f"{column}_spread"))


def _mark_critical(ax) -> None:
    ax.axvline(CRITICAL_B_OVER_DMAX, color="0.35", ls="--", lw=0.9, zorder=1)
    line_labels(ax, {CRITICAL_B_OVER_DMAX: f"{CRITICAL_B_OVER_DMAX:g} (critical, paper)"})


def slits_figure(table: pd.DataFrame):
    """alpha1, alpha2, passed fraction and runup ratio against b/Dmax, one line per group, error
    bars the replicas' spread, the check dam at b/Dmax = 0, the paper's critical spacing dashed."""
    fig = new_figure(6.4)
    axes = fig.subplots(2, 2).ravel()
    x = spacing(table)
    names = table["group"].astype(str).to_numpy()
    for ax, (column, label, title) in zip(axes, PANELS, strict=True):
        ax.set_title(title)
        ax.set_xlabel("relative post spacing b/Dmax (–); check dam at 0")
        ax.set_ylabel(label)
        _mark_critical(ax)
        y, err = numbers(table, column), _spread(table, column)
        drawn = False
        for i, (name, legend) in enumerate(groups(table)):
            sel = (names == name) & np.isfinite(x) & np.isfinite(y)
            if not sel.any():
                continue
            order = np.argsort(x[sel])
            ax.errorbar(x[sel][order], y[sel][order], yerr=err[sel][order], color=GROUP_COLOURS[i % len(GROUP_COLOURS)],
                        marker=GROUP_MARKERS[i % len(GROUP_MARKERS)], ms=5, lw=1, capsize=3, label=legend)
            drawn = True
        if drawn:
            ax.set_xlim(-0.3, max(np.nanmax(x, initial=0.0) + 0.3, CRITICAL_B_OVER_DMAX + 0.6))
        else:
            ax.text(0.5, 0.5, f"no case has {column}", ha="center", va="center", transform=ax.transAxes,
                    color="0.4")
    drawn = [ax for ax in axes[1::2] if ax.get_legend_handles_labels()[0]] or [
        ax for ax in axes if ax.get_legend_handles_labels()[0]]
    if drawn:  # one legend, right of a right-hand panel, outside the data
        legend_outside(drawn[0], fontsize=7, title="group (θ-Cs)", title_fontsize=7)
    return fig


def _cell(record: dict, column: str, spread: str | None) -> str:
    value = record.get(column)
    if column == "approach_ok":
        return {True: "yes", False: "no"}.get(stored_bool(value), MISSING)
    if column in SUMMARY_TEXT:
        return text_cell(value)
    return format_value_u(value, record.get(spread)) if spread else format_number(value)


def summary_table(table: pd.DataFrame) -> Table:
    """The study's summary, one row per (group, b/Dmax)."""
    layout = [entry for entry in SUMMARY_LAYOUT if entry[0] in table]
    rows = [[_cell(record, column, spread if spread in table else None) for column, _, spread in layout]
            for record in table.to_dict("records")]
    return Table([header for _, header, _ in layout], rows,
                 text_columns={i for i, (c, _, _) in enumerate(layout) if c in SUMMARY_TEXT},
                 caption=f"{SLITS_SUMMARY_CSV}: replica means ± their standard deviation per group and "
                 f"spacing; every replica is in {SLITS_CSV}, the means' uncertainties in the CSV's alpha1_u "
                 "and alpha2_u.")


def claims_table(table: pd.DataFrame) -> Table:
    """The paper's claims and what the DEM shows, with whether each holds."""
    rows = [[text_cell(record.get(c)) for c in CLAIMS_COLUMNS] for record in table.to_dict("records")]
    kinds = ["warning" if row[-1] == "no" else "" for row in rows]
    return Table(["group", "the paper's claim", "paper", "DEM", "holds"], rows,
                 text_columns=set(range(len(CLAIMS_COLUMNS))), row_kinds=kinds,
                 caption=f"{SLITS_CLAIMS_CSV}: each finding of the reference paper on b/Dmax against the "
                 "DEM's numbers; holds: yes, no, or n/a (the DEM cannot judge it).")


def _intro(table: pd.DataFrame) -> str:
    names = [name for name, _ in groups(table)]
    replicas = numbers(table, "n")
    matched = ""
    if "approach_ok" in table:
        ok = sum(stored_bool(v) is True for v in table["approach_ok"])
        matched = (f" The approach flow matched its target (v within 5 %, h within 10 %, every replica) in "
                   f"{ok} of {len(table)} cases.")
    if not np.isfinite(replicas).any():
        n_text = "replicas per case not recorded"
    else:
        low, high = format_number(np.nanmin(replicas)), format_number(np.nanmax(replicas))
        n_text = f"{low if low == high else f'{low}–{high}'} replicas per case"
    return ("The slit-size study by DEM (“pipeline dem slits”): per group of the reference paper's Fig. 3 "
            f"({', '.join(names)}), one fixed approach flow against a check dam and slit dams of several b/Dmax "
            f"at the real grain size, {n_text}, each reduced by the experiment's rules." + matched
            + " Definitions: docs/dem_studies.md.")


def slits_section(inputs_dir: Path) -> Section | None:
    """The DEM slit-size study section, or None when ``inputs_dir/dem_slits_summary.csv`` does not exist.

    Parameters
    ----------
    inputs_dir : Path
        The output folder (``OUT``) holding the study's tables.

    Returns
    -------
    Section or None
    """
    path = Path(inputs_dir) / SLITS_SUMMARY_CSV
    if not path.is_file():
        return None
    section = Section("Slit-size study by DEM", "dem-slits")
    table, problem = _read(path, SUMMARY_REQUIRED)
    if table is None:
        section.add(Paragraph(problem, "warning"))
        return section
    section.add(Paragraph(_intro(table)))
    section.add(Figure(lambda: slits_figure(table),
                       caption="DEM replica means against b/Dmax per group, error bars ± the replicas' standard "
                       "deviation (the runup ratio's from the runup's); the check dam at b/Dmax = 0; dashed: the "
                       f"paper's critical spacing {CRITICAL_B_OVER_DMAX:g}. The DEM result is shown as it is, not tuned "
                       "to the paper.",
                       alt="DEM slit-size study against b/Dmax"))
    claims, problem = _read(Path(inputs_dir) / SLITS_CLAIMS_CSV, CLAIMS_COLUMNS, text=True)
    section.add(claims_table(claims) if claims is not None else Paragraph(problem, "warning"))
    section.add(summary_table(table))
    return section
