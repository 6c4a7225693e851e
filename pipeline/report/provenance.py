"""The provenance section: package version, date, options, input file hashes, manifest text."""
from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from pipeline import __version__
from pipeline.report.document import Paragraph, Preformatted, Section, Table, anchor_for
from pipeline.report.formatting import MISSING, flatten, format_value
from pipeline.report.inputs import CampaignInputs


def option_rows(label: str, options: Any) -> list[list[str]]:
    """One "label key" row per (dotted) option; one row when there are none or they are no mapping."""
    if isinstance(options, dict) and options:
        return [[f"{label} {key}", text] for key, text in flatten(dict(sorted(options.items())))]
    return [[label, format_value(options) if options not in (None, {}) else "none stored"]]


def provenance_section(inputs: CampaignInputs, options: dict[str, Any], built_utc: datetime | None = None) -> Section:
    """Section 4: what the report was built from and how."""
    built_utc = built_utc or datetime.now(UTC)
    section = Section("Provenance", "provenance")
    section.add(Table(["item", "value"], [
        ["report built (UTC)", built_utc.isoformat(timespec="seconds")],
        ["flume-pipeline version", __version__],
        ["output folder", str(inputs.out_dir)],
        ["campaign folder", str(inputs.campaign_dir) if inputs.campaign_dir else "not given"],
        *option_rows("option", options),
    ], text_columns={0, 1}))
    tables = section.add(Section("Campaign tables read", "provenance-tables"))
    if inputs.table_hashes:
        tables.add(Table(["file", "sha256"], [[n, h] for n, h in sorted(inputs.table_hashes.items())],
                         text_columns={0, 1}))
    else:
        tables.add(Paragraph("No campaign tables were found in OUT.", "missing"))
    for run in inputs.runs:
        sub = section.add(Section(f"Run {run.run_id}: inputs", anchor_for("provenance", run.run_id)))
        if run.run is None:
            sub.add(Paragraph(f"No run file: {run.error}", "failure"))
            continue
        attrs = run.run.attrs
        reduced = run.reduced or {}
        sub.add(Table(["item", "value"], [
            ["ingested by version", format_value(attrs.get("package_version"))],
            ["ingested (UTC)", format_value(attrs.get("created_utc"))],
            ["input fingerprint", format_value(attrs.get("input_fingerprint"))],
            ["reduced by version", format_value(reduced.get("package_version")) if run.reduced else "not reduced"],
            ["reduced (UTC)", format_value(reduced.get("reduced_utc"))],
            *(option_rows("reduce option", reduced.get("options")) if run.reduced else [["reduce options", MISSING]]),
        ], text_columns={0, 1}))
        sub.add(Table(["source", "file", "sha256", "size (bytes)", "reader"], [
            [format_value(v) for v in (s.name, s.file, s.sha256, s.size_bytes, s.reader)]
            for s in run.run.sources.values()
        ], text_columns={0, 1, 2, 4}))
        sub.add(Preformatted(run.run.manifest_text or "(no manifest text stored)",
                             title=f"manifest of {run.run_id} as ingested (campaign.toml + run.toml)"))
    return section
