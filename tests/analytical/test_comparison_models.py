"""Point-mass runup, hydraulic jump and the hydrodynamic + hydrostatic load (README, Reduction)."""
import warnings

import numpy as np
import pytest

from pipeline.analytical.comparison_models import (
    energy_runup,
    jump_runup,
    load_model_alpha2,
    load_model_force,
)
from pipeline.physics import G_M_S2


def test_energy_runup():
    assert energy_runup(0.0) == 1.0
    assert np.allclose(energy_runup([1.0, 2.0, 4.0]), [1.5, 3.0, 9.0])


def test_jump_runup_is_belangers_jump():
    assert jump_runup(1.0) == pytest.approx(1.0)  # critical flow: no jump
    fr = np.array([0.0, 0.5, 2.0, 10.0])
    H = jump_runup(fr, k=1.0)
    # the jump satisfies Fr^2 = H (H + 1)/2 (mass and momentum with hydrostatic pressure)
    assert np.allclose(fr ** 2, H * (H + 1.0) / 2.0, rtol=1e-14)
    assert np.allclose(jump_runup(fr, k=2.0), jump_runup(fr / np.sqrt(2.0), k=1.0))
    assert jump_runup(1e-9) == pytest.approx(2e-18, rel=1e-6)  # no cancellation at small Fr


def test_jump_runup_without_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert np.isnan(jump_runup(1.0, k=0.0))


def test_load_model_alpha2_is_the_force_over_the_dynamic_scale():
    rho, v, h, theta, alpha, k = 1990.0, 2.3, 0.05, 20.0, 1.2, 0.8
    force = load_model_force(rho, v, h, alpha, k, theta)
    assert force == pytest.approx(alpha * rho * v ** 2 * h + 0.5 * k * rho * G_M_S2 * h ** 2
                                  * np.cos(np.radians(theta)))
    froude = v / np.sqrt(G_M_S2 * h * np.cos(np.radians(theta)))
    assert load_model_alpha2(froude, alpha, k) == pytest.approx(force / (rho * v ** 2 * h), rel=1e-13)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert load_model_alpha2(0.0, alpha, k) == np.inf
