"""Eq. 5 (momentum approach): known values, Faug's limit, and properties over the whole domain.

Domain of the property tests: Fr in [1e-4, 1e3], B in [0, 1], alpha_u in [0, 1.5],
k in [0.05, 20], rho1/rho0 in [0.5, 2]. Every warning is an error here.

Monotonicity asserted, from implicit differentiation at the admissible root (module docstring
of pipeline.analytical.momentum), with c0 = 1 - 2Ba + Ba^2 and beta = B(1 - B)a^2:
* dH/dFr has the sign of c0 - beta sqrt(r): H increases with Fr whenever alpha_u <= 1 or
  r <= 1, and decreases (from 1/sqrt(r)) only for alpha_u > 1, r > 1 and c0 < beta sqrt(r);
* dH/dB < 0 for alpha_u > 0 (a wider opening lowers the shock), dH/dB = 0 for alpha_u = 0;
* dH/dalpha_u < 0 for B > 0.
"""
import functools
import warnings

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from pipeline.analytical.momentum import (
    faug_froude,
    momentum_admissible,
    momentum_froude,
    momentum_froude_range,
    momentum_residual,
    momentum_runup,
    momentum_runup_froude_limit,
    momentum_runup_gradient,
    momentum_shock_speed,
    solve_momentum,
)


def no_warnings(test):
    """Run the test body with every warning an error (only the body: not pytest's plugins)."""
    @functools.wraps(test)
    def wrapper(*args, **kwargs):
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            return test(*args, **kwargs)
    return wrapper


PROPERTY = settings(max_examples=200, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])

froudes = st.floats(1e-4, 1e3)
log_froudes = st.floats(-4.0, 3.0).map(lambda e: 10.0 ** e)  # every decade, not only large Fr
opens = st.floats(0.0, 1.0)
alphas = st.floats(0.0, 1.5)
ks = st.floats(0.05, 20.0)
ratios = st.floats(0.5, 2.0)
any_froude = st.one_of(froudes, log_froudes)


def coefficients(B, a):
    return 1.0 - 2.0 * B * a + B * a * a, B * (1.0 - B) * a * a  # c0, beta


def cubic_in_A(froude, B, a, k, r):
    """Eq. 5 times r A, as a polynomial in A (highest power first), written independently."""
    F = 2.0 * froude ** 2 / k
    c0, beta = coefficients(B, a)
    # (A - 1)(A^2 - r) - r F A (c0 - beta A)
    return [1.0, r * F * beta - 1.0, -r - r * F * c0, r]


def cubic_in_x(froude, B, a, k, r):
    """The same cubic in x = A - 1 (Taylor shift of :func:`cubic_in_A` about A = 1, simplified
    by hand so that no coefficient suffers cancellation), to resolve A - 1 when it is tiny."""
    F = 2.0 * froude ** 2 / k
    c0, beta = coefficients(B, a)
    return [1.0, 2.0 + r * F * beta, 1.0 - r + r * F * (2.0 * beta - c0), -r * F * (1.0 - B * a) ** 2]


def real_roots(coeffs):
    roots = np.roots(coeffs)
    return roots.real[np.abs(roots.imag) <= 1e-9 * np.maximum(1.0, np.abs(roots))]


# --- known values and limits ---------------------------------------------------------------

@pytest.mark.parametrize(("froude", "expected"), [(1.0, 2.1701), (2.0, 3.4940), (4.0, 6.2524)])
@no_warnings
def test_known_values_of_the_check_dam(froude, expected):
    assert momentum_runup(froude, 0.0, 0.5, k=1.0) == pytest.approx(expected, abs=5e-5)


@PROPERTY
@given(any_froude, alphas, ks, ratios)
@no_warnings
def test_b_zero_is_faugs_check_dam_jump(froude, a, k, r):
    H = momentum_runup(froude, 0.0, a, k, r)
    assert np.isfinite(H)
    # Faug (2015): 2 A Fr^2/k = (A - 1)(A H - 1) = A^2 H - A - A H + 1, A = r H; relative residual
    A = r * H
    terms = (A * A * H, -A, -A * H, 1.0)
    lhs = 2.0 * A * froude ** 2 / k
    assert abs(lhs - sum(terms)) <= 1e-13 * (lhs + sum(abs(t) for t in terms))
    if min(A - 1.0, abs(A * H - 1.0)) > 1e-4:  # Fr(H) loses the digits of A - 1 and A H - 1
        assert faug_froude(H, k, r) == pytest.approx(froude, rel=1e-9)
    assert H == momentum_runup(froude, 0.0, 0.0, k, r)  # alpha_u plays no part at B = 0


@pytest.mark.parametrize("froude", [1e-3, 0.3, 1.0, 2.0, 4.0, 30.0])
@no_warnings
def test_b_zero_k_one_solves_faugs_cubic(froude):
    # Faug (2015): Fr^2 = (H - 1)^2 (H + 1)/(2H), i.e. H^3 - H^2 - (1 + 2 Fr^2) H + 1 = 0
    largest = real_roots([1.0, -1.0, -(1.0 + 2.0 * froude ** 2), 1.0]).max()
    assert momentum_runup(froude, 0.0, 0.7) == pytest.approx(largest, rel=1e-12)


@no_warnings
def test_broadcasting_and_scalars():
    H = momentum_runup(np.array([[0.5], [1.0], [2.0]]), np.array([0.0, 0.2, 0.4, 0.9]), 0.5)
    assert H.shape == (3, 4)
    assert np.ndim(momentum_runup(1.0, 0.2, 0.5)) == 0
    assert isinstance(momentum_runup(1.0, 0.2, 0.5), np.floating)
    assert np.isnan(momentum_runup(np.nan, 0.2, 0.5)) and np.isnan(momentum_runup(np.inf, 0.2, 0.5))


@pytest.mark.parametrize("kwargs", [dict(froude=-1.0), dict(B=1.2), dict(B=-0.1),
                                    dict(alpha_u=-0.5), dict(k=0.0), dict(density_ratio=-1.0)])
@no_warnings
def test_inputs_outside_the_domain_raise(kwargs):
    args = dict(froude=1.0, B=0.3, alpha_u=0.5, k=1.0, density_ratio=1.0) | kwargs
    with pytest.raises(ValueError, match=next(iter(kwargs))):
        momentum_runup(**args)


@no_warnings
def test_froude_zero_is_the_limit_of_a_vanishing_shock():
    assert momentum_runup(0.0, 0.3, 0.5) == 1.0
    assert momentum_runup(0.0, 0.3, 0.5, density_ratio=1.5) == pytest.approx(1.0 / np.sqrt(1.5))
    assert momentum_runup(0.0, 0.3, 0.5, density_ratio=0.8) == pytest.approx(1.0 / 0.8)
    assert momentum_shock_speed(0.0, 0.3, 0.5) == np.inf


# --- residual and admissibility over the whole domain ----------------------------------------

@PROPERTY
@given(any_froude, opens, alphas, ks, ratios)
@no_warnings
def test_a_returned_root_solves_eq5_and_nan_means_no_admissible_root(froude, B, a, k, r):
    H = momentum_runup(froude, B, a, k, r)
    x = real_roots(cubic_in_x(froude, B, a, k, r))
    # decide admissibility from the roots alone, A = 1 + x > 1 and A B a < 1; skip the rare
    # cases on the boundary itself, where the rounding of np.roots decides
    margins = (1.0 + x) * B * a - 1.0
    assume(np.all(np.abs(margins) > 1e-7) and np.all(np.abs(x) > 1e-300))
    good = (x > 0) & (margins < 0)
    exists = bool(np.any(good))
    assert np.isnan(H) == (not exists)
    assert bool(momentum_admissible(froude, B, a, k, r)) == exists
    if exists:
        assert momentum_residual(H, froude, B, a, k, r) < 1e-10
        assert good.sum() == 1  # a unique admissible root
        assert r * H - 1.0 == pytest.approx(x[good][0], rel=1e-6)  # np.roots is only that accurate


@no_warnings
def test_residual_and_admissibility_on_many_random_cases():
    """1e5 cases, admissibility from all eigenvalues of batched companion matrices."""
    rng = np.random.default_rng(20260314)
    n = 100_000
    fr = 10.0 ** rng.uniform(-4, 3, n)
    B, a = rng.uniform(0, 1, n), rng.uniform(0, 1.5, n)
    k, r = 10.0 ** rng.uniform(np.log10(0.05), np.log10(20), n), rng.uniform(0.5, 2, n)
    solution = solve_momentum(fr, B, a, k, r)
    ok = np.isfinite(solution.H)
    assert np.nanmax(momentum_residual(solution.H, fr, B, a, k, r)) < 1e-10
    assert np.all(np.isfinite(solution.H_root))
    assert np.nanmax(momentum_residual(solution.H_root, fr, B, a, k, r)) < 1e-10

    _, c2, c1, c0 = cubic_in_x(fr, B, a, k, r)
    companion = np.zeros((n, 3, 3))
    companion[:, 0, 0], companion[:, 0, 1], companion[:, 0, 2] = -c2, -c1, -c0
    companion[:, 1, 0] = companion[:, 2, 1] = 1.0
    eig = np.linalg.eigvals(companion)
    real = np.abs(eig.imag) <= 1e-9 * np.maximum(1.0, np.abs(eig))
    x, Ba = eig.real, (B * a)[:, None]
    near_boundary = real & ((x == 0) | (np.abs((1.0 + x) * Ba - 1.0) <= 1e-7))
    decided = ~near_boundary.any(axis=1)
    exists = (real & (x > 0) & ((1.0 + x) * Ba < 1.0)).any(axis=1)
    assert decided.mean() > 0.99
    assert np.array_equal(ok[decided], exists[decided])
    assert 0.2 < ok.mean() < 0.9  # both outcomes are well represented


@PROPERTY
@given(any_froude, opens, alphas, ks, ratios)
@no_warnings
def test_shock_travels_upstream_and_balances_mass(froude, B, a, k, r):
    solution = solve_momentum(froude, B, a, k, r)
    assume(bool(solution.admissible))
    A, sigma = r * float(solution.H), float(solution.shock_speed_over_u0)
    assert sigma > 0
    # eq. 3 with u1 = 0, u2 = alpha_u u0, h2 = h1, rho2 = rho1, over rho0 h0 u0
    assert 1.0 + sigma == pytest.approx(A * (sigma + B * a), rel=1e-9, abs=1e-12)


@PROPERTY
@given(opens, alphas, ks, ratios, any_froude)
@no_warnings
def test_froude_range_matches_admissibility(B, a, k, r, froude):
    fr_min, fr_max = momentum_froude_range(B, a, k, r)
    assert fr_max == momentum_runup_froude_limit(B, a, k, r)
    assume(all(abs(froude - f) > 1e-7 * froude for f in (fr_min, fr_max) if np.isfinite(f)))
    assert bool(momentum_admissible(froude, B, a, k, r)) == bool(fr_min < froude < fr_max)


@no_warnings
def test_froude_limit_formula():
    # a < 1: Fr_lim^2 = (k/2)(1/(r (B a)^2) - 1)/(1 - a)
    B, a, k, r = 0.3, 0.5, 1.2, 1.1
    expected = np.sqrt(0.5 * k * (1.0 / (r * (B * a) ** 2) - 1.0) / (1.0 - a))
    assert momentum_runup_froude_limit(B, a, k, r) == pytest.approx(expected, rel=1e-14)
    assert momentum_runup_froude_limit(0.0, 0.5) == np.inf  # a check dam always has a shock
    assert momentum_runup_froude_limit(0.3, 1.2) == np.inf
    assert momentum_runup_froude_limit(1.0, 1.0) == 0.0  # B a = 1: the flow passes, no shock
    assert momentum_froude_range(0.8, 1.2, 1.0, 1.5)[0] > 0  # a lower bound for a > 1, r (Ba)^2 > 1


# --- monotonicity -------------------------------------------------------------------------------

@PROPERTY
@given(any_froude, st.floats(1e-3, 1.0), opens, alphas, ks, ratios)
@no_warnings
def test_monotone_in_froude_with_the_sign_theory_gives(froude, step, B, a, k, r):
    fr1, fr2 = froude, froude * (1.0 + step)
    H1, H2 = momentum_runup(fr1, B, a, k, r), momentum_runup(fr2, B, a, k, r)
    assume(np.isfinite(H1) and np.isfinite(H2))
    c0, beta = coefficients(B, a)
    sign = np.sign(c0 - beta * np.sqrt(r))
    assume(abs(c0 - beta * np.sqrt(r)) > 1e-9)
    assert sign * (H2 - H1) >= -1e-12 * H1
    if a <= 1.0 or r <= 1.0:
        assert sign > 0  # H increases with Fr
    if abs(r * H1 * H1 - 1.0) > 1e-12:
        assert np.sign(r * H1 * H1 - 1.0) == sign  # on the side of 1/sqrt(r) theory says


@PROPERTY
@given(any_froude, opens, st.floats(1e-3, 1.0), st.floats(1e-3, 1.5), ks, ratios)
@no_warnings
def test_decreasing_in_open_fraction(froude, B, step, a, k, r):
    B2 = min(1.0, B + step)
    H1, H2 = momentum_runup(froude, B, a, k, r), momentum_runup(froude, B2, a, k, r)
    assume(np.isfinite(H1) and np.isfinite(H2))
    assert H2 <= H1 * (1.0 + 1e-12)


@PROPERTY
@given(any_froude, st.floats(1e-3, 1.0), alphas, st.floats(1e-3, 1.5), ks, ratios)
@no_warnings
def test_decreasing_in_alpha_u(froude, B, a, step, k, r):
    H1, H2 = momentum_runup(froude, B, a, k, r), momentum_runup(froude, B, a + step, k, r)
    assume(np.isfinite(H1) and np.isfinite(H2))
    assert H2 <= H1 * (1.0 + 1e-12)


@no_warnings
def test_alpha_u_zero_makes_b_irrelevant():
    B = np.linspace(0, 1, 11)
    H = momentum_runup(2.0, B, 0.0)
    assert np.allclose(H, H[0], rtol=1e-14)


# --- continuity -------------------------------------------------------------------------------

@PROPERTY
@given(any_froude, alphas, ks, ratios)
@no_warnings
def test_continuous_as_b_goes_to_zero(froude, a, k, r):
    H0 = momentum_runup(froude, 0.0, a, k, r)
    gaps = [H0 - momentum_runup(froude, B, a, k, r) for B in (1e-6, 1e-9, 1e-12)]
    ulp = 4e-16 * H0
    assert gaps[0] >= gaps[1] - ulp and gaps[1] >= gaps[2] - ulp  # H decreases with B
    assert abs(gaps[2]) <= 1e-7 * H0


@PROPERTY
@given(opens, alphas, ks, ratios)
@no_warnings
def test_continuous_as_froude_goes_to_zero(B, a, k, r):
    assume(B * a < 1 - 1e-6 and r * (B * a) ** 2 < 1 - 1e-6)  # admissible at Fr -> 0
    limit = max(1.0, np.sqrt(r)) / r  # A -> max(1, sqrt(r))
    assert momentum_runup(0.0, B, a, k, r) == pytest.approx(limit, rel=1e-15)
    assert momentum_runup(1e-7, B, a, k, r) == pytest.approx(limit, rel=1e-5)
    assume(B * a < 0.95)
    H = momentum_runup(1e-6, B, a, k, 1.0)  # r = 1: H - 1 ~ Fr (1 - B a)/sqrt(k)
    assert H - 1.0 == pytest.approx(1e-6 * (1.0 - B * a) / np.sqrt(k), rel=1e-3)


@st.composite
def upper_limited(draw):
    """B, alpha_u < 1, k, r with a finite, positive Froude limit: r (B a)^2 < 1."""
    a = draw(st.floats(2e-3, 0.999))
    r = draw(ratios)
    Ba = draw(st.floats(1e-3, min(a, 1.0 / np.sqrt(r)) * (1.0 - 1e-6)))
    return Ba / a, a, draw(ks), r


@st.composite
def lower_limited(draw):
    """B, alpha_u > 1, k, r with a positive lower Froude bound: B a < 1 < r (B a)^2."""
    a = draw(st.floats(1.001, 1.5))
    Ba = draw(st.floats(0.72, 0.998))
    r = draw(st.floats((1.0 + 1e-5) / Ba ** 2, 2.0))
    return Ba / a, a, draw(ks), r


@PROPERTY
@given(upper_limited())
@no_warnings
def test_finite_below_the_froude_limit_and_nan_above(params):
    B, a, k, r = params
    limit = momentum_runup_froude_limit(B, a, k, r)
    assume(1e-3 < limit < 1e5)
    below = solve_momentum(limit * (1.0 - 1e-7), B, a, k, r)
    assert np.isfinite(below.H) and below.H == pytest.approx(1.0 / (r * B * a), rel=1e-4)
    assert 0 < below.shock_speed_over_u0 < 1e-3  # the shock stops at the limit
    assert np.isnan(momentum_runup(limit * (1.0 + 1e-7), B, a, k, r))
    # the continued root passes the boundary smoothly
    above = solve_momentum(limit * (1.0 + 1e-7), B, a, k, r).H_root
    assert above == pytest.approx(float(below.H), rel=1e-4)


@PROPERTY
@given(lower_limited())
@no_warnings
def test_lower_froude_limit_for_alpha_u_above_one(params):
    B, a, k, r = params
    fr_min, fr_max = momentum_froude_range(B, a, k, r)
    assert fr_max == np.inf and fr_min > 0
    assert np.isnan(momentum_runup(fr_min * (1.0 - 1e-7), B, a, k, r))
    H = momentum_runup(fr_min * (1.0 + 1e-7), B, a, k, r)
    assert H == pytest.approx(1.0 / (r * B * a), rel=1e-4)
    assert np.isfinite(momentum_runup(fr_min * 10.0, B, a, k, r))


# --- inverse and derivatives ------------------------------------------------------------------

@PROPERTY
@given(any_froude, opens, alphas, ks, ratios)
@no_warnings
def test_explicit_inverse_recovers_the_froude_number(froude, B, a, k, r):
    H = momentum_runup(froude, B, a, k, r)
    assume(np.isfinite(H))
    c0, beta = coefficients(B, a)
    assume(abs(c0 - beta * r * H) > 1e-6 * c0)  # Fr(H) is singular where H stops depending on Fr
    A = r * H
    assume(min(A - 1.0, abs(A * H - 1.0)) > 1e-4)  # and loses the digits of A - 1 and A H - 1
    assert momentum_froude(H, B, a, k, r) == pytest.approx(froude, rel=1e-6)


@pytest.mark.parametrize(("froude", "B", "a", "k", "r"), [
    (1.0, 0.3, 0.5, 1.0, 1.0), (3.0, 0.6, 0.9, 0.7, 1.3), (0.2, 0.1, 1.2, 2.0, 0.8)])
@no_warnings
def test_gradient_matches_finite_differences(froude, B, a, k, r):
    d_a, d_k = momentum_runup_gradient(froude, B, a, k, r)
    h = 1e-6
    fd_a = (solve_momentum(froude, B, a + h, k, r).H_root - solve_momentum(froude, B, a - h, k, r).H_root) / (2 * h)
    fd_k = (solve_momentum(froude, B, a, k + h, r).H_root - solve_momentum(froude, B, a, k - h, r).H_root) / (2 * h)
    assert d_a == pytest.approx(fd_a, rel=1e-6, abs=1e-9)
    assert d_k == pytest.approx(fd_k, rel=1e-6, abs=1e-9)


@no_warnings
def test_newton_steps_are_optional():
    fr = np.geomspace(1e-4, 1e3, 50)
    bare = solve_momentum(fr, 0.4, 0.8, 0.5, 1.2, newton_steps=0).H_root
    polished = solve_momentum(fr, 0.4, 0.8, 0.5, 1.2, newton_steps=3).H_root
    assert np.allclose(bare, polished, rtol=1e-13)
