"""Least-squares fit of alpha_u (and k) of eq. 5 to depth ratios generated with a known truth."""
import warnings

import numpy as np
import pytest

from pipeline.analytical.calibration import fit_alpha_u
from pipeline.analytical.momentum import momentum_runup

ALPHA_U, K = 0.62, 1.0


def campaign(n=30, seed=0):
    rng = np.random.default_rng(seed)
    froude = rng.uniform(0.5, 3.5, n)  # below the Froude limit (3.9 for B = 0.45)
    B = rng.choice([0.0, 0.18, 0.3, 0.45], n)
    return froude, B


@pytest.fixture(autouse=True)
def _no_warnings():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


def test_noise_free_data_give_alpha_u_to_1e8():
    froude, B = campaign()
    fit = fit_alpha_u(froude, B, momentum_runup(froude, B, ALPHA_U))
    assert fit.alpha_u == pytest.approx(ALPHA_U, abs=1e-8)
    assert fit.max_relative_deviation < 1e-10
    assert fit.n_points == 30 and fit.dof == 29 and fit.success
    assert not fit.inadmissible.any()


def test_noise_free_data_give_alpha_u_and_k():
    froude, B = campaign()
    fit = fit_alpha_u(froude, B, momentum_runup(froude, B, 0.4, k=1.7), k=1.0, fit_k=True)
    assert fit.alpha_u == pytest.approx(0.4, abs=1e-8)
    assert fit.k == pytest.approx(1.7, abs=1e-8)


def test_noisy_data_give_alpha_u_within_its_confidence_interval():
    froude, B = campaign(40, seed=1)
    noise = np.random.default_rng(2).normal(0.0, 0.03, froude.size)
    H = momentum_runup(froude, B, ALPHA_U) * (1.0 + noise)
    fit = fit_alpha_u(froude, B, H)
    lo, hi = fit.alpha_u_ci
    assert lo < ALPHA_U < hi
    assert 0 < fit.alpha_u_se < 0.05 and hi - lo == pytest.approx(2 * 2.0227 * fit.alpha_u_se, rel=1e-3)
    # residuals are model - data, the maximum relative deviation is theirs
    assert fit.residuals.shape == (40,)
    assert np.allclose(fit.residuals, fit.H_model - H, atol=1e-12)
    assert fit.max_relative_deviation == pytest.approx(np.max(np.abs(fit.H_model - H) / H))
    assert fit.message == ""  # a converged fit has nothing to say (no optimiser termination note)


def test_confidence_intervals_cover_the_truth_about_95_percent_of_the_time():
    froude, B = campaign(25, seed=3)
    H_true = momentum_runup(froude, B, ALPHA_U)
    covered = 0
    for seed in range(30):
        H = H_true + np.random.default_rng(100 + seed).normal(0.0, 0.05, froude.size)
        lo, hi = fit_alpha_u(froude, B, H).alpha_u_ci
        covered += lo < ALPHA_U < hi
    assert covered >= 25


def test_nan_points_are_skipped_and_inadmissible_points_reported():
    froude, B = campaign(20)
    H = momentum_runup(froude, B, ALPHA_U)
    H[3] = np.nan
    froude = np.append(froude, 40.0)  # far above the Froude limit for B = 0.45
    B = np.append(B, 0.45)
    H = np.append(H, 9.0)
    fit = fit_alpha_u(froude, B, H)
    assert fit.n_points == 20 and not fit.used[3]
    assert fit.inadmissible[-1] and fit.inadmissible.sum() == 1
    assert np.isnan(fit.H_model[-1]) and np.isnan(fit.relative_deviation[-1])
    assert np.isfinite(fit.max_relative_deviation)


def test_only_check_dams_cannot_determine_alpha_u():
    froude = np.linspace(0.5, 4, 10)
    fit = fit_alpha_u(froude, 0.0, momentum_runup(froude, 0.0, 0.5))
    assert fit.alpha_u_se == np.inf and "determine" in fit.message


def test_too_few_points():
    with pytest.raises(ValueError, match="at least 2"):
        fit_alpha_u([1.0], [0.3], [2.0], fit_k=True)
    with pytest.raises(ValueError, match="got 0"):
        fit_alpha_u([np.nan], [0.3], [2.0])
