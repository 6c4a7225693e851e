"""Tables of known answer for the tests of this folder."""
from __future__ import annotations

import numpy as np
import pandas as pd

from pipeline.analytical import momentum_runup
from pipeline.studies.sweep import SWEEP_COLUMNS


def synthetic_table(alpha_u=0.6, ratio=1.2):
    """A sweep table whose h1/h0 is eq. 5's at alpha_u with density ratio ``ratio``."""
    fr, b = np.meshgrid([1.0, 2.0, 3.0], [0.0, 0.2, 0.4])
    fr, b = fr.ravel(), b.ravel()
    table = pd.DataFrame({c: np.nan for c in SWEEP_COLUMNS}, index=range(fr.size))
    table["froude_set"], table["froude"], table["B"] = fr, fr * 1.01, b
    table["density_ratio"] = ratio
    table["shock_depth_ratio"] = momentum_runup(table["froude"], b, alpha_u, 1.0, ratio)
    table["flags"] = ""
    return table
