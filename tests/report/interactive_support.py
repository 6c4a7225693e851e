"""A hand-made report document for the interactive page's tests: a results table with links and
filters, collapsed run sections with user text that looks like markup, and trace views."""
from __future__ import annotations

import io
from pathlib import Path

import numpy as np
import pandas as pd

from pipeline.report.document import Document, Figure, Paragraph, Section, Table, anchor_for
from pipeline.report.interactive import shared_x

HOSTILE = "</script><b>bold</b><!-- x"
RUNS = ["R01", "R02", "R03", "R04", "R05"]
COLUMNS = ["run", "barrier", "θ (deg)", "v (m/s)", "flags"]
#: v (m/s) per run: R04 has none ("—", sorted last either way).
SPEEDS = {"R01": "2.499 ± 0.014", "R02": "10.2 ± 0.11", "R03": "-0.5 ± 0.02", "R04": "—", "R05": "1.25e-05"}
FLAGS = {"R01": "no_video, clock_unsynced", "R02": "—", "R03": "clock_unsynced", "R04": "sensor_saturated",
         "R05": "—"}
BARRIERS = {"R01": "slit", "R02": "check", "R03": "slit", "R04": "slit", "R05": "check"}
ANGLES = {"R01": "20", "R02": "25", "R03": "20", "R04": "25", "R05": "20"}


def png_bytes() -> bytes:
    """A small real PNG (the static figure beside the zoomable view)."""
    from PIL import Image

    buffer = io.BytesIO()
    Image.new("RGB", (40, 20), (200, 220, 240)).save(buffer, format="PNG")
    return buffer.getvalue()


def trace_data(seed: int, name: str = "P1") -> dict:
    """Two panels on one time axis: a noisy pulse (raw and smooth) and its integral, with a
    marker at the peak and a vertical line at the arrival; 4 kHz for 2 s."""
    rng = np.random.default_rng(seed)
    t = np.round(np.arange(8000) / 4000.0 - 0.5, 5)
    pulse = 20 * np.exp(-((t - 0.6) / 0.02) ** 2)
    raw = pulse + rng.normal(0, 0.5, t.size)
    raw[100] = np.nan  # a gap: drawn as a break, stored as null
    peak = int(np.argmax(pulse))
    lines = [{"name": f"{name} raw {HOSTILE}", "colour": "#0072B2", "width": 0.6, "x": t.tolist(),
              "y": [None if not np.isfinite(v) else round(float(v), 3) for v in raw]},
             {"name": f"{name} filtered", "colour": "#0072B2", "width": 1.6, "x": t.tolist(),
              "y": np.round(pulse, 4).tolist()}]
    force = np.cumsum(pulse) / 4000.0
    return {"panels": [
        shared_x({"id": "pressure", "title": "barrier sensors", "x_label": "time after trigger t (s)",
                  "y_label": "barrier pressure p (kPa)", "lines": lines,
                  "markers": [{"name": "P_peak 20 kPa", "x": float(t[peak]), "y": 20.0}],
                  "vlines": [{"name": "arrival 0.55 s", "x": 0.55}]}),
        {"id": "force", "title": "force per unit width", "x_label": "time after trigger t (s)",
         "y_label": "force per unit width F' (N/m)",
         "lines": [{"name": "F'(t)", "colour": "#D55E00", "width": 1.2, "x": t.tolist(),
                    "y": np.round(force, 5).tolist()}], "markers": [], "vlines": []},
    ]}


def campaign_results_table(tmp: Path, n: int = 12) -> Table:
    """The report's own results table (all its columns, "value ± u" cells) of ``n`` synthetic
    runs: as wide as the real one."""
    from report.support import write_results

    from pipeline.report.formatting import results_rows
    from pipeline.report.html import LIST_SEPARATOR

    ids = [f"I{20 + 5 * (i % 2)}-C0{4 + 2 * (i % 2)}-b{i:02d}" for i in range(n)]
    path = write_results(tmp, ids, failed=(ids[1],))
    table = pd.read_csv(path, keep_default_na=False)
    table["flags"] = [LIST_SEPARATOR.join(f) for f in (["reduce_failed", "no_video"], [], ["clock_unsynced"])
                      * n][:n] if n else []
    header, rows = results_rows(table)
    filters = tuple(i for i, c in enumerate(header) if c in ("barrier", "θ (deg)", "Cs (–)", "flags"))
    return Table(header, rows, caption="all columns", text_columns={i for i, c in enumerate(header)
                                                                     if c in ("run", "barrier", "flags")},
                 row_links=[""] * len(rows), filter_columns=filters, wide=True)


def sample_document(trace_runs: int = 2, wide: Table | None = None) -> Document:
    """Summary (results table, a plain table, ``wide`` when given), per-run sections (the first
    ``trace_runs`` with a zoomable view) and an R05 section whose run failed."""
    png = png_bytes()
    rows = [[r, BARRIERS[r], ANGLES[r], SPEEDS[r], FLAGS[r]] for r in RUNS]
    results = Table(COLUMNS, rows, caption="results", text_columns={0, 1, 4},
                    row_kinds=["failure" if r == "R05" else "" for r in RUNS],
                    row_links=[anchor_for("run", r) for r in RUNS], filter_columns=(1, 2, 4), wide=True)
    summary = Section("Campaign summary", "campaign-summary")
    summary.add(Section("Results", "results", [results]))
    summary.add(Section("Other", "other", [Table(["name", "n"], [["b", "10"], ["a", "9"], ["c", "—"]])]))
    if wide is not None:
        summary.add(Section("All columns", "all-columns", [wide]))
    per_run = Section("Per run", "per-run")
    for i, run in enumerate(RUNS):
        section = per_run.add(Section(f"Run {run}", anchor_for("run", run)))
        if run == "R05":
            section.add(Paragraph("FAILED: not ingested", "failure"))
            continue
        section.add(Paragraph(f"Notes: {HOSTILE}", "note"))
        figure = Figure(lambda: None, caption=f"Run {run}: sensors {HOSTILE}", alt=f"sensors of {run}", png=png)
        if i < trace_runs:
            figure.trace_data = trace_data(i)
        section.add(figure)
    return Document("Test report", "hand-made", [summary, per_run], footer="end")
