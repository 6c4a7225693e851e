"""The campaign summary section: inputs found, failed runs, the results table, the campaign
figures and the flags of every run."""
from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline import paper
from pipeline.analytical.tables import open_fraction
from pipeline.report import figures
from pipeline.report.document import BulletList, Figure, Paragraph, Section, Table, anchor_for
from pipeline.report.formatting import MISSING, format_number, format_value, is_number, results_rows
from pipeline.report.inputs import CampaignInputs, failure_of, result_flags
from pipeline.report.style import GroupStyles

#: Flag explanations shown under the flags table (codes of ingest, video and reduce).
FLAG_NOTES = {
    "no_video": "the run has no video; v and h come from the [reduce] overrides of run.toml, or are empty",
    "clock_unsynced": "video clock not synchronised to the DAQ trigger (video t = 0 taken as DAQ t = 0)",
    "sensor_saturated": "a sensor's raw record has a flat top at its maximum",
    "not_reduced": "the run file has no /reduced group",
    "reduce_failed": "the reduction failed this time (row from an earlier reduction, if any)",
    "reduced_stale": "/reduced predates the run's current inputs",
    "unreadable_run_file": "the run file cannot be read",
}


def fig3_source(inputs: CampaignInputs) -> tuple[pd.DataFrame | None, str]:
    """The Fig. 3 table: fig3_alpha_vs_b_dmax.csv, else results.csv (same column names)."""
    if inputs.fig3 is not None:
        return inputs.fig3, "fig3_alpha_vs_b_dmax.csv"
    if inputs.results is not None:
        return inputs.results, "results.csv (fig3_alpha_vs_b_dmax.csv absent)"
    return None, "no results"


def group_styles(inputs: CampaignInputs) -> GroupStyles:
    """Colours and markers of the campaign's groups (from results.csv, else the run files)."""
    if inputs.results is not None:
        pairs = zip(figures.numbers(inputs.results, "inclination_deg"),
                    figures.numbers(inputs.results, "solid_fraction"), strict=True)
        return GroupStyles.from_pairs(pairs)
    pairs = []
    for run in inputs.runs:
        if run.run is not None:
            manifest = run.run.manifest
            pairs.append(((manifest.get("flume") or {}).get("inclination_deg", np.nan),
                          (manifest.get("material") or {}).get("solid_fraction", np.nan)))
    return GroupStyles.from_pairs(pairs)


def _counts(inputs: CampaignInputs) -> str:
    total = len(inputs.runs)
    with_file = sum(r.run is not None for r in inputs.runs)
    reduced = sum(r.reduced is not None for r in inputs.runs)
    failed = sum(bool(failure_of(inputs, r)) for r in inputs.runs)
    return (f"{total} runs: {with_file} with a run file, {reduced} reduced, {failed} failed or incomplete. "
            f"Output folder: {inputs.out_dir}.")


def _results_table(inputs: CampaignInputs) -> Table | Paragraph:
    if inputs.results is None:
        return Paragraph("No results table: results.csv is absent (run “pipeline reduce OUT”).", "missing")
    header, rows = results_rows(inputs.results)
    ids = inputs.results["run_id"].astype(str).tolist() if "run_id" in inputs.results else [""] * len(rows)
    kinds = []
    for run_id in ids:
        run = inputs.run(run_id)
        kinds.append("failure" if run is not None and failure_of(inputs, run) else "")
    text = {i for i, c in enumerate(header) if c in ("run", "barrier", "flags")}
    links = [anchor_for("run", run_id) if inputs.run(run_id) is not None else "" for run_id in ids]
    filters = tuple(i for i, c in enumerate(header) if c in ("barrier", "θ (deg)", "Cs (–)", "flags"))
    return Table(header, rows, caption="Values ± standard uncertainty (linear propagation); units in the headers; "
                 "—: not determined. h1/h0: depth behind the reflected shock over the approach depth.",
                 text_columns=text, row_kinds=kinds, row_links=links, filter_columns=filters, wide=True)


def _bands_table(bands: pd.DataFrame) -> Table:
    band_low, band_high = paper.BAND_LOW_MAX, paper.BAND_HIGH_MIN
    rows = []
    for record in bands.to_dict("records"):
        def pct(key: str, record=record) -> str:
            value, u = record.get(key), record.get(f"{key}_u")
            if not is_number(value):
                return MISSING
            value = 100 * float(value)
            return f"{value:.1f} ± {100 * float(u):.1f}" if is_number(u) else f"{value:.3g}"

        low, high = pct("paper_drop_min"), pct("paper_drop_max")
        rows.append([format_value(record.get("group")), pct("drop_low_to_mid"), pct("drop_low_to_high"),
                     MISSING if MISSING in (low, high) else f"{low}–{high}",
                     format_value(record.get("shows_paper_drop")), format_number(record.get("critical_b_over_dmax"), 3),
                     format_value(record.get("critical_matches_paper"))])
    return Table(["group (θ-Cs)", "α2 drop low→mid (%)", "α2 drop low→high (%)", "paper drop low→high (%)",
                  "shows paper drop", "critical b/Dmax (–)", f"matches paper {paper.CRITICAL_B_OVER_DMAX:g}"], rows,
                 text_columns={0, 4, 6},
                 caption=f"alpha2_bands.csv: bands b/Dmax ≤ {band_low:g} (low), {band_low:g}–{band_high:g} (mid), "
                 f"≥ {band_high:g} (high); drops ± standard uncertainty; —: not determined or not applicable.")


def _flags_table(inputs: CampaignInputs) -> Table:
    rows, kinds = [], []
    for run in inputs.runs:
        failure = failure_of(inputs, run)
        file_flags = run.run.flags if run.run is not None else []
        video = (run.run.attrs.get("video") if run.run is not None else None) or {}
        video_flags = video.get("flags") if isinstance(video, dict) else None
        reduced_flags = (run.reduced or {}).get("flags")
        rows.append([run.run_id, *(format_value(flags) for flags in (result_flags(inputs, run.run_id), file_flags,
                                                                    video_flags, reduced_flags)),
                     failure or MISSING])
        kinds.append("failure" if failure else "")
    return Table(["run", "results.csv flags", "run file flags", "video flags", "reduce flags", "failure"],
                 rows, text_columns={0, 1, 2, 3, 4, 5}, row_kinds=kinds)


def summary_section(inputs: CampaignInputs, params: figures.ModelParameters) -> Section:
    """The campaign summary (section 1 of the report)."""
    section = Section("Campaign summary", "campaign-summary")
    section.add(Paragraph(_counts(inputs)))
    if inputs.missing:
        section.add(Paragraph("Inputs not found (the report shows what exists):", "warning"))
        section.add(BulletList(list(inputs.missing), "missing"))
    failures = [(r.run_id, failure_of(inputs, r)) for r in inputs.runs if failure_of(inputs, r)]
    failed = section.add(Section("Failed runs", "failed-runs"))
    if failures:
        failed.add(BulletList([f"{run_id}: {why}" for run_id, why in failures], "failure"))
    else:
        failed.add(Paragraph("No run failed."))
    table = section.add(Section("Results", "results"))
    table.add(_results_table(inputs))

    styles = group_styles(inputs)
    fig3_table, source = fig3_source(inputs)
    fig3 = section.add(Section("α1 and α2 against b/Dmax (reference paper, Fig. 3)", "fig3"))
    fig3.add(Figure(lambda: figures.fig3_figure(fig3_table, styles),
                    caption=f"α1 (a) and α2 (b) against the relative post spacing b/Dmax per group "
                    f"(inclination θ, solid fraction Cs), error bars ± one standard uncertainty; dashed lines: "
                    f"the band limits b/Dmax = {paper.BAND_LOW_MAX:g} and {paper.BAND_HIGH_MIN:g}, the latter "
                    f"the paper's critical spacing; grey: b/Dmax ≤ {paper.BAND_LOW_MAX:g}, where the slits act "
                    f"as a check dam. Source: {source}.",
                    alt="alpha1 and alpha2 against b/Dmax"))
    if inputs.bands is not None:
        fig3.add(_bands_table(inputs.bands))
    else:
        fig3.add(Paragraph("alpha2_bands.csv is absent: no band table.", "missing"))

    runup = section.add(Section("Runup against Froude number", "runup-froude"))
    runup.add(Paragraph(
        "Eq. 5 (momentum approach) predicts h1/h0, the depth behind the reflected shock, not the runup "
        "at the barrier face (README, section Reduction): panel (a) compares it with the measured h1/h0 "
        "(results.csv shock_depth_ratio), panel (b) the face runup ratio R/h with the point-mass energy "
        f"model. Model parameters: {params.text()}. Curves end where eq. 5 has no upstream shock, at the "
        "Froude limit."))
    results = inputs.results
    runup.add(Figure(lambda: figures.runup_froude_figure(results, styles, params),
                     caption="Measured ratios (markers: group; colour in (a): open fraction B) with the momentum "
                     "model's curves for the campaign's B values, the hydraulic jump (dotted) and the energy "
                     "model (dashed). Error bars ± one standard uncertainty.",
                     alt="runup ratio against Froude number"))

    predicted = section.add(Section("Predicted against measured runup", "predicted-measured"))
    predicted.add(Paragraph(_deviation_text(inputs, params)))
    predicted.add(Figure(lambda: figures.predicted_measured_figure(results, styles, params),
                         caption="Filled: eq. 5 vs measured h1/h0; open: energy model vs measured R/h; band: "
                         f"±{paper.DEVIATION_PERCENT} %, the reference paper's largest deviation of eq. 5 from "
                         "its DEM runs. "
                         + ("The DEM replicates are compared in the section DEM replicates of the runs."
                            if _has_dem(inputs) else "No DEM replicate in this campaign."),
                         alt="predicted against measured runup"))

    flags = section.add(Section("Flags and warnings per run", "flags"))
    flags.add(_flags_table(inputs))
    flags.add(BulletList([f"{code}: {text}" for code, text in FLAG_NOTES.items()], "note"))
    return section


def _has_dem(inputs: CampaignInputs) -> bool:
    """Whether comparison.csv holds a DEM replicate (the rule of the DEM replicates section)."""
    table = inputs.comparison
    return table is not None and bool(np.isfinite(figures.numbers(table, "dem_froude")).any()
                                      or np.isfinite(figures.numbers(table, "dem_n_particles")).any())


def _deviation_text(inputs: CampaignInputs, params: figures.ModelParameters) -> str:
    if inputs.results is None:
        return "No results: nothing to compare."
    momentum, _ = figures.predicted_runup(inputs.results, params)
    shock = figures.numbers(inputs.results, "shock_depth_ratio")
    ok = np.isfinite(momentum) & np.isfinite(shock) & (shock > 0)
    if not ok.any():
        return "No run has both a measured h1/h0 and an eq. 5 solution."
    deviation = np.abs(momentum[ok] - shock[ok]) / shock[ok]
    within = int((deviation <= paper.DEVIATION).sum())
    text = (f"Eq. 5 against the measured h1/h0 of {int(ok.sum())} runs: largest relative deviation "
            f"{100 * deviation.max():.1f} %, {within} of {int(ok.sum())} within ±{paper.DEVIATION_PERCENT} % "
            "(the reference paper's bound against its DEM).")
    return f"{text} {_worst_run_text(inputs.results, ok, deviation)} Model parameters: {params.text()}."


def _worst_run_text(results, ok: np.ndarray, deviation: np.ndarray) -> str:
    """One sentence on the run eq. 5 misses most, and what its deviation can and cannot mean."""
    worst = int(np.flatnonzero(ok)[int(np.argmax(deviation))])
    run = str(results["run_id"].iloc[worst]) if "run_id" in results else f"row {worst + 1}"
    b = open_fraction(results)[worst]
    if not np.isfinite(b) or b == 0:  # a check dam: nothing in eq. 5 was fitted to it
        return (f"The largest is {run}, a check dam: there eq. 5 has no free parameter (alpha_u does "
                "not enter at B = 0), so its deviation tests k and ρ1/ρ0, not the fit.")
    if deviation.max() <= paper.DEVIATION:
        return (f"The largest is {run} (B = {b:.2f}): within the scatter the paper reports, so eq. 5 "
                "with these constants describes the campaign.")
    return (f"The largest is {run} (B = {b:.2f}): beyond the paper's bound, so at these constants the "
            "campaign's depth behind the shock does not follow eq. 5 (other k or ρ1/ρ0, or a flow "
            "too short for a steady shock, can explain it).")
