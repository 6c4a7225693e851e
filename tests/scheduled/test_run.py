"""``pipeline run`` in process: incremental, says when there is nothing to do, exit codes."""
from __future__ import annotations

import os
import socket

import pytest
from scheduled.support import RUNS, check_outputs, log_text

from pipeline import cli
from pipeline.cli import run as cli_run
from pipeline.scheduled import LockHeld, RunLock, Stage, run_campaign
from pipeline.scheduled.state import report_fingerprint, report_is_current
from pipeline.stages import RunOutcome, run_files


def _mtimes(out):
    return {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file() and "logs" not in p.parts
            and p.name != "pipeline-run.lock"}


def test_cold_then_warm_run(example_campaign, tmp_path, capsys):
    out = tmp_path / "out"
    assert cli.main(["run", str(example_campaign), "--out", str(out)]) == 0
    assert check_outputs(out) == sorted(RUNS)
    assert (out / "report" / "index.html").is_file()
    cold = capsys.readouterr().out
    assert f"{len(RUNS)} runs redone" in cold and "report built" in cold
    assert "model: fitted (alpha_u = " in cold and (out / "comparison.csv").is_file()  # the report's input
    before = _mtimes(out)

    assert cli.main(["run", str(example_campaign), "--out", str(out)]) == 0
    warm = capsys.readouterr().out
    assert f"nothing to do: inputs unchanged, {len(RUNS)} runs up to date; report unchanged; exit 0" in warm
    assert _mtimes(out) == before  # no file rewritten
    log = log_text(out).splitlines()
    assert sum("\trun\t-\tstart\t" in line for line in log) == 2
    assert sum("\trun\t-\tsummary\t" in line for line in log) == 2
    assert sum("\tingest\t" in line and "\tskipped\t" in line for line in log) == len(RUNS)
    assert (out / "pipeline-run.lock").read_text() == ""


def test_changed_run_is_redone_alone_and_report_goes_stale(campaign_copy, tmp_path):
    out = tmp_path / "out"
    first = run_campaign(campaign_copy, out, report=False)
    assert first.exit_code == 0 and first.wrote
    manifest = campaign_copy / RUNS[1] / "run.toml"
    manifest.write_text(manifest.read_text().replace('notes = "', 'notes = "edited; '))
    fingerprint = report_fingerprint(out, {})
    again = run_campaign(campaign_copy, out, report=False)
    ingest, reduce, model = again.stages
    assert model.name == "model" and model.status in ("fitted", "unchanged")
    assert {o.run_id: o.status for o in ingest.outcomes}[RUNS[1]] == "done"
    assert sum(o.status == "done" for o in ingest.outcomes) == 1
    assert sum(o.status == "done" for o in reduce.outcomes) == 1
    assert report_fingerprint(out, {}) != fingerprint and not report_is_current(out, fingerprint)


def test_failed_runs_give_exit_1_and_are_listed(campaign_copy, tmp_path, capsys):
    (campaign_copy / RUNS[0] / "run.toml").write_text("schema = 'flume-run/1'\nrun_id = [broken\n")
    out = tmp_path / "out"
    result = run_campaign(campaign_copy, out, report=False)
    assert result.exit_code == 1
    assert [o.run_id for _, o in result.failed] == [RUNS[0]]
    assert f"1 run failed: {RUNS[0]}" in result.text()
    assert sorted(p.stem for p in run_files(out)) == sorted(RUNS[1:])  # the others are done
    assert f"\tingest\t{RUNS[0]}\tfailed\t" in log_text(out)


def test_added_stage_hook_is_run_and_logged(example_campaign, tmp_path):
    seen = []

    def dem_like(out_dir, *, only, force, report):
        outcomes = []
        for path in run_files(out_dir):
            outcome = RunOutcome(path.stem, "failed" if path.stem == RUNS[-1] else "done", "replicate")
            report(outcome)
            outcomes.append(outcome)
        seen.append((only, force))
        return outcomes

    out = tmp_path / "out"
    result = run_campaign(example_campaign, out, stages=[Stage("dem", dem_like)], report=False)
    assert [s.name for s in result.stages] == ["ingest", "reduce", "dem", "model"]  # the fit sees the DEM
    assert seen == [(None, False)] and result.exit_code == 1
    assert [(stage, o.run_id) for stage, o in result.failed] == [("dem", RUNS[-1])]
    assert f"\tdem\t{RUNS[-1]}\tfailed\t" in log_text(out)


def test_locked_out_exits_3_naming_the_holder(example_campaign, tmp_path, capsys):
    out = tmp_path / "out"
    with RunLock(out, invocation="holder-inv"):
        assert cli.main(["run", str(example_campaign), "--out", str(out)]) == cli_run.EXIT_LOCKED
        with pytest.raises(LockHeld):
            run_campaign(example_campaign, out, wait_s=0.3)
    err = capsys.readouterr().err
    assert f"pid {os.getpid()} on host {socket.gethostname()} since" in err and "holder-inv" in err
    assert "--wait" in err
    log = log_text(out)
    assert log.count("\tlock\t-\tbusy\t") == 2 and "\tlock\t-\twaiting\t" in log
    assert not (out / "runs").exists()  # nothing done while locked


def test_usage_errors_exit_2(tmp_path):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", str(tmp_path / "absent"), "--out", str(tmp_path / "out")])
    assert info.value.code == 2
    with pytest.raises(SystemExit) as info:
        cli.main(["run", str(tmp_path), "--out", str(tmp_path / "out"), "--wait", "-1"])
    assert info.value.code == 2


def test_a_defect_in_reduce_fails_that_run_alone(example_campaign, tmp_path, monkeypatch):
    from pipeline.reduce import stage as reduce_stage

    real = reduce_stage.reduce_run

    def defective(run, file):
        if run.run_id == RUNS[0]:
            raise RuntimeError("a defect")
        return real(run, file=file)

    monkeypatch.setattr(reduce_stage, "reduce_run", defective)
    out = tmp_path / "out"
    result = run_campaign(example_campaign, out, report=False)
    reduce = result.stages[1]
    assert {o.run_id: o.status for o in reduce.outcomes} == {RUNS[0]: "failed", RUNS[1]: "done"}
    message = next(o.message for o in reduce.outcomes if o.failed)
    assert message.startswith("internal error: RuntimeError: a defect (traceback in ")
    assert "in defective" in (out / "logs" / f"{RUNS[0]}-reduce-traceback.txt").read_text()
    assert result.exit_code == 1 and f"1 run redone, 0 unchanged; 1 run failed: {RUNS[0]}" in result.text()
    log = log_text(out)
    # the traceback line carries this invocation's id, like the run's other lines
    assert f"\t{result.invocation}\treduce\t{RUNS[0]}\ttraceback\t" in log
    assert f"\t{result.invocation}\treduce\t{RUNS[0]}\tfailed\t" in log


def test_a_stage_that_raises_never_becomes_a_usage_error(example_campaign, tmp_path, capsys, monkeypatch):
    """A ValueError out of a stage (here the DEM hook) fails that stage; the report is still
    built, the summary printed, exit 1 (not 2, which is for usage errors)."""
    def broken(out_dir, *, only, force, report):
        report(RunOutcome(RUNS[0], "done", "replicated"))
        raise ValueError("bad value inside the stage")

    monkeypatch.setattr(cli_run, "dem_stage", lambda args: Stage("dem", broken))
    out = tmp_path / "out"
    assert cli.main(["run", str(example_campaign), "--out", str(out), "--dem"]) == 1
    captured = capsys.readouterr()
    assert "dem stopped: internal error: ValueError: bad value inside the stage" in captured.out
    assert "report: built" in captured.out and "stopped: dem" in captured.out
    assert f"run: {len(RUNS)} runs redone" in captured.out and "; exit 1 [" in captured.out
    assert "Traceback" not in captured.err and (out / "logs" / "dem-traceback.txt").is_file()


def test_a_bad_scheduler_address_is_refused_where_it_is_parsed(example_campaign, tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        cli.main(["run", str(example_campaign), "--out", str(tmp_path / "out"), "--dem",
                  "--scheduler", "host:8786"])
    assert info.value.code == 2 and "tcp://host:8786" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_dem_replicates_that_raise_fail_their_runs_alone(example_campaign, tmp_path):
    """The DEM stage's per-run isolation, with a task runner whose tasks raise (no simulation)."""
    from pipeline.replicate.stage import dem_campaign

    out = tmp_path / "out"
    run_campaign(example_campaign, out, report=False)

    def raising(func, specs, labels, on_done):
        for index, label in enumerate(labels):
            on_done(index, label, ZeroDivisionError(f"in {label}"))

    outcomes = dem_campaign(out, run_task=raising)
    assert sorted(o.run_id for o in outcomes if o.status == "failed") == sorted(RUNS)
    for outcome in outcomes:
        assert outcome.message.startswith("DEM replicate failed: internal error: ZeroDivisionError: in ")
        assert (out / "logs" / f"{outcome.run_id}-dem-traceback.txt").is_file()


@pytest.mark.parametrize("where", ["empty", "run folder"])
def test_no_campaign_is_a_usage_error_before_anything_is_written(tmp_path, capsys, where):
    campaign = tmp_path / "c"
    campaign.mkdir()
    if where == "run folder":
        (campaign / "run.toml").write_text('schema = "flume-run/1"\n')
    assert cli.main(["run", str(campaign), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("pipeline run: ") and err.count("\n") == 1
    assert ("holds no run folders" if where == "empty" else "is a run folder") in err
    assert not (tmp_path / "out").exists()


def test_the_summary_never_says_nothing_to_do_when_runs_failed(tmp_path):
    campaign = tmp_path / "c"
    (campaign / "BAD").mkdir(parents=True)
    (campaign / "BAD" / "run.toml").write_text("schema = 'flume-run/1'\nrun_id = [broken\n")
    first = run_campaign(campaign, tmp_path / "out", report=False)
    again = run_campaign(campaign, tmp_path / "out", report=False)
    for result in (first, again):  # nothing was written, but this is no "nothing to do"
        assert result.text() == "0 runs redone, 0 unchanged; 1 run failed: BAD; exit 1"


def test_without_video_the_fit_is_skipped_not_failed(tmp_path, capsys):
    from pipeline.synthetic.campaign import write_example_campaign

    campaign = tmp_path / "campaign"
    write_example_campaign(campaign, runs=RUNS[:1], video=False)
    result = run_campaign(campaign, tmp_path / "out", report=False)
    model = result.stages[-1]
    assert model.name == "model" and model.status == "skipped" and "shock_depth_ratio" in model.note
    assert result.exit_code == 0 and not (tmp_path / "out" / "comparison.csv").exists()
