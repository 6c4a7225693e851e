"""`pipeline ingest` end to end: every format, isolation of bad runs, incremental skips, kills."""
import os
import subprocess
import sys

import h5py
import numpy as np
import pytest
from factory import (
    P1_STEP_PA,
    TRIGGER_LOG_TIME_S,
    kill_when,
    snapshot,
    write_csv_run,
    write_lvm_run,
    write_tdms_run,
)

from pipeline.cli import main
from pipeline.store import read_run


@pytest.fixture
def campaign(tmp_path):
    root = tmp_path / "campaign"
    write_csv_run(root, "R-csv")
    write_lvm_run(root, "R-lvm", seed=2)
    write_tdms_run(root, "R-tdms", seed=3)
    return root


def _ingest(campaign, out, *extra):
    return main(["ingest", str(campaign), "--out", str(out), *extra])


@pytest.mark.parametrize("run_id", ["R-csv", "R-lvm", "R-tdms"])
def test_every_format_ingests_to_calibrated_aligned_channels(campaign, tmp_path, run_id):
    out = tmp_path / "out"
    assert _ingest(campaign, out) == 0
    run = read_run(out / "runs" / f"{run_id}.h5")
    p1, trig = run.channels["P1"], run.channels["TRIG"]
    # t = 0 at the trigger step; the pressure step of 1500 Pa starts at t = 0.2 s
    assert p1.t0_s == pytest.approx(-TRIGGER_LOG_TIME_S, abs=0.5e-3 + 1e-9)  # half a sample
    assert np.allclose(p1.values[p1.t < 0.19], 0.0, atol=1e-6)
    assert np.allclose(p1.values[p1.t > 0.21], P1_STEP_PA, atol=1e-6)
    assert trig.values[trig.t > 0.01].mean() == pytest.approx(5.0, abs=0.01)
    source = run.sources["daq"]
    assert len(source.sha256) == 64 and source.reader and source.file.startswith("daq.")
    assert run.attrs["input_fingerprint"] and 'run_id = "' in run.manifest_text


def test_raw_files_are_never_written(campaign, tmp_path):
    before = snapshot(campaign)
    assert _ingest(campaign, tmp_path / "out") == 0
    assert _ingest(campaign, tmp_path / "out", "--force") == 0
    assert snapshot(campaign) == before


def test_second_ingest_skips_unchanged_runs_and_redoes_changed_ones(campaign, tmp_path, capsys):
    out = tmp_path / "out"
    assert _ingest(campaign, out) == 0
    mtimes = {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5")}
    capsys.readouterr()
    assert _ingest(campaign, out) == 0
    assert "0 done, 3 unchanged" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in (out / "runs").glob("*.h5")} == mtimes
    # a changed manifest and a changed raw file (same size, new mtime) are redone
    toml = campaign / "R-csv" / "run.toml"
    toml.write_text(toml.read_text().replace('notes = "factory run"', 'notes = "edited"'))
    log = campaign / "R-lvm" / "daq.lvm"
    log.write_text(log.read_text().replace("\t5.0", "\t5.1", 1))
    assert _ingest(campaign, out) == 0
    report = capsys.readouterr().out
    assert "2 done, 1 unchanged" in report
    assert read_run(out / "runs" / "R-csv.h5").manifest["notes"] == "edited"


def _corrupt_tdms(run_dir):
    data = (run_dir / "daq.tdms").read_bytes()
    (run_dir / "daq.tdms").write_bytes(data[: len(data) - 700])


def _lvm_missing_column(run_dir):
    path = run_dir / "daq.lvm"
    lines = path.read_text().split("\n")
    lines[-40] = lines[-40].rsplit("\t", 1)[0]  # a data row that lost its last field
    path.write_text("\n".join(lines))


def _csv_non_numeric(run_dir):
    path = run_dir / "daq.csv"
    lines = path.read_text().split("\n")
    lines[100] = lines[100].rsplit(",", 1)[0] + ",n/a"
    path.write_text("\n".join(lines))


def _csv_time_backwards(run_dir):
    path = run_dir / "daq.csv"
    lines = path.read_text().split("\n")
    lines[300], lines[301] = lines[301], lines[300]
    path.write_text("\n".join(lines))


def _edit_toml(old, new):
    def edit(run_dir):
        path = run_dir / "run.toml"
        assert old in path.read_text()
        path.write_text(path.read_text().replace(old, new, 1))

    return edit


BAD_INPUTS = {
    # name: (which factory run, how to break it, expected file in message, expected field)
    "truncated TDMS": ("tdms", _corrupt_tdms, "BAD/daq.tdms", "truncated"),
    "LVM missing column": ("lvm", _lvm_missing_column, "daq.lvm", "row"),
    "CSV non-numeric cell": ("csv", _csv_non_numeric, "daq.csv", "P1"),
    "channel absent from log": ("csv", _edit_toml('channel = "P1"', 'channel = "P7"'), "BAD/run.toml", "sensors[1].channel"),
    "unknown sensor kind": ("csv", _edit_toml('kind = "barrier_pressure"', 'kind = "barrier_load"'), "BAD/run.toml", "sensors[1].kind"),
    "unit not allowed": ("csv", _edit_toml('unit = "Pa"', 'unit = "bar"'), "BAD/run.toml", "sensors[1].unit"),
    "negative sampling interval": ("csv", _csv_time_backwards, "daq.csv", "time_column"),
    "negative sample rate": ("csv", _edit_toml('time_column = "time"', "sample_rate_hz = -1.0"), "BAD/run.toml", "logs[0].sample_rate_hz"),
    "manifest path with ..": ("csv", _edit_toml('file = "daq.csv"', 'file = "../R-csv/daq.csv"'), "BAD/run.toml", "logs[0].file"),
    "run folder without run.toml": ("csv", lambda d: (d / "run.toml").unlink(), "BAD/run.toml", ""),
}


@pytest.mark.parametrize("case", list(BAD_INPUTS))
def test_bad_input_fails_that_run_only_and_keeps_earlier_output(campaign, tmp_path, capsys, case):
    kind, breaker, where, field = BAD_INPUTS[case]
    writer = {"csv": write_csv_run, "lvm": write_lvm_run, "tdms": write_tdms_run}[kind]
    bad = writer(campaign, "BAD", seed=9)
    out = tmp_path / "out"
    assert _ingest(campaign, out) == 0
    earlier = {p.name: p.read_bytes() for p in (out / "runs").glob("*.h5")}
    breaker(bad)
    raw_before = snapshot(campaign)
    capsys.readouterr()

    assert _ingest(campaign, out) == 1
    err = capsys.readouterr().err
    failed = [line for line in err.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and "FAILED BAD:" in failed[0], err
    assert where in failed[0] and field in failed[0], failed[0]
    # nothing earlier in OUT is damaged, the raw files are untouched, the others still ingest
    assert {p.name: p.read_bytes() for p in (out / "runs").glob("*.h5")} == earlier
    assert snapshot(campaign) == raw_before
    assert _ingest(campaign, out, "--runs", "R-csv", "R-lvm", "R-tdms", "--force") == 0


def test_truncated_tdms_allowed_keeps_complete_part_flagged(campaign, tmp_path):
    _corrupt_tdms(campaign / "R-tdms")
    _edit_toml('file = "daq.tdms"', 'file = "daq.tdms"\nallow_truncated = true')(campaign / "R-tdms")
    assert _ingest(campaign, tmp_path / "out") == 0
    run = read_run(tmp_path / "out" / "runs" / "R-tdms.h5")
    assert "truncated" in run.flags
    assert 0 < len(run.channels["P1"].values) < 2000


def test_usage_errors_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        main(["ingest", str(tmp_path / "nope"), "--out", str(tmp_path / "o")])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        main(["ingest"])
    assert info.value.code == 2
    assert main([]) == 2


def test_unknown_run_requested_fails(campaign, tmp_path, capsys):
    assert _ingest(campaign, tmp_path / "out", "--runs", "R-csv", "R-nope") == 1
    assert "R-nope" in capsys.readouterr().err


def _valid_h5_files(runs_dir):
    """Every visible .h5 must open and be complete; returns their names."""
    names = []
    for path in runs_dir.glob("*.h5"):
        with h5py.File(path, "r") as h5:
            assert h5.attrs["input_fingerprint"]
            for group in h5["channels"].values():
                assert group["values"].shape[0] > 0
        names.append(path.name)
    return sorted(names)


def test_kill_during_ingest_leaves_no_half_written_file(tmp_path):
    campaign = tmp_path / "campaign"
    for i in range(6):
        write_csv_run(campaign, f"K{i}", n=60000, seed=i)
    out, runs = tmp_path / "out", tmp_path / "out" / "runs"
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    cmd = [sys.executable, "-m", "pipeline.cli", "ingest", str(campaign), "--out", str(out)]

    def temporary_exists():
        return runs.is_dir() and any(name.startswith(".") for name in os.listdir(runs))

    def some_runs_written():
        return runs.is_dir() and sum(name.endswith(".h5") for name in os.listdir(runs)) >= 2

    # killed while a run file is being written, then between runs, then mid-rewrite (--force)
    # (_valid_h5_files fails on any visible .h5 that is not complete)
    assert kill_when(cmd, temporary_exists), "ingest finished before a write could be interrupted"
    assert len(_valid_h5_files(runs)) < 6
    assert kill_when(cmd, some_runs_written)
    written = _valid_h5_files(runs)
    assert 2 <= len(written) < 6
    assert kill_when(cmd + ["--force"], temporary_exists)
    assert set(_valid_h5_files(runs)) >= set(written)  # a rewrite never loses the earlier file

    assert subprocess.run(cmd, env=env, capture_output=True).returncode == 0
    assert _valid_h5_files(runs) == [f"K{i}.h5" for i in range(6)]
    assert not [name for name in os.listdir(runs) if name.startswith(".")]


def test_a_defect_in_one_run_fails_it_alone_with_its_traceback_kept(campaign, tmp_path, capsys, monkeypatch):
    """A defect (here injected into calibration for one run) is that run's failure: the others
    are ingested, the summary is printed, the traceback is kept beside OUT, exit 1."""
    from pipeline.ingest import campaign as ingest_module

    real = ingest_module.calibrate_logs

    def defective(sensors, logs, display_path, *args):
        if display_path.startswith("R-lvm"):
            return {}["no such key"]  # a KeyError deep in the stage, as a real defect would be
        return real(sensors, logs, display_path, *args)

    monkeypatch.setattr(ingest_module, "calibrate_logs", defective)
    out = tmp_path / "out"
    assert _ingest(campaign, out) == 1
    captured = capsys.readouterr()
    assert "ingest: 2 done, 0 unchanged (skipped), 1 failed" in captured.out
    failed = [line for line in captured.err.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and "FAILED R-lvm: internal error: KeyError: 'no such key'" in failed[0]
    assert "Traceback" not in captured.err
    trace = out / "logs" / "R-lvm-ingest-traceback.txt"
    assert str(trace) in failed[0]
    text = trace.read_text()
    assert "Traceback (most recent call last)" in text and "in defective" in text
    day_log = "".join(p.read_text() for p in (out / "logs").glob("pipeline-run-*.log"))
    assert "\tingest\tR-lvm\ttraceback\t" in day_log and "in defective" in day_log
    assert sorted(p.name for p in (out / "runs").glob("*.h5")) == ["R-csv.h5", "R-tdms.h5"]


def test_a_defect_in_the_video_analysis_loses_the_video_only(tmp_path, capsys, monkeypatch):
    from pipeline.synthetic.campaign import campaign_run_ids, write_example_campaign
    from pipeline.video import analysis

    run_id = campaign_run_ids()[0]
    write_example_campaign(tmp_path / "c", runs=[run_id])
    monkeypatch.setattr(analysis, "analyse_run_video", lambda manifest, channels: 1 / 0)
    assert _ingest(tmp_path / "c", tmp_path / "out") == 1
    err = capsys.readouterr().err
    assert f"PARTLY DONE {run_id}:" in err and "video not analysed: internal error: ZeroDivisionError" in err
    run = read_run(tmp_path / "out" / "runs" / f"{run_id}.h5")
    assert "video_failed" in run.flags and run.channels  # the sensor records are kept
    assert (tmp_path / "out" / "logs" / f"{run_id}-video-traceback.txt").is_file()


def test_an_os_error_of_one_run_is_a_clear_message_naming_the_path(campaign, tmp_path, capsys):
    """A name the file system refuses (ENAMETOOLONG) fails that run alone, without a traceback."""
    long_name = "d" * 300 + ".csv"
    _edit_toml('file = "daq.csv"', f'file = "{long_name}"')(campaign / "R-csv")
    assert _ingest(campaign, tmp_path / "out") == 1
    captured = capsys.readouterr()
    assert "2 done, 0 unchanged (skipped), 1 failed" in captured.out
    failed = [line for line in captured.err.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and failed[0].startswith("  FAILED R-csv:") and "d" * 40 in failed[0]
    assert "internal error" not in failed[0] and "Traceback" not in captured.err


@pytest.mark.parametrize("where", ["run folder", "empty folder", "only hidden folders"])
def test_a_folder_that_is_no_campaign_is_a_usage_error(tmp_path, capsys, where):
    root = tmp_path / "c"
    if where == "run folder":
        write_csv_run(tmp_path, "c")
        expected = "is a run folder (it has run.toml at its top)"
    else:
        root.mkdir()
        if where == "only hidden folders":
            (root / ".git").mkdir()
            (root / "_notes").mkdir()
        expected = "holds no run folders"
    assert _ingest(root, tmp_path / "out") == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("pipeline ingest: ") and expected in err, err
    assert not (tmp_path / "out").exists()  # nothing written for a usage error


@pytest.mark.parametrize("blocker", ["OUT", "OUT/runs"])
def test_an_out_that_cannot_be_written_is_a_usage_error(campaign, tmp_path, capsys, blocker):
    """A file where OUT or OUT/runs should be (this works as root too, unlike a chmod)."""
    out = tmp_path / "out"
    blocked = tmp_path / blocker.replace("OUT", "out")
    blocked.parent.mkdir(parents=True, exist_ok=True)
    blocked.write_text("not a folder")
    assert _ingest(campaign, out) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"output folder {blocked} is a file, not a folder" in err, err
    assert "Traceback" not in err


def test_a_full_disk_fails_the_run_being_written_naming_its_file(campaign, tmp_path, capsys):
    """The run file's temporary is made a link to /dev/full, so its writes fail with ENOSPC as on
    a full disk (the temporary's name has this process's pid: ingest runs in this process)."""
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    runs = tmp_path / "out" / "runs"
    runs.mkdir(parents=True)
    (runs / f".R-lvm.h5.tmp-{os.getpid()}").symlink_to("/dev/full")
    assert _ingest(campaign, tmp_path / "out") == 1
    captured = capsys.readouterr()
    assert "2 done, 0 unchanged (skipped), 1 failed" in captured.out
    failed = [line for line in captured.err.splitlines() if "FAILED" in line]
    assert len(failed) == 1 and failed[0].startswith(f"  FAILED R-lvm: {runs / 'R-lvm.h5'}: cannot write the run file")
    assert "internal error" not in failed[0] and "Traceback" not in captured.err
    assert sorted(p.name for p in runs.iterdir()) == ["R-csv.h5", "R-tdms.h5"]  # and no temporary
