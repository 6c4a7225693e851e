"""The per-run sections: reduced values, notes, flags, sensor and video figures, key frames and
the DEM replicate (when one exists)."""
from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from pipeline.report.document import (
    BulletList,
    Figure,
    FigureUnavailable,
    Paragraph,
    Section,
    Table,
    anchor_for,
)
from pipeline.report.figure_cache import figure_key, file_stamp
from pipeline.report.formatting import (
    RESULTS_LAYOUT,
    TEXT_COLUMNS,
    format_number,
    format_value,
    format_value_u,
)
from pipeline.report.inputs import CampaignInputs, RunInputs, failure_of
from pipeline.report.interactive import sensor_traces
from pipeline.report.keyframes import key_frames, key_frames_figure, video_path
from pipeline.report.run_figures import sensors_figure, video_figure

#: Extra reduced values shown per run: (key, label with unit, scale).
RUN_EXTRAS = (
    ("shock_depth_m", "h1 behind the shock (mm)", 1e3),
    ("static_f_n_per_m", "static F' (N/m)", 1.0),
    ("pore_pressure_ratio", "pore-pressure ratio u/σ (–)", 1.0),
    ("arrival_time_s", "arrival time (s)", 1.0),
    ("p_peak_time_s", "P_peak time (s)", 1.0),
    ("f_peak_time_s", "F'_peak time (s)", 1.0),
    ("lowpass_hz", "low-pass cutoff (Hz)", 1.0),
)


def _values_table(run: RunInputs) -> Table:
    values = run.reduced or {}
    rows = []
    for key, label, scale in RESULTS_LAYOUT + RUN_EXTRAS:
        if key in TEXT_COLUMNS or key not in values:
            continue
        rows.append([label, format_value_u(values.get(key), values.get(f"{key}_u"), scale)])
    for key in ("velocity_source", "depth_source", "density_source", "p_peak_sensor"):
        if key in values:
            rows.append([{"p_peak_sensor": "P_peak sensor"}.get(key, key.replace("_", " ")),
                         format_value(values[key])])
    return Table(["quantity (unit)", "value ± u"], rows, text_columns={0})


#: ``/reduced`` attributes that record when and from what it was made, not what it holds.
_BOOKKEEPING = ("reduced_utc", "reduce_fingerprint", "package_version")


def drawn_from(run: RunInputs) -> str:
    """Hash of everything a run's figures draw: its channels, tracks, video analysis, flags,
    ``/reduced`` and manifest. The free-text notes are left out (no figure shows them), and so are
    when and from which inputs the file and ``/reduced`` were written: a run whose notes changed,
    or whose file was rewritten with the same data, keeps its figures (the drawing code's version
    is in every key)."""
    digest = hashlib.sha256()
    data = run.run
    for name in sorted(data.channels):
        channel = data.channels[name]
        digest.update(json.dumps([name, channel.kind, channel.unit, channel.dt_s, channel.t0_s, channel.meta],
                                 sort_keys=True, default=str).encode())
        for array in (channel.values, channel.time_s):
            if array is not None:
                digest.update(np.ascontiguousarray(array).tobytes())
    for name in sorted(data.tracks):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(data.tracks[name]).tobytes())
    for name in sorted(run.series):
        digest.update(name.encode())
        digest.update(np.ascontiguousarray(run.series[name]).tobytes())
    manifest = {k: v for k, v in data.manifest.items() if k != "notes"}
    reduced = {k: v for k, v in (run.reduced or {}).items() if k not in _BOOKKEEPING}
    digest.update(json.dumps([manifest, data.attrs.get("video"), data.flags, reduced],
                             sort_keys=True, default=str).encode())
    return digest.hexdigest()


def _unavailable(reason: str):
    def draw():
        raise FigureUnavailable(reason)
    return draw


def _key_frames_draw(run: RunInputs, campaign_dir: Path | None):
    def draw():
        frames = key_frames(run, campaign_dir)
        if not frames.frames:
            raise FigureUnavailable(f"key frames skipped: {frames.reason}")
        return key_frames_figure(run, frames)
    return draw


#: Flags that say a record was repaired, what was done, and where the counts are kept: in a
#: channel's ``meta`` (ingest) or in ``/reduced``'s ``details`` (reduction), per sensor.
REPAIRS = {
    "gaps_interpolated": ("non-finite samples filled linearly", "meta"),
    "baseline_outliers": ("pre-trigger samples left out of the baseline", "meta"),
    "nan_samples": ("missing samples filled before filtering", "details"),
    "spikes_removed": ("isolated spikes replaced before the peaks were taken", "details"),
}


def flag_line(run: RunInputs, flag: str) -> str:
    """``flag: <code>``, and for a repair what was done and to which sensors, how many samples
    (``flag: spikes_removed: isolated spikes replaced ...: P1 2, P3 1``)."""
    if flag not in REPAIRS:
        return f"flag: {flag}"
    what, where = REPAIRS[flag]
    if where == "meta":
        counts = {name: ch.meta.get(flag) for name, ch in run.run.channels.items() if ch.meta.get(flag)}
    else:
        details = (run.reduced or {}).get("details")
        counts = (details.get(flag) or {}) if isinstance(details, dict) else {}
    listed = ", ".join(f"{name} {int(n)}" for name, n in sorted(counts.items()))
    return f"flag: {flag}: {what}" + (f" ({listed} samples)" if listed else "")


def run_section(inputs: CampaignInputs, run: RunInputs) -> Section:
    """One run's subsection of the per-run section."""
    section = Section(f"Run {run.run_id}", anchor_for("run", run.run_id))
    failure = failure_of(inputs, run)
    if failure:
        section.add(Paragraph(f"FAILED: {failure}", "failure"))
    if run.run is None:
        return section
    manifest = run.run.manifest
    barrier, flume, material = (manifest.get(k) or {} for k in ("barrier", "flume", "material"))
    section.add(Paragraph(
        f"{barrier.get('type', '?')} dam, θ = {format_number(flume.get('inclination_deg'))}°, "
        f"Cs = {format_number(material.get('solid_fraction'))}, slit width b = "
        f"{format_number(1e3 * float(barrier['slit_width_m'])) + ' mm' if barrier.get('slit_width_m') else '—'}, "
        f"date {manifest.get('date', '—')}."))
    if manifest.get("notes"):
        section.add(Paragraph(f"Notes: {manifest['notes']}", "note"))
    flags = list(dict.fromkeys(run.run.flags + list((run.reduced or {}).get("flags") or [])))
    if flags:
        section.add(BulletList([flag_line(run, f) for f in flags], "warning"))
    if run.reduced is not None:
        section.add(_values_table(run))
    else:
        section.add(Paragraph("Not reduced: raw records only (run “pipeline reduce OUT”).", "missing"))
    if run.has_dem:
        section.add(Paragraph("A DEM replicate (/dem) exists in the run file; this report version does not "
                              "plot it yet.", "note"))
    else:
        section.add(Paragraph("DEM vs experiment: no DEM replicate for this run.", "missing"))
    cutoff = format_number((run.reduced or {}).get("lowpass_hz"))
    stamp = drawn_from(run)  # a run's figures show its run file's data only (key frames: and its video)
    caption = (f"Run {run.run_id}: barrier sensors raw (thin) and filtered (thick; the reduction's zero-phase "
               f"low-pass, cutoff {cutoff} Hz) with the arrival (dashed) and P_peak (▼); F'(t) with F'_peak; the "
               "pressure profile at F'_peak; basal sensors; trigger.")
    section.add(Figure(lambda: sensors_figure(run), caption=caption, alt=f"sensor time histories of {run.run_id}",
                       key=figure_key("sensors", stamp, caption), traces=lambda: sensor_traces(run)))
    if run.run.tracks:
        caption = (f"Run {run.run_id}: video tracks on the DAQ clock. (a) front position with the velocity fit "
                   "window (shaded) and the tangent of the fit at impact (slope v); (b) depth at the station with "
                   "h and h1; (c) material height at the face and the runup.")
        section.add(Figure(lambda: video_figure(run), caption=caption, alt=f"video tracks of {run.run_id}",
                           key=figure_key("video", stamp, caption)))
        path, reason = video_path(run, inputs.campaign_dir)
        draw = _unavailable(f"key frames skipped: {reason}") if path is None else _key_frames_draw(
            run, inputs.campaign_dir)
        caption = (f"Run {run.run_id}: key frames (approach, impact, runup maximum) with the detected front "
                   "(green), the depth station (blue, dashed) and the barrier face (orange) drawn through the "
                   "bed-to-pixel homography of the manifest markers.")
        section.add(Figure(draw, caption=caption, alt=f"key frames of {run.run_id}",
                           key=figure_key("key frames", stamp, file_stamp(path), reason, caption)))
    else:
        section.add(Paragraph("No video tracks in the run file (no video, or its analysis failed).", "missing"))
    return section


def runs_section(inputs: CampaignInputs) -> Section:
    """The per-run section: one subsection per run, failed runs included."""
    section = Section("Per run", "per-run")
    if not inputs.runs:
        section.add(Paragraph("No runs found.", "missing"))
    for run in inputs.runs:
        section.add(run_section(inputs, run))
    return section
