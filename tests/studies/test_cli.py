"""``dem sweep`` and ``dem convergence`` end to end through a small parser, and their usage errors."""
from __future__ import annotations

import json

import pandas as pd
import pytest

from pipeline.cli.common import EXIT_OK, EXIT_USAGE, Parser
from pipeline.cli.dem import add_convergence_parser, add_sweep_parser, main
from pipeline.studies.convergence import WORK_PRECISION_COLUMNS
from pipeline.studies.sweep import SWEEP_COLUMNS


def run(argv) -> int:
    """A tiny parser of the two subcommands, as the lead hooks them under ``pipeline dem``."""
    parser = Parser(prog="pipeline dem")
    sub = parser.add_subparsers(dest="command", parser_class=Parser)
    add_sweep_parser(sub)
    add_convergence_parser(sub)
    args = parser.parse_args(argv)
    assert args.func is args.handler
    return args.handler(args)


def test_main_parses_the_subcommands_on_their_own(capsys):
    with pytest.raises(SystemExit) as exit_info:
        main(["sweep", "--help"])
    assert exit_info.value.code == 0
    assert "--froude" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exit_info:
        main([])
    assert exit_info.value.code == EXIT_USAGE


def test_sweep_end_to_end_on_a_two_case_grid(tmp_path, capsys):
    """Fr = 1, 2 at B = 0, cut short (0.25 s simulated): the CSV has both rows and the
    documented columns; no h1 is measured so short, and the output says so."""
    code = run(["sweep", "--froude", "1,2", "--B", "0", "--out", str(tmp_path), "--h0-over-dmax", "2",
                "--max-duration", "0.25"])
    assert code == EXIT_OK
    table = pd.read_csv(tmp_path / "dem_sweep.csv")
    assert list(table.columns) == list(SWEEP_COLUMNS)
    assert table["froude_set"].tolist() == [1.0, 2.0] and (table["n_spheres"] > 0).all()
    assert set(table["within_15_6"]) == {"no DEM h1"}
    record = json.loads((tmp_path / "dem_sweep_fit.json").read_text())
    assert record["options"]["h0_over_dmax"] == 2.0
    out = capsys.readouterr().out
    assert "no fit" in out and "wrote" in out


def test_convergence_end_to_end(tmp_path, capsys):
    code = run(["convergence", "--out", str(tmp_path), "--scales", "1.5", "--dt-fractions", "0.1,0.05",
                "--froude", "2", "--B", "0"])
    assert code == EXIT_OK
    table = pd.read_csv(tmp_path / "dem_work_precision.csv")
    assert list(table.columns) == list(WORK_PRECISION_COLUMNS)
    assert table["reference"].tolist() == [True, False]
    assert "reference scene: Fr = 2" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["sweep", "--froude", "2", "--B", "1.5", "--out", "x"], "B must be >= 0 and <= 0.95, got 1.5"),
    (["sweep", "--froude", "0", "--B", "0", "--out", "x"], "froude must be > 0, got 0"),
    (["sweep", "--froude", "2", "--B", "0", "--out", "x", "--density-ratio", "thick"],
     "must be 'measured' or a number > 0, got 'thick'"),
    (["convergence", "--out", "x", "--dt-fractions", "0.1,2"], "dt-fractions must be > 0 and <= 1, got 2"),
    (["sweep", "--froude", "2", "--B", "0", "--out", "x", "--workers", "0"], "whole number >= 1"),
])
def test_bad_values_exit_2_naming_the_option(argv, message, capsys):
    with pytest.raises(SystemExit) as exit_info:
        run(argv)
    assert exit_info.value.code == EXIT_USAGE
    assert message in capsys.readouterr().err


def test_out_that_is_a_file_is_a_usage_error(tmp_path, capsys):
    target = tmp_path / "file.csv"
    target.write_text("x")
    assert run(["sweep", "--froude", "2", "--B", "0", "--out", str(target)]) == EXIT_USAGE
    assert "--out" in capsys.readouterr().err
