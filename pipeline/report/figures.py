"""Campaign figures: the reference paper's Fig. 3 analogue, runup against Froude number with the
analytical models, and predicted against measured runup.

Each function takes tables (pandas DataFrames as read from OUT) and returns a matplotlib
figure. Model curves come from :mod:`pipeline.analytical`; nothing else is computed here.
Every figure works with missing columns or rows: an empty panel says what is absent.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from pipeline.paper import BAND_HIGH_MIN, BAND_LOW_MAX, DEVIATION_PERCENT
from pipeline.paper import DEVIATION as PAPER_DEVIATION
from pipeline.report.style import WIDTH_IN, GroupStyles, group_key, group_text

#: alpha_u used for the model curves when comparison.csv holds no fit and none is given.
DEFAULT_ALPHA_U = 0.5


@dataclass(frozen=True)
class ModelParameters:
    """Parameters of eq. 5 for the model curves, and where alpha_u came from (shown in text).

    ``source`` completes "alpha_u ..." and holds no parentheses: :meth:`text` is often quoted
    inside parentheses.
    """

    alpha_u: float
    k: float = 1.0
    density_ratio: float = 1.0
    source: str = ""

    def text(self) -> str:
        text = f"alpha_u = {self.alpha_u:.3g}, k = {self.k:.3g}, ρ1/ρ0 = {self.density_ratio:.3g}"
        return f"{text}; alpha_u {self.source}" if self.source else text


def model_parameters(comparison: pd.DataFrame | None, alpha_u: float | None = None) -> ModelParameters:
    """eq. 5's parameters: ``alpha_u`` if given, else comparison.csv's, else :data:`DEFAULT_ALPHA_U`."""
    def first(column: str, default: float) -> float:
        if comparison is None or column not in comparison:
            return default
        values = pd.to_numeric(comparison[column], errors="coerce").dropna()
        return float(values.iloc[0]) if len(values) else default

    k, ratio = first("k", 1.0), first("density_ratio", 1.0)
    if alpha_u is not None:
        return ModelParameters(alpha_u, k, ratio, "given with --alpha-u")
    fitted = first("alpha_u", float("nan"))
    if np.isfinite(fitted):
        return ModelParameters(fitted, k, ratio, "fitted by “pipeline model fit”, read from comparison.csv")
    return ModelParameters(DEFAULT_ALPHA_U, k, ratio, f"is the stated default {DEFAULT_ALPHA_U:g}, not fitted to "
                           "this campaign: comparison.csv holds no fit")


def numbers(table: pd.DataFrame | None, column: str) -> np.ndarray:
    """A numeric column as floats (NaN where absent or not a number)."""
    if table is None or column not in table:
        return np.full(0 if table is None else len(table), np.nan)
    return pd.to_numeric(table[column], errors="coerce").to_numpy(dtype=float)


def open_fraction(table: pd.DataFrame) -> np.ndarray:
    """B per run, 0 for a check dam whose B is empty."""
    b = numbers(table, "B")
    if "barrier_type" in table:
        check = (table["barrier_type"].astype(str).str.lower() == "check").to_numpy()
        b = np.where(np.isnan(b) & check, 0.0, b)
    return b


def group_keys(table: pd.DataFrame) -> list[tuple[float, float]]:
    """Group key of each row."""
    return [group_key(i, c) for i, c in zip(numbers(table, "inclination_deg"),
                                             numbers(table, "solid_fraction"), strict=True)]


def new_figure(height_in: float, width_in: float = WIDTH_IN):
    """A constrained-layout figure of the report's width (not registered with pyplot's state)."""
    from matplotlib.figure import Figure

    return Figure(figsize=(width_in, height_in), layout="constrained")


def _no_data(ax, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4", wrap=True)


def line_labels(ax, marks: dict[float, str]) -> None:
    """Name vertical lines on a top axis: above the data, clear of it and of a legend."""
    top = ax.secondary_xaxis("top")
    top.set_xticks(list(marks), labels=list(marks.values()))
    top.tick_params(labelsize=7, length=3, pad=1)


def _mark_bands(ax) -> None:
    ax.axvspan(-0.2, BAND_LOW_MAX, color="0.92", zorder=0, lw=0)
    for x in (BAND_LOW_MAX, BAND_HIGH_MIN):
        ax.axvline(x, color="0.35", ls="--", lw=0.9, zorder=1)
    line_labels(ax, {BAND_LOW_MAX: f"{BAND_LOW_MAX:g}", BAND_HIGH_MIN: f"{BAND_HIGH_MIN:g} (critical)"})


def legend_outside(ax, **kwargs):
    """The legend right of ``ax``, outside it (the constrained layout makes room): it covers no
    data and no label."""
    return ax.legend(loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0, **kwargs)


def fig3_figure(fig3: pd.DataFrame | None, styles: GroupStyles):
    """alpha1 and alpha2 against b/Dmax per (inclination, solid fraction), with error bars.

    Parameters
    ----------
    fig3 : pandas.DataFrame or None
        ``fig3_alpha_vs_b_dmax.csv`` (or results.csv: the same columns by name).
    styles : GroupStyles

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(4.0)
    axes = fig.subplots(1, 2)
    legend = None
    for ax, name, label in zip(axes, ("alpha1", "alpha2"),
                               ("α1 = P_peak / (ρ v²) (–)", "α2 = F'_peak / (ρ v² h) (–)"), strict=True):
        ax.set_xlabel("relative post spacing b/Dmax (–); check dam at 0")
        ax.set_ylabel(label)
        _mark_bands(ax)
        if fig3 is None or name not in fig3:
            _no_data(ax, f"no {name} values (results absent)")
            continue
        x, y, u = numbers(fig3, "b_over_dmax"), numbers(fig3, name), numbers(fig3, f"{name}_u")
        if "barrier_type" in fig3:
            x = np.where(np.isnan(x) & (fig3["barrier_type"].astype(str) == "check").to_numpy(), 0.0, x)
        keys = group_keys(fig3)
        plotted = False
        for key in styles.keys:
            sel = np.array([k == key for k in keys]) & np.isfinite(x) & np.isfinite(y)
            if not sel.any():
                continue
            order = np.argsort(x[sel])
            ax.errorbar(x[sel][order], y[sel][order], yerr=np.nan_to_num(u[sel][order]), color=styles.colour(key),
                        marker=styles.marker(key), ms=5, lw=1, capsize=3, label=group_text(key))
            plotted = True
        ax.set_xlim(-0.2, max(np.nanmax(x, initial=0.0) + 0.3, BAND_HIGH_MIN + 0.6))
        if plotted:
            legend = ax
        else:
            _no_data(ax, f"no run has {name}")
    if legend is not None:  # the groups are the same in both panels: one legend, right of the last
        legend_outside(legend, title="group", title_fontsize=7, fontsize=7)
    axes[0].set_title("(a) frontal dynamic pressure coefficient")
    axes[1].set_title("(b) peak dynamic pressure coefficient")
    return fig


def froude_grid(froude: np.ndarray) -> np.ndarray:
    """Froude numbers for the model curves: 0 to 15 % past the largest measured (at least 1)."""
    top = np.nanmax(froude) if np.isfinite(froude).any() else 1.0
    return np.linspace(0.0, max(1.0, 1.15 * top), 241)


def distinct_b(b: np.ndarray) -> np.ndarray:
    """The campaign's open fractions, sorted, rounded to 1e-4."""
    return np.unique(np.round(b[np.isfinite(b)], 4))


def runup_froude_figure(results: pd.DataFrame | None, styles: GroupStyles, params: ModelParameters):
    """(a) h1/h0 against Fr with eq. 5 per B; (b) face runup / h against Fr with the energy model.

    Eq. 5's h1 is the depth behind the reflected shock (results.csv ``shock_depth_ratio``),
    not the face runup (README, Reduction), so each model is drawn over the quantity it predicts.

    Returns
    -------
    matplotlib.figure.Figure
    """
    import matplotlib as mpl

    from pipeline.analytical import energy_runup, jump_runup, momentum_runup

    fig = new_figure(4.3)
    ax_shock, ax_face = fig.subplots(1, 2)
    for ax in (ax_shock, ax_face):
        ax.set_xlabel("Froude number Fr = v / √(g h cos θ) (–)")
    ax_shock.set_ylabel("depth ratio behind the shock h1/h0 (–)")
    ax_face.set_ylabel("face runup ratio R/h (–)")
    ax_shock.set_title("(a) eq. 5 (momentum) vs measured h1/h0")
    ax_face.set_title("(b) point-mass energy model vs measured face runup")
    if results is None:
        for ax in (ax_shock, ax_face):
            _no_data(ax, "results.csv absent")
        return fig
    fr, b = numbers(results, "froude"), open_fraction(results)
    grid = froude_grid(fr)
    values = distinct_b(b)
    cmap = mpl.colormaps["viridis"]
    norm = mpl.colors.Normalize(vmin=0.0, vmax=max(float(values.max()) if values.size else 1.0, 1e-6))
    for value in values:
        ax_shock.plot(grid, momentum_runup(grid, value, params.alpha_u, params.k, params.density_ratio),
                      color=cmap(norm(value)), lw=1.2)
    ax_shock.plot(grid, jump_runup(grid, params.k), color="0.3", ls=":", lw=1, label="hydraulic jump")
    ax_face.plot(grid, energy_runup(grid), color="0.3", ls="--", lw=1, label="energy 1 + Fr²/2")
    keys = group_keys(results)
    for ax, column in ((ax_shock, "shock_depth_ratio"), (ax_face, "runup_ratio")):
        y, u = numbers(results, column), numbers(results, f"{column}_u")
        fr_u = numbers(results, "froude_u")
        for key in styles.keys:
            sel = np.array([k == key for k in keys]) & np.isfinite(fr) & np.isfinite(y)
            if not sel.any():
                continue
            ax.errorbar(fr[sel], y[sel], xerr=np.nan_to_num(fr_u[sel]), yerr=np.nan_to_num(u[sel]), fmt="none",
                        ecolor="0.5", lw=0.7, zorder=2)
            colour = {"c": b[sel], "cmap": cmap, "norm": norm} if ax is ax_shock else {"color": styles.colour(key)}
            ax.scatter(fr[sel], y[sel], marker=styles.marker(key), s=30, edgecolors="k", linewidths=0.5,
                       zorder=3, label=group_text(key), **colour)
        if not np.isfinite(y).any():
            _no_data(ax, f"no run has {column}")
        ax.set_xlim(0, grid[-1])
        ax.set_ylim(bottom=0)
        ax.legend(loc="upper left")
    colourbar = fig.colorbar(mpl.cm.ScalarMappable(norm=norm, cmap=cmap), ax=ax_shock)
    colourbar.set_label("open fraction B (–): curve and marker colour")
    return fig


def predicted_runup(results: pd.DataFrame, params: ModelParameters) -> tuple[np.ndarray, np.ndarray]:
    """eq. 5's h1/h0 and the energy model's R/h at each run's Fr and B."""
    from pipeline.analytical import energy_runup, momentum_runup

    fr, b = numbers(results, "froude"), open_fraction(results)
    ok = np.isfinite(fr) & np.isfinite(b)
    momentum = np.full(len(results), np.nan)
    if ok.any():
        momentum[ok] = momentum_runup(fr[ok], b[ok], params.alpha_u, params.k, params.density_ratio)
    return momentum, np.asarray(energy_runup(fr), dtype=float)


def predicted_measured_figure(results: pd.DataFrame | None, styles: GroupStyles, params: ModelParameters,
                              dem: pd.DataFrame | None = None):
    """Predicted against measured runup with the band of the reference paper's largest deviation
    of eq. 5 from its DEM (:data:`pipeline.paper.DEVIATION`).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig = new_figure(4.6, 6.0)
    ax = fig.subplots()
    ax.set_xlabel("measured ratio (–): h1/h0 for eq. 5, R/h for the energy model")
    ax.set_ylabel("predicted ratio (–)")
    ax.set_title(f"predicted vs measured runup (band: ±{DEVIATION_PERCENT} %, the paper's eq. 5 vs DEM)")
    if results is None:
        _no_data(ax, "results.csv absent")
        return fig
    momentum, energy = predicted_runup(results, params)
    shock, face = numbers(results, "shock_depth_ratio"), numbers(results, "runup_ratio")
    everything = np.concatenate([a[np.isfinite(a)] for a in (momentum, energy, shock, face)] + [np.array([1.0])])
    top = 1.1 * float(everything.max())
    line = np.array([0.0, top])
    ax.plot(line, line, color="k", lw=0.8, label="1:1")
    ax.fill_between(line, line * (1 - PAPER_DEVIATION), line * (1 + PAPER_DEVIATION), color="0.85", lw=0,
                    label=f"±{DEVIATION_PERCENT} %")
    keys = group_keys(results)
    for key in styles.keys:
        sel = np.array([k == key for k in keys])
        colour, marker = styles.colour(key), styles.marker(key)
        ok = sel & np.isfinite(shock) & np.isfinite(momentum)
        if ok.any():
            ax.scatter(shock[ok], momentum[ok], color=colour, marker=marker, s=30, edgecolors="k", linewidths=0.5,
                       label=f"eq. 5, {group_text(key)}", zorder=3)
        ok = sel & np.isfinite(face) & np.isfinite(energy)
        if ok.any():
            ax.scatter(face[ok], energy[ok], facecolors="none", edgecolors=colour, marker=marker, s=30,
                       label=f"energy, {group_text(key)}", zorder=3)
    if dem is None:
        ax.text(0.98, 0.02, "DEM not drawn", transform=ax.transAxes, ha="right", va="bottom", color="0.4")
    ax.set_xlim(0, top)
    ax.set_ylim(0, top)
    ax.set_aspect("equal")
    ax.legend(loc="upper left", fontsize=7)
    return fig
