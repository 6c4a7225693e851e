"""The command line: help texts, exit codes, an OUT folder inside the campaign, quiet output
(no third-party notes on the terminal), Ctrl-C."""
import os
import signal
import subprocess
import sys
import time

import pytest
from factory import write_csv_run

from pipeline.cli import main


@pytest.mark.parametrize(("argv", "words"), [
    ([], ["example", "ingest", "video", "reduce", "model", "report", "Exit codes"]),
    (["model", "runup"], ["--froude", "--B", "--alpha-u", "--csv"]),
    (["model", "fit"], ["OUT", "--fit-k"]),
    (["video"], ["RUN_DIR", "--debug-frames"]),
    (["ingest"], ["CAMPAIGN", "--out", "--runs", "--force", "unchanged"]),
    (["example"], ["DIR", "--seed", "--noise-scale", "truth.json"]),
])
def test_help_describes_the_arguments(capsys, argv, words):
    with pytest.raises(SystemExit) as info:
        main([*argv, "--help"])
    assert info.value.code == 0
    text = capsys.readouterr().out
    assert all(word in text for word in words), text


def test_console_script_is_installed():
    result = subprocess.run([sys.executable, "-m", "pipeline.cli", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and result.stdout.startswith("pipeline ")


def test_out_inside_the_campaign_is_not_taken_for_a_run(tmp_path, capsys):
    write_csv_run(tmp_path, "R1")
    assert main(["ingest", str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    assert main(["ingest", str(tmp_path), "--out", str(tmp_path / "out")]) == 0
    assert "0 done, 1 unchanged" in capsys.readouterr().out


def test_example_refuses_a_folder_in_use(tmp_path, capsys):
    (tmp_path / "notes.txt").write_text("mine")
    assert main(["example", str(tmp_path)]) == 2
    assert "not empty" in capsys.readouterr().err
    assert (tmp_path / "notes.txt").read_text() == "mine"


def _sigint_default() -> None:
    """In the child: Ctrl-C as on a terminal (a test run in the background inherits it ignored,
    and a signal mask is inherited across exec too)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _cli(*argv: str, env: dict | None = None) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "pipeline.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, env={**os.environ, **(env or {})},
                            preexec_fn=_sigint_default)


def test_opencv_notes_stay_off_the_terminal(tmp_path):
    """Reading a video grey-level makes OpenCV warn ("BGR conversion turned OFF") per video;
    the CLI keeps its log to errors, unless the user sets OPENCV_LOG_LEVEL."""
    from pipeline.synthetic.campaign import campaign_run_ids, write_example_campaign

    write_example_campaign(tmp_path / "c", runs=campaign_run_ids()[:1])
    quiet = _cli("ingest", str(tmp_path / "c"), "--out", str(tmp_path / "o"))
    _, err = quiet.communicate(timeout=600)
    assert quiet.returncode == 0, err
    assert "[ WARN" not in err and "warning" not in err.lower(), err
    chatty = _cli("ingest", str(tmp_path / "c"), "--out", str(tmp_path / "o"), "--force",
                  env={"OPENCV_LOG_LEVEL": "WARNING"})
    _, err = chatty.communicate(timeout=600)
    assert chatty.returncode == 0 and "[ WARN" in err  # the note exists; only the level hides it


def test_python_warnings_go_to_the_day_log_not_the_terminal(tmp_path, capsys):
    import argparse

    from scipy import optimize

    from pipeline.cli.common import run_handler

    def handler(args):
        optimize.fsolve(lambda x: x * x + 1.0, 1.0)  # no root: scipy warns it makes no progress
        return 0

    out = tmp_path / "out"
    out.mkdir()
    assert run_handler(argparse.Namespace(command="model fit", out=out), handler) == 0
    captured = capsys.readouterr()
    assert "RuntimeWarning" not in captured.err + captured.out
    log = "".join(p.read_text() for p in (out / "logs").glob("*.log"))
    assert "\tmodel fit\t-\twarning\t\tRuntimeWarning: The iteration is not making good progress" in log


def test_a_ctrl_c_dropped_in_a_finalizer_still_ends_the_command(tmp_path, capsys):
    """CPython drops an exception raised in a finalizer or weakref callback ("Exception ignored
    in ..."), so a Ctrl-C that lands in a garbage collection would let the command run to its
    end; it is remembered and raised at the next run boundary instead, without that report."""
    import argparse

    from pipeline.cli.common import run_handler
    from pipeline.errors import isolated

    class Collected:
        def __del__(self):
            signal.raise_signal(signal.SIGINT)  # the handler runs here, inside the finalizer

    after = []

    def handler(args):
        Collected()  # collected at once: the KeyboardInterrupt is raised and dropped in __del__
        after.append("the finalizer returned")
        isolated(lambda: after.append("the next run started"), stage="ingest", run_id="R2", out_dir=None)
        return 0

    out = tmp_path / "out"
    out.mkdir()
    # Ctrl-C as on a terminal (a test run started in the background inherits it ignored)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        code = run_handler(argparse.Namespace(command="ingest", out=out), handler)
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler  # put back
    finally:
        signal.signal(signal.SIGINT, previous)
    assert code == 130
    assert after == ["the finalizer returned"]
    err = capsys.readouterr().err
    assert err == "pipeline ingest: interrupted; outputs are intact; rerun to continue\n", err
    assert run_handler(argparse.Namespace(command="ingest", out=out), lambda args: 0) == 0  # forgotten


def _interrupt_when(proc: subprocess.Popen, condition, timeout: float = 60.0) -> tuple[int, str]:
    deadline = time.monotonic() + timeout
    while not condition() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the command ended before it could be interrupted"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=600)
    return proc.returncode, err


@pytest.mark.parametrize("command", ["ingest", "run"])
def test_ctrl_c_ends_with_one_line_exit_130_and_a_log_entry(tmp_path, command):
    campaign, out = tmp_path / "c", tmp_path / "out"
    for i in range(40):
        write_csv_run(campaign, f"R{i:02d}")
    proc = _cli(command, str(campaign), "--out", str(out))
    code, err = _interrupt_when(proc, lambda: len(list((out / "runs").glob("R*.h5"))) >= 2)
    assert code in (130, -signal.SIGINT), err  # a shell reports both as 130 (see test_faults)
    assert err.splitlines()[-1] == f"pipeline {command}: interrupted; outputs are intact; rerun to continue"
    assert "Traceback" not in err and "KeyboardInterrupt" not in err, err
    log = "".join(p.read_text() for p in (out / "logs").glob("*.log"))
    stage = "run" if command == "run" else "ingest"
    assert log.count(f"\t{stage}\t-\tinterrupted\t") == 1
    assert "\tinterrupted; outputs are intact; rerun to continue\n" in log
    if command == "run":
        assert (out / "pipeline-run.lock").read_text() == ""  # released, not left to be taken over
    assert not [n for n in os.listdir(out / "runs") if n.startswith(".")]
    again = subprocess.run([sys.executable, "-m", "pipeline.cli", "ingest", str(campaign), "--out", str(out)],
                           capture_output=True, text=True, timeout=600)
    assert again.returncode == 0 and "failed" not in again.stderr
    assert len(list((out / "runs").glob("R*.h5"))) == 40


def test_a_stage_with_nothing_to_do_says_so(capsys):
    from pipeline.cli.common import summary

    assert summary("reduce", []) == 0
    assert capsys.readouterr().out == "reduce: no runs to process\n"


def test_dem_help_lists_the_replicate_and_the_studies(capsys):
    with pytest.raises(SystemExit) as info:
        main(["dem", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for word in ("[run] OUT", "run DEM replicate", "sweep DEM runup tests", "convergence DEM error",
                 "slits the slit-size study", "pipeline dem run OUT", "Exit codes"):
        assert word in text, text


@pytest.mark.parametrize("study", ["sweep", "convergence", "slits"])
def test_a_study_is_a_subcommand_with_its_own_help(capsys, study):
    with pytest.raises(SystemExit) as info:
        main(["dem", study, "--help"])
    assert info.value.code == 0
    out = capsys.readouterr().out
    assert out.startswith(f"usage: pipeline dem {study} ") and "--out DIR" in out


def test_dem_out_is_the_replicate_unless_out_names_a_subcommand(tmp_path, monkeypatch, capsys):
    """`pipeline dem OUT` is `pipeline dem run OUT`; a folder named `sweep` is the study when
    given as `sweep` (the error says how to reach the folder), and OUT as `run sweep` or `./sweep`."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "sweep").mkdir()
    assert main(["dem", str(tmp_path)]) == 1  # a folder without run files: the replicate's message
    assert "pipeline dem: no run files in" in capsys.readouterr().err
    for argv in (["dem", "run", "sweep"], ["dem", "./sweep"], ["dem", str(tmp_path / "sweep")]):
        assert main(argv) == 1
        assert f"pipeline dem: no run files in {argv[-1].removeprefix('./')}" in capsys.readouterr().err
    with pytest.raises(SystemExit) as info:
        main(["dem", "sweep"])
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "pipeline dem sweep: error: the following arguments are required: --froude, --B, --out" in err
    assert "for the folder sweep: pipeline dem run sweep" in err
    with pytest.raises(SystemExit) as info:
        main(["dem"])  # as before the subcommands: OUT is missing
    assert info.value.code == 2
    assert "pipeline dem: error: the following arguments are required: OUT" in capsys.readouterr().err


def test_the_parser_is_built_without_the_studies():
    """The studies' defaults come from pipeline.studies; every other command starts without it."""
    probe = ("import sys; from pipeline.cli import build_parser; build_parser(); "
             "print(sorted(m for m in sys.modules if m.startswith(('pipeline.studies', 'pandas', 'numpy'))))")
    result = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_command_modules_share_only_public_names():
    """Each command module takes from the others (common.py among them) public names only."""
    import ast
    from pathlib import Path

    import pipeline.cli

    for path in Path(pipeline.cli.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("pipeline.cli"):
                assert not [a.name for a in node.names if a.name.startswith("_")], (path.name, node.module)
