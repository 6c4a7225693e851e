"""Faults a lab meets: kill -9 at random points of every stage, an OUT that cannot be written,
unreadable raw files and run folders, symlinked run folders, two processes on one OUT.

Every command runs as a real subprocess on a small campaign (one run with video, one delimited-
text run, or a few delimited-text runs). Kills fall at random points: a seeded draw over each stage's measured duration
(tests/benchmarks/bench_faults.py runs many more trials). Permissions are real: as root, the
child first gives up the capabilities that let root ignore them (tests/faults.py).
"""
from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest
from factory import write_csv_run
from faults import (
    STAGES,
    command,
    kill_trial,
    stage_windows,
    temporaries,
    timed,
    unprivileged,
    write_fault_campaign,
)

from pipeline.cli import main
from pipeline.scheduled.lock import LOCK_NAME, read_holder
from pipeline.store import read_run

#: the seed of the kill points (the benchmark draws others)
SEED = 20261218
#: kills per stage in the default tests
TRIALS = {"ingest": 2, "reduce": 2, "report": 1, "run": 1}


@pytest.fixture(scope="module")
def setting(tmp_path_factory):
    """The campaign, an uninterrupted ``pipeline run`` of it and each stage's duration."""
    root = tmp_path_factory.mktemp("faults")
    campaign = root / "campaign"
    runs = write_fault_campaign(campaign)
    reference = root / "reference"
    done, wall_s = timed(command("run", campaign, reference))
    assert done.returncode == 0, done.stderr
    return campaign, reference, runs, stage_windows(reference, wall_s)


def test_kill_9_at_random_points_of_every_stage_then_rerun(setting, tmp_path):
    campaign, reference, runs, windows = setting
    rng = np.random.default_rng(SEED)
    trials = []
    for stage in STAGES:
        for i in range(TRIALS[stage]):
            delay = float(rng.uniform(0.0, windows[stage]))
            trials.append(kill_trial(stage, campaign, reference, tmp_path / f"{stage}-{i}", delay))
    failed = [f"{t['stage']} killed after {t['delay_s']:.2f} s: {t['problems']}" for t in trials if t["problems"]]
    assert not failed, "\n".join(failed)
    assert sum(t["killed"] for t in trials) >= len(trials) - 2, trials  # the draws do land inside


def _can_bind_permissions(tmp_path) -> bool:
    probe = tmp_path / "probe"
    probe.write_text("x")
    probe.chmod(0)
    try:
        return subprocess.run(unprivileged(["--can-read", str(probe)])).returncode == 13
    finally:
        probe.chmod(0o644)


@pytest.fixture
def bound(tmp_path):
    if not _can_bind_permissions(tmp_path):
        pytest.skip("file permissions cannot be made to bind this process (root that cannot drop "
                    "CAP_DAC_OVERRIDE); the file-where-a-folder-is-expected tests cover OUT")


def _text_campaign(path, n: int = 3):
    for i in range(n):
        run_dir = write_csv_run(path, f"R{i}", seed=i + 1)
        (run_dir / "run.toml").write_text((run_dir / "run.toml").read_text()
                                          + "\n[reduce]\nvelocity_m_s = 2.5\ndepth_m = 0.05\n")
    return path


def test_read_only_out_is_one_usage_error_and_nothing_changes(tmp_path, bound):
    campaign, empty, full = _text_campaign(tmp_path / "c"), tmp_path / "empty", tmp_path / "full"
    empty.mkdir()
    assert main(["ingest", str(campaign), "--out", str(full)]) == 0 and main(["reduce", str(full)]) == 0
    before = {p: p.stat().st_mtime_ns for p in full.rglob("*")}
    try:
        empty.chmod(0o555)
        full.chmod(0o555)
        for argv, folder in ((["ingest", str(campaign), "--out", str(empty)], empty),
                             (["run", str(campaign), "--out", str(empty)], empty),
                             (["reduce", str(full), "--force"], full),
                             (["report", str(full)], full)):
            done = subprocess.run(unprivileged(argv), capture_output=True, text=True, timeout=300)
            assert done.returncode == 2, (argv, done.stderr)
            assert done.stderr.count("\n") == 1 and "Traceback" not in done.stderr, done.stderr
            assert f"cannot write the output folder {folder}" in done.stderr and "Permission denied" in done.stderr
    finally:
        empty.chmod(0o755)
        full.chmod(0o755)
    assert os.listdir(empty) == []
    assert {p: p.stat().st_mtime_ns for p in full.rglob("*")} == before


def test_unreadable_raw_file_and_run_folder_fail_their_runs_alone(tmp_path, bound):
    campaign = tmp_path / "c"
    for run_id in ("R0", "R1", "R2"):
        write_csv_run(campaign, run_id)
    (campaign / "R1" / "daq.csv").chmod(0)
    (campaign / "R2").chmod(0)
    try:
        done = subprocess.run(unprivileged(["ingest", str(campaign), "--out", str(tmp_path / "out")]),
                              capture_output=True, text=True, timeout=120)
    finally:
        (campaign / "R1" / "daq.csv").chmod(0o644)
        (campaign / "R2").chmod(0o755)
    assert done.returncode == 1, done.stderr
    assert "ingest: 1 done, 0 unchanged (skipped), 2 failed" in done.stdout
    failed = {line.split(":")[0].split()[-1]: line for line in done.stderr.splitlines() if "FAILED" in line}
    assert set(failed) == {"R1", "R2"}, done.stderr
    assert "R1/daq.csv" in failed["R1"] and "Permission denied" in failed["R1"]
    assert "R2" in failed["R2"].split(":", 1)[1] and "Permission denied" in failed["R2"]
    assert "internal error" not in done.stderr and "Traceback" not in done.stderr
    assert sorted(p.name for p in (tmp_path / "out" / "runs").glob("*.h5")) == ["R0.h5"]


def test_symlinked_run_folder_is_ingested_as_the_folder_it_points_to(tmp_path):
    shared, campaign = tmp_path / "share", tmp_path / "c"
    write_csv_run(shared, "R1", seed=4)
    write_csv_run(campaign, "R0")
    (campaign / "R1").symlink_to(shared / "R1", target_is_directory=True)
    done = subprocess.run(command("ingest", campaign, tmp_path / "out"), capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    shutil.copytree(shared / "R1", tmp_path / "copy" / "R1")
    assert subprocess.run(command("ingest", tmp_path / "copy", tmp_path / "out-copy"), capture_output=True).returncode == 0
    linked, copied = read_run(tmp_path / "out" / "runs" / "R1.h5"), read_run(tmp_path / "out-copy" / "runs" / "R1.h5")
    assert linked.channels.keys() == copied.channels.keys()
    for name in linked.channels:
        assert np.array_equal(linked.channels[name].values, copied.channels[name].values)
    assert linked.attrs["input_fingerprint"] == copied.attrs["input_fingerprint"]


def test_two_processes_on_one_out(tmp_path):
    """A second `pipeline run` exits 3 naming the process that holds OUT, or waits for it and
    takes the lock when it is released; two concurrent ingests of one OUT both succeed and
    leave complete files and no temporaries."""
    campaign, out = _text_campaign(tmp_path / "c"), tmp_path / "out"
    holder = subprocess.Popen([sys.executable, "-c", (
        "import sys; from pipeline.scheduled.lock import RunLock; "
        f"lock = RunLock({str(out)!r}, invocation='other').acquire(); print('held', flush=True); "
        "sys.stdin.readline(); lock.release()")], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert holder.stdout.readline().strip() == "held"
    busy = subprocess.run(command("run", campaign, out), capture_output=True, text=True, timeout=300)
    assert busy.returncode == 3, busy.stderr
    assert f"pid {holder.pid}" in busy.stderr and "invocation other" in busy.stderr
    waiting = subprocess.Popen(command("run", campaign, out, "--wait", "300"), stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True)
    assert _until(lambda: "\tlock\t-\twaiting\t" in _log(out)), "the second run did not wait"
    assert waiting.poll() is None and not (out / "runs").exists()  # nothing done while waiting
    holder.communicate("release\n", timeout=60)
    assert _until(lambda: getattr(read_holder(out / LOCK_NAME), "pid", None) == waiting.pid), "lock not taken"
    # it holds OUT now; it runs the three small runs to the end (a Ctrl-C here could land after
    # its work, while the interpreter exits, and be lost: a race, not what this test is about)
    try:
        _, err = waiting.communicate(timeout=300)
    except subprocess.TimeoutExpired:  # it did not end: do not leave it running
        waiting.kill()
        waiting.wait()
        raise
    assert waiting.returncode == 0, err
    assert sorted(p.name for p in (out / "runs").glob("*.h5")) == ["R0.h5", "R1.h5", "R2.h5"]
    assert read_holder(out / LOCK_NAME) is None  # released on the way out

    both = [subprocess.Popen(command("ingest", campaign, out, "--force"), stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True) for _ in range(2)]
    for proc in both:
        _, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
    assert sorted(p.name for p in (out / "runs").glob("*.h5")) == ["R0.h5", "R1.h5", "R2.h5"]
    for path in (out / "runs").glob("*.h5"):
        assert read_run(path).channels["P1"].values.size == 2000
    assert temporaries(out) == []


def _until(condition, timeout: float = 300.0) -> bool:
    deadline = time.monotonic() + timeout
    while not condition():
        if time.monotonic() > deadline:
            return False
        time.sleep(0.05)
    return True


def _log(out) -> str:
    return "".join(p.read_text() for p in sorted((out / "logs").glob("*.log"))) if (out / "logs").is_dir() else ""
