"""``pipeline reduce OUT``: help, incremental behaviour, --runs, --force, exit codes."""
from __future__ import annotations

import argparse

import pytest
from reduce.support import build_model_run, model_plan, run_cli

from pipeline import cli
from pipeline.cli import reduce as cli_reduce


def test_register_adds_the_command_with_help(capsys):
    parser = argparse.ArgumentParser(prog="pipeline")
    sub = parser.add_subparsers(dest="command")
    reduce = cli_reduce.register(sub)
    assert reduce.prog.endswith("reduce")
    with pytest.raises(SystemExit) as info:
        run_cli(["reduce", "--help"])
    assert info.value.code == 0
    text = " ".join(capsys.readouterr().out.split())
    for word in ("OUT", "--runs", "--force", "results.csv", "alpha1", "alpha2_bands.csv", "Exit codes"):
        assert word in text


def test_out_must_be_a_folder(tmp_path, capsys):
    with pytest.raises(SystemExit) as info:
        run_cli(["reduce", str(tmp_path / "absent")])
    assert info.value.code == cli.EXIT_USAGE


def test_no_run_files_is_a_failure(tmp_path, capsys):
    assert run_cli(["reduce", str(tmp_path)]) == 1
    assert "run `pipeline ingest` first" in capsys.readouterr().err


def test_second_reduce_does_nothing_and_says_so(model_out, capsys):
    out = model_out(build_model_run(model_plan("I20-C04-chk")), build_model_run(model_plan("I25-C06-b36")))
    assert run_cli(["reduce", str(out)]) == 0
    first = capsys.readouterr()
    assert "reduce: 2 done, 0 unchanged (skipped), 0 failed" in first.out
    assert "results.csv: written" in first.out and "reduce [2/2]" in first.err
    stamps = {p.name: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}

    assert run_cli(["reduce", str(out)]) == 0
    second = capsys.readouterr()
    assert "reduce: 0 done, 2 unchanged (skipped), 0 failed" in second.out
    assert "skipped (unchanged inputs)" in second.err
    assert "results.csv: unchanged" in second.out and "written" not in second.out
    assert stamps == {p.name: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()}

    assert run_cli(["reduce", str(out), "--force", "--runs", "I20-C04-chk"]) == 0
    third = capsys.readouterr()
    assert "reduce: 1 done, 0 unchanged (skipped), 0 failed" in third.out
    assert "results.csv: unchanged" in third.out  # the same values again


def test_unknown_run_is_reported(model_out, capsys):
    out = model_out(build_model_run(model_plan("I20-C04-chk")))
    assert run_cli(["reduce", str(out), "--runs", "I20-C04-chk", "NOPE"]) == 1
    captured = capsys.readouterr()
    assert "FAILED NOPE: no run file NOPE.h5" in captured.err
    assert "1 done" in captured.out


def test_a_damaged_run_file_fails_alone(model_out, capsys):
    out = model_out(build_model_run(model_plan("I20-C04-chk")), build_model_run(model_plan("I25-C06-chk")))
    (out / "runs" / "I25-C06-chk.h5").write_bytes(b"not an HDF5 file")
    assert run_cli(["reduce", str(out)]) == 1
    captured = capsys.readouterr()
    assert "FAILED I25-C06-chk" in captured.err and "ingest the run again" in captured.err
    text = (out / "results.csv").read_text()
    assert "I20-C04-chk" in text and "unreadable_run_file" in text
