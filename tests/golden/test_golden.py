"""The example campaign's reduced values against the committed golden table.

``pipeline example`` (default seed, sensor noise and video) -> ``pipeline ingest`` ->
``pipeline reduce``, and every value of ``tests/golden/example_results.csv`` (v, h, rho, Fr,
P_peak, F'_peak, alpha1, alpha2, runup, runup/h, h1/h0 and their uncertainties, the flags and
the sources of v, h, rho) compared at a relative tolerance of 1e-6 (text exactly). The truth
tests check the reduction against what the example was built with, within their tolerances;
this test shows any change of a reduced value at all, intended or not.

Regenerate the table (``.venv/bin/python tests/golden/regenerate.py``, which prints what
changed) only when the change is intended and understood: a rule of the reduction or the video
analysis changed on purpose, the example campaign was redesigned, or a dependency upgrade
(numpy, scipy, OpenCV's codec) moved the last digits, with the truth tests still passing.
Commit it with that change and say why in the message. A refactoring must leave it as it is.
"""
from __future__ import annotations

import pytest
from golden.table import GOLDEN_CSV, REL_TOL, differences, read_golden, reduce_example


@pytest.mark.slow
def test_the_example_reduces_to_the_golden_table(tmp_path):
    assert GOLDEN_CSV.exists(), "no golden table: run tests/golden/regenerate.py"
    problems = differences(reduce_example(tmp_path), read_golden())
    assert not problems, (f"{len(problems)} reduced value(s) differ from {GOLDEN_CSV.name} "
                          f"(relative tolerance {REL_TOL:g}):\n" + "\n".join(problems[:40]))
