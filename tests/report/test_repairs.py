"""A run's repairs in its report section: each repair flag says what was done, to which
sensor and to how many samples (from the ingest's channel metadata and the reduction's details)."""
from __future__ import annotations

from factory import write_csv_run

from pipeline.cli import main
from pipeline.report.document import BulletList
from pipeline.report.inputs import load_inputs
from pipeline.report.per_run import run_section


def test_gaps_and_spikes_are_listed_with_their_sensor_and_count(tmp_path):
    campaign, out = tmp_path / "campaign", tmp_path / "out"
    run_dir = write_csv_run(campaign, "R1", n=4000)
    log = run_dir / "daq.csv"
    lines = log.read_text().splitlines()
    for row in (3000, 3001):  # two empty P1 cells after the trigger: a gap ingest fills
        lines[row] = lines[row].rsplit(",", 1)[0] + ","
    t, trig, p1 = lines[3500].split(",")
    lines[3500] = f"{t},{trig},{float(p1) * 40:.9f}"  # one isolated spike the reduction replaces
    log.write_text("\n".join(lines) + "\n")
    assert main(["ingest", str(campaign), "--out", str(out)]) == 0
    assert main(["reduce", str(out)]) == 0
    inputs = load_inputs(out, campaign)
    run = next(r for r in inputs.runs if r.run_id == "R1")
    items = [item for block in run_section(inputs, run).blocks if isinstance(block, BulletList) for item in block.items]
    assert "flag: gaps_interpolated: non-finite samples filled linearly (P1 2 samples)" in items, items
    assert "flag: spikes_removed: isolated spikes replaced before the peaks were taken (P1 1 samples)" in items, items
