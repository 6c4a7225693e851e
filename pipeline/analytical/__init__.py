"""Analytical runup and load models (reference paper, eq. 5; definitions: README, "Analytical models"). Pure numpy.

* :mod:`~pipeline.analytical.momentum`: the momentum approach for slit dams (eq. 5), its
  admissibility, Froude limit and shock speed; B = 0 is Faug's (2015) check-dam jump.
* :mod:`~pipeline.analytical.comparison_models`: point-mass (energy) runup, hydraulic jump,
  hydrodynamic + hydrostatic load.
* :mod:`~pipeline.analytical.calibration`: least-squares fit of alpha_u (and k) to data.
* :mod:`~pipeline.analytical.tables`: the model sweep table and ``OUT/comparison.csv``.
"""
from pipeline.analytical.calibration import MomentumFit, fit_alpha_u
from pipeline.analytical.comparison_models import (
    energy_runup,
    jump_runup,
    load_model_alpha2,
    load_model_force,
)
from pipeline.analytical.momentum import (
    MomentumSolution,
    faug_froude,
    momentum_admissible,
    momentum_froude,
    momentum_froude_range,
    momentum_residual,
    momentum_runup,
    momentum_runup_froude_limit,
    momentum_shock_speed,
    solve_momentum,
)
from pipeline.analytical.tables import comparison_table, runup_table, write_comparison_csv

__all__ = [
    "MomentumFit",
    "MomentumSolution",
    "comparison_table",
    "energy_runup",
    "faug_froude",
    "fit_alpha_u",
    "jump_runup",
    "load_model_alpha2",
    "load_model_force",
    "momentum_admissible",
    "momentum_froude",
    "momentum_froude_range",
    "momentum_residual",
    "momentum_runup",
    "momentum_runup_froude_limit",
    "momentum_shock_speed",
    "runup_table",
    "solve_momentum",
    "write_comparison_csv",
]
