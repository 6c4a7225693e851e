"""Small steady-inflow runup cases shared by the tests of this folder (run once per session).

Columns of two grains (h0 ~ 1.9 Dmax) keep each case under 2,000 spheres and a few seconds;
the slit case has b = 2.5 Dmax and B = 0.5 (a 5 Dmax slice) for the same reason.
"""
from __future__ import annotations

import pytest

from pipeline.studies import RunupSpec
from pipeline.studies.sweep import run_runup

SMALL = dict(h0_over_dmax=2.0)


@pytest.fixture(scope="session")
def check_dam_fr1():
    return run_runup(RunupSpec(froude=1.0, B=0.0, **SMALL))


@pytest.fixture(scope="session")
def check_dam_fr2():
    return run_runup(RunupSpec(froude=2.0, B=0.0, **SMALL))


@pytest.fixture(scope="session")
def slit_fr2():
    return run_runup(RunupSpec(froude=2.0, B=0.5, b_over_dmax=2.5, **SMALL))
