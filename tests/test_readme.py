"""The README's worked example runs as written: its commands, the output it shows, its snippets.

Each ``$ pipeline ...`` line of the worked example's console block is run in a fresh folder
through the real command; every output line the README shows must be printed (times in
brackets may differ; a line ending in "..." is a prefix; a line "..." stands for lines not
shown). The Python snippets after it run in the same folder. Then the fit's known answer: the
example's depth behind the shock follows eq. 5 at alpha_u = 0.6 (k = 3), which the fit of the
worked example must recover within its confidence interval.
"""
from __future__ import annotations

import contextlib
import io
import json
import re
import shlex
from pathlib import Path

import pandas as pd
import pytest

from pipeline import cli
from pipeline.synthetic.campaign import OUTFLOW_RATIO, SHOCK_EARTH_PRESSURE_K

README = Path(__file__).resolve().parents[1] / "README.md"
_TIME = re.compile(r"\s*\[\d+(\.\d+)? s\]$")


def _section(title: str) -> str:
    text = README.read_text(encoding="utf-8")
    start = text.index(f"## {title}\n")
    end = text.find("\n## ", start + 1)
    return text[start:end if end > 0 else None]


def _console_steps(section: str) -> list[tuple[str, list[str]]]:
    """(command line, shown output lines) of the first console block."""
    block = section.split("```console\n", 1)[1].split("```", 1)[0]
    steps: list[tuple[str, list[str]]] = []
    for line in block.splitlines():
        if line.startswith("$ "):
            steps.append((line[2:].split("  #")[0].strip(), []))
        elif steps:
            steps[-1][1].append(line)
    return steps


def _python_snippets(section: str) -> list[str]:
    return [part.split("```", 1)[0] for part in section.split("```python\n")[1:]]


def _shown(expected: str, printed: list[str]) -> bool:
    expected = _TIME.sub("", expected.rstrip())
    if expected.endswith("..."):
        return any(line.startswith(expected[:-3].rstrip()) for line in printed)
    return expected in printed


@pytest.fixture(scope="module")
def worked_example(tmp_path_factory):
    """The worked example's commands run in a fresh folder: {command: printed lines}."""
    folder = tmp_path_factory.mktemp("readme")
    section = _section("Worked example")
    printed: list[tuple[str, list[str], list[str], int]] = []
    with pytest.MonkeyPatch.context() as mp:  # capsys is per test: the output is captured here
        mp.chdir(folder)
        for command, shown in _console_steps(section):
            words = shlex.split(command)
            assert words[0] == "pipeline", command
            out, err = io.StringIO(), io.StringIO()
            with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
                code = cli.main(words[1:])
            lines = [_TIME.sub("", line.rstrip()) for line in (out.getvalue() + err.getvalue()).splitlines()]
            printed.append((command, shown, lines, code))
        for snippet in _python_snippets(section):
            exec(compile(snippet, str(README), "exec"), {})
    return folder, printed


def test_every_command_of_the_worked_example_succeeds_and_prints_what_the_readme_shows(worked_example):
    _, printed = worked_example
    assert [command.split()[1] for command, *_ in printed] == ["example", "ingest", "ingest", "reduce", "model"]
    for command, shown, lines, code in printed:
        assert code == 0, (command, lines[-5:])
        missing = [line for line in shown if line.strip() != "..." and not _shown(line, lines)]
        assert not missing, f"README shows for `{command}` lines it does not print: {missing}\nprinted: {lines}"


def test_the_fit_recovers_the_examples_stated_alpha_u(worked_example):
    folder, printed = worked_example
    truth = json.loads((folder / "campaign" / "truth.json").read_text())
    rules = {r["depth_history"]["outflow_velocity_ratio"] for r in truth["runs"].values()}
    ks = {r["depth_history"]["earth_pressure_k"] for r in truth["runs"].values()}
    assert rules == {OUTFLOW_RATIO} and ks == {SHOCK_EARTH_PRESSURE_K}
    comparison = pd.read_csv(folder / "out" / "comparison.csv")
    assert (comparison["k"] == SHOCK_EARTH_PRESSURE_K).all()  # the campaign's [model] constant was used
    fit_lines = printed[-1][2]
    interval = next(line for line in fit_lines if "alpha_u =" in line)
    low, high = (float(x) for x in re.search(r"CI \[([\d.]+), ([\d.]+)\]", interval).groups())
    assert low < OUTFLOW_RATIO < high and high - low < 0.2
    assert abs(comparison["H_momentum_rel_dev"]).max() < 0.1  # the 3 % scatter, not a misfit
