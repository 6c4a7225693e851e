"""Speed and accuracy of the vectorised eq. 5 solver against per-case root finding.

    python tests/benchmarks/bench_analytical.py [--n 1000000] [--n-loop 2000] [--repeat 3] [--seed 5]

Cases: ``--n`` random (Fr, B, alpha_u, k, rho1/rho0) over the issue's domain, Fr log-uniform in
[1e-4, 1e3], B uniform in [0, 1], alpha_u uniform in [0, 1.5], k log-uniform in [0.05, 20],
rho1/rho0 uniform in [0.5, 2] (about 29 % of them have no upstream shock). Solvers, all on the
same cases in the same run:

* ``trig only``: the largest root straight from the trigonometric formula (no deflation, no
  polishing) -- what the solver avoids, shown for its error;
* ``closed form + N Newton``: :func:`pipeline.analytical.momentum.solve_momentum` with
  ``newton_steps=N`` (N = 1 is the default): the smallest root from the trigonometric formula
  with one Newton step, the largest from the deflated quadratic, then N Newton steps on it;
* ``eigvals (n,3,3)``: companion matrices batched through ``np.linalg.eigvals``, then the
  largest real root, no polishing;
* ``brentq loop`` and ``np.roots loop``: one ``scipy.optimize.brentq`` (bracket [0, Cauchy
  bound] on the cubic in x = A - 1, xtol 1e-15) or ``np.roots`` call per case in a Python loop,
  on the first ``--n-loop`` cases, extrapolated to ``--n`` cases.

Reported: the best wall time of ``--repeat`` runs (for ``--n`` cases), cases per second, the
speed-up over the brentq loop, and the maximum relative residual of eq. 5 (|LHS - RHS| over the
sum of the terms' magnitudes, :func:`momentum_residual`) over the admissible cases. Targets:
>= 1e6 cases/s and >= 100x the brentq loop. The machine is shared: compare ratios.
"""
from __future__ import annotations

import argparse
import platform
import time

import numpy as np
from scipy import optimize

from pipeline.analytical.momentum import momentum_residual, solve_momentum


def random_cases(n: int, seed: int):
    rng = np.random.default_rng(seed)
    return (10.0 ** rng.uniform(-4, 3, n), rng.uniform(0, 1, n), rng.uniform(0, 1.5, n),
            10.0 ** rng.uniform(np.log10(0.05), np.log10(20), n), rng.uniform(0.5, 2, n))


def cubic_in_x(froude, B, a, k, r):
    """Monic cubic x^3 + c2 x^2 + c1 x + c0 in x = A - 1 (module docstring of momentum.py)."""
    F = 2.0 * froude ** 2 / k
    beta, e = B * (1 - B) * a * a, (1 - B * a) ** 2
    return 2.0 + r * F * beta, 1.0 - r - r * F * (e - beta), -r * F * e


def trig_only(froude, B, a, k, r):
    c2, c1, c0 = cubic_in_x(froude, B, a, k, r)
    shift = c2 / 3.0
    p = np.minimum(c1 - c2 * shift, 0.0)
    q = (2.0 * shift * shift - c1) * shift + c0
    m = 2.0 * np.sqrt(-p / 3.0)
    with np.errstate(all="ignore"):
        arg = np.clip(np.divide(3.0 * q, p * m, out=np.zeros_like(q), where=m > 0), -1.0, 1.0)
    x = np.maximum(m * np.cos(np.arccos(arg) / 3.0) - shift, 0.0)
    return (1.0 + x) / r


def eigvals_batched(froude, B, a, k, r, chunk=250_000):
    c2, c1, c0 = cubic_in_x(froude, B, a, k, r)
    x = np.empty_like(c2)
    for i in range(0, c2.size, chunk):
        s = slice(i, i + chunk)
        comp = np.zeros((c2[s].size, 3, 3))
        comp[:, 0, 0], comp[:, 0, 1], comp[:, 0, 2] = -c2[s], -c1[s], -c0[s]
        comp[:, 1, 0] = comp[:, 2, 1] = 1.0
        eig = np.linalg.eigvals(comp)
        x[s] = np.where(np.abs(eig.imag) < 1e-9 * (1 + np.abs(eig)), eig.real, -np.inf).max(axis=1)
    return (1.0 + np.maximum(x, 0.0)) / r


def _cubic(x, c2, c1, c0):
    return ((x + c2) * x + c1) * x + c0


def brentq_loop(froude, B, a, k, r):
    c2, c1, c0 = cubic_in_x(froude, B, a, k, r)
    H = np.empty_like(c2)
    for i in range(c2.size):
        coeffs = float(c2[i]), float(c1[i]), float(c0[i])
        upper = 1.0 + max(abs(c) for c in coeffs)  # Cauchy bound on the roots; G(0) = c0 < 0
        x = optimize.brentq(_cubic, 0.0, upper, args=coeffs, xtol=1e-15)
        H[i] = (1.0 + x) / r[i]
    return H


def roots_loop(froude, B, a, k, r):
    c2, c1, c0 = cubic_in_x(froude, B, a, k, r)
    H = np.empty_like(c2)
    for i in range(c2.size):
        roots = np.roots([1.0, c2[i], c1[i], c0[i]])
        H[i] = (1.0 + max(roots.real[np.abs(roots.imag) < 1e-9 * (1 + np.abs(roots))].max(), 0.0)) / r[i]
    return H


def best_time(fn, args, repeat):
    best, out = np.inf, None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn(*args)
        best = min(best, time.perf_counter() - t0)
    return best, out


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--n", type=int, default=1_000_000)
    parser.add_argument("--n-loop", type=int, default=2000)
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--seed", type=int, default=5)
    args = parser.parse_args(argv)

    cases = random_cases(args.n, args.seed)
    admissible = solve_momentum(*cases).admissible
    subset = tuple(c[: args.n_loop] for c in cases)

    def vectorised(steps):
        return lambda *c: solve_momentum(*c, newton_steps=steps).H_root

    rows = []
    for name, fn, on_subset in (
        ("trig only (no deflation, no Newton)", trig_only, False),
        ("closed form, 0 Newton steps", vectorised(0), False),
        ("closed form + 1 Newton step (default)", vectorised(1), False),
        ("closed form + 2 Newton steps", vectorised(2), False),
        ("eigvals (n,3,3) companion, batched", eigvals_batched, False),
        ("brentq loop (per case)", brentq_loop, True),
        ("np.roots loop (per case)", roots_loop, True),
    ):
        data = subset if on_subset else cases
        seconds, H = best_time(fn, data, 1 if on_subset else args.repeat)
        mask = admissible[: H.size]
        residual = np.nanmax(momentum_residual(H[mask], *(c[mask] for c in data)))
        n = H.size
        rows.append((name, seconds * args.n / n, args.n * n / (seconds * args.n), residual, on_subset))

    brentq_rate = next(r[2] for r in rows if r[0].startswith("brentq"))
    print(f"eq. 5 solver benchmark: {args.n:.0e} random cases ({admissible.mean():.1%} admissible), "
          f"per-case loops on {args.n_loop} of them (extrapolated); numpy {np.__version__}, "
          f"{platform.processor() or platform.machine()}")
    print()
    print("| solver | time for 1e6 cases [s] | cases/s | vs brentq loop | max rel. residual |")
    print("|---|---:|---:|---:|---:|")
    for name, seconds, rate, residual, on_subset in rows:
        star = " (extrapolated)" if on_subset else ""
        print(f"| {name} | {seconds * 1e6 / args.n:.3g}{star} | {rate:.3g} | {rate / brentq_rate:.3g}x | {residual:.2e} |")


if __name__ == "__main__":
    main()
