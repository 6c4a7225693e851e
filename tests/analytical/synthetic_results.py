"""A results table (README, Commands columns + shock_depth_m, shock_depth_ratio) with known truth."""
import numpy as np
import pandas as pd

from pipeline.analytical.momentum import momentum_runup

#: The outflow ratio the synthetic shock depths are made with.
TRUE_ALPHA_U = 0.55

CONTRACT_COLUMNS = ["run_id", "barrier_type", "inclination_deg", "solid_fraction", "B",
                    "b_over_dmax", "density_kg_m3", "velocity_m_s", "depth_m", "froude",
                    "p_peak_pa", "f_peak_n_per_m", "alpha1", "alpha2", "runup_m", "runup_ratio"]


def make_results(alpha_u=TRUE_ALPHA_U, n_slit=10, seed=0) -> pd.DataFrame:
    """Two check dams and ``n_slit`` slit dams; shock depths from eq. 5 at ``alpha_u``."""
    rng = np.random.default_rng(seed)
    n = n_slit + 2
    theta = np.where(np.arange(n) % 2, 25.0, 20.0)
    B = np.concatenate([[0.0, 0.0], rng.choice([0.06, 0.18, 0.3, 0.45], n_slit)])
    depth = rng.uniform(0.03, 0.06, n)
    froude = rng.uniform(0.8, 3.5, n)
    velocity = froude * np.sqrt(9.81 * depth * np.cos(np.radians(theta)))
    rho = np.where(theta == 20.0, 1660.0, 1990.0)
    alpha1 = rng.uniform(0.6, 1.4, n)
    alpha2 = alpha1 + 0.5 / froude ** 2 * rng.uniform(0.8, 1.2, n)
    shock_ratio = momentum_runup(froude, B, alpha_u)
    runup_ratio = (1.0 + froude ** 2 / 2.0) * rng.uniform(0.7, 1.1, n)
    frame = pd.DataFrame({
        "run_id": [f"I{int(t)}-R{i:02d}" for i, t in enumerate(theta)],
        "barrier_type": ["check", "check"] + ["slit"] * n_slit,
        "inclination_deg": theta, "solid_fraction": np.where(theta == 20.0, 0.4, 0.6), "B": B,
        "b_over_dmax": B * 0.2 / 0.01, "density_kg_m3": rho, "velocity_m_s": velocity,
        "depth_m": depth, "froude": froude,
        "p_peak_pa": alpha1 * rho * velocity ** 2, "f_peak_n_per_m": alpha2 * rho * velocity ** 2 * depth,
        "alpha1": alpha1, "alpha2": alpha2, "runup_m": runup_ratio * depth, "runup_ratio": runup_ratio,
    }, columns=CONTRACT_COLUMNS)
    for column in ("velocity_m_s", "depth_m", "froude", "alpha1", "alpha2"):
        frame[f"{column}_u"] = 0.02 * frame[column]
    frame["flags"] = ""
    frame["shock_depth_m"] = shock_ratio * depth
    frame["shock_depth_ratio"] = shock_ratio
    return frame
