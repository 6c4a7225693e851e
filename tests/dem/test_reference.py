"""The committed DEM reference: a refactoring of ``dem`` leaves its results bit for bit
(``tests/dem/reference/make.py`` says when to rewrite the reference)."""
from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np

_spec = importlib.util.spec_from_file_location("dem_reference", Path(__file__).parent / "reference" / "make.py")
reference = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(reference)


def test_the_chute_reproduces_its_committed_records_bit_for_bit():
    stored = np.load(reference.REFERENCE)
    fresh = reference.records()
    assert set(stored.files) == set(fresh)
    for name, values in fresh.items():
        assert values.shape == stored[name].shape, name
        differ = int(np.count_nonzero(values != stored[name]))
        assert differ == 0, (f"{name}: {differ} of {values.size} values differ from the reference "
                             f"(largest by {np.max(np.abs(values - stored[name])):.3g})")
    assert np.abs(fresh["x"][-1] - fresh["x"][0]).max() > 1e-3  # the grains moved: not a trivial reference
