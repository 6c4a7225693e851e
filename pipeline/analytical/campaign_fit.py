"""The model step of a campaign: fit eq. 5 to ``OUT/results.csv`` and write ``OUT/comparison.csv``.

One function, :func:`fit_campaign`, serves ``pipeline model fit OUT`` and the model stage of
``pipeline run``. The closure constants of eq. 5 (k, rho1/rho0, whether k is fitted) come from
the campaign's ``[model]`` table in campaign.toml (README, "Analytical models"); options given
on the command line win. The DEM columns of ``pipeline dem`` are kept: the comparison is rebuilt
with ``OUT/dem_results.csv`` when it exists. ``comparison.csv`` is rewritten only when its text
changes, so an unchanged campaign leaves the report current.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.analytical.calibration import MomentumFit, fit_alpha_u
from pipeline.analytical.tables import (
    comparison_table,
    numeric_column,
    open_fraction,
    read_dem_results,
    read_results,
)
from pipeline.errors import InputError
from pipeline.paper import DEVIATION_PERCENT

COMPARISON_CSV = "comparison.csv"


class NothingToFit(InputError):
    """No run of results.csv has what eq. 5 is fitted to (the measured h1/h0): a campaign
    without video, say. Not a failure of the model step, which then skips."""


@dataclass(frozen=True)
class ModelSettings:
    """eq. 5's closure constants for a campaign (campaign.toml ``[model]``; defaults: the paper's
    k = 1, rho1 = rho0, k not fitted)."""

    earth_pressure_k: float = 1.0
    density_ratio: float = 1.0
    fit_k: bool = False
    source: str = "defaults"


@dataclass
class CampaignFit:
    """What :func:`fit_campaign` did.

    Attributes
    ----------
    fit : MomentumFit or None
        The least-squares fit (None when ``alpha_u`` was given).
    alpha_u, k, density_ratio : float
        The parameters comparison.csv was written with.
    path : Path
    written : bool
        Whether comparison.csv changed.
    n_runs : int
        Rows of comparison.csv (the runs of results.csv).
    lines : list of str
        What to tell the user (the fit's estimate, its interval and deviation, notes).
    """

    fit: MomentumFit | None
    alpha_u: float
    k: float
    density_ratio: float
    path: Path
    written: bool
    n_runs: int
    lines: list[str] = field(default_factory=list)

    @property
    def headline(self) -> str:
        """alpha_u with its interval (or "given"), in one line."""
        if self.fit is None:
            return f"alpha_u = {self.alpha_u:g} (given, not fitted)"
        low, high = self.fit.alpha_u_ci
        return (f"alpha_u = {self.alpha_u:.4g} ± {self.fit.alpha_u_se:.2g}, "
                f"{100 * self.fit.confidence:g} % CI [{low:.4g}, {high:.4g}], k = {self.k:.4g}")


def campaign_model_settings(campaign_dir: Path) -> ModelSettings:
    """The ``[model]`` table of ``CAMPAIGN/campaign.toml`` (validated with the whole file).

    Raises
    ------
    ManifestError
        campaign.toml is invalid (file and field named).
    """
    from pipeline.manifest import CAMPAIGN_FILE, load_campaign_file

    data, _ = load_campaign_file(Path(campaign_dir))  # the schema checks [model] with the rest
    model = data.get("model") or {}
    if not model:
        return ModelSettings()
    return ModelSettings(float(model.get("earth_pressure_k", 1.0)), float(model.get("density_ratio", 1.0)),
                         bool(model.get("fit_k", False)), f"{CAMPAIGN_FILE} [model]")


def fit_campaign(out_dir: Path, settings: ModelSettings = ModelSettings(), *,
                 alpha_u: float | None = None) -> CampaignFit:
    """Fit alpha_u (and k with ``settings.fit_k``) of eq. 5 on ``OUT/results.csv`` and write
    ``OUT/comparison.csv`` (module docstring); ``alpha_u`` given: no fit, that value is used.

    Raises
    ------
    InputError
        results.csv is absent (file named).
    NothingToFit
        It lacks the measured h1/h0, or too few runs have it.
    """
    from pipeline.reduce.results import csv_text, write_text_if_changed

    out_dir = Path(out_dir)
    results_csv = out_dir / "results.csv"
    try:
        results = read_results(out_dir)
    except FileNotFoundError:
        raise InputError(results_csv, "", f"not found: run `pipeline reduce {out_dir}` first") from None
    k, ratio = settings.earth_pressure_k, settings.density_ratio
    constants = f"k = {k:g}" + (" (start; fitted)" if settings.fit_k else "") + f", rho1/rho0 = {ratio:g}"
    lines = []
    fit = None
    if alpha_u is not None:
        lines.append(f"alpha_u = {alpha_u:g} (given, not fitted); {constants}")
    else:
        if "shock_depth_ratio" not in results:
            raise NothingToFit(results_csv, "shock_depth_ratio", "no such column (the measured h1/h0 "
                               "to fit on); give alpha_u to write comparison.csv without a fit")
        try:
            fit = fit_alpha_u(numeric_column(results, "froude"), open_fraction(results),
                              numeric_column(results, "shock_depth_ratio"), k=k,
                              density_ratio=ratio, fit_k=settings.fit_k)
        except ValueError as exc:  # too few runs with Fr, B and h1/h0
            raise NothingToFit(results_csv, "shock_depth_ratio", str(exc)) from None
        alpha_u, k = fit.alpha_u, fit.k
        lines += describe_fit(fit, settings, results)
    table = comparison_table(results, alpha_u=alpha_u, k=k, density_ratio=ratio,
                             dem_results=read_dem_results(out_dir))
    path = out_dir / COMPARISON_CSV
    written = write_text_if_changed(path, csv_text(table))
    return CampaignFit(fit, float(alpha_u), float(k), ratio, path, written, len(table), lines)


def describe_fit(fit: MomentumFit, settings: ModelSettings, results) -> list[str]:
    """The fit's estimate, interval and deviation, and what the user should know about it."""
    level = f"{100 * fit.confidence:g} %"
    fixed = "" if settings.fit_k else f", k = {fit.k:g}"
    lines = [f"fit of eq. 5 to the shock-depth ratios of {fit.n_points} of {len(results)} runs "
             f"(rho1/rho0 = {settings.density_ratio:g}{fixed}; constants from {settings.source}):",
             f"  alpha_u = {fit.alpha_u:.4g} ± {fit.alpha_u_se:.2g} (standard error), "
             f"{level} CI [{fit.alpha_u_ci[0]:.4g}, {fit.alpha_u_ci[1]:.4g}]"]
    if settings.fit_k:
        lines.append(f"  k = {fit.k:.4g} ± {fit.k_se:.2g} (standard error), "
                     f"{level} CI [{fit.k_ci[0]:.4g}, {fit.k_ci[1]:.4g}]")
    lines.append(f"  rms residual of H: {fit.rms_residual:.3g}; runs without an upstream shock at "
                 f"the optimum: {int(fit.inadmissible.sum())}")
    lines.append("  maximum relative deviation of the momentum model vs the data: "
                 f"{100 * fit.max_relative_deviation:.1f} % (reference paper: < {DEVIATION_PERCENT} % vs its DEM)")
    b = open_fraction(results)
    checks = int(np.sum(b == 0))
    if checks and not math.isnan(fit.alpha_u):
        lines.append(f"  {checks} check-dam run(s) (B = 0): eq. 5 does not depend on alpha_u there, "
                     "so they test k and rho1/rho0 alone")
    if not fit.success or "bound" in fit.message or "determine" in fit.message:
        lines.append(f"  note: {fit.message}")
    if fit.inadmissible.any() and "run_id" in results:
        ids = ", ".join(results["run_id"].astype(str)[fit.inadmissible])
        lines.append(f"  no upstream shock at the optimum (Fr above the Froude limit): {ids}")
    return lines
