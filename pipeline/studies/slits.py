"""The slit-size study by DEM: one fixed approach flow per group of the reference paper's Fig. 3
against a check dam and slit dams of b/Dmax = 1.0 ... 5.0, with replicas for the spread.

The paper (section 3.3, Fig. 3; its numbers in :mod:`pipeline.paper`) finds, in its flume tests:
alpha1 is not changed by the slit size; alpha2 is flat up to b/Dmax = ``BAND_LOW_MAX`` (the slits
act as a check dam), drops by ``ALPHA2_DROP`` (by solid fraction) from there to ``BAND_HIGH_MIN``
and is flat beyond: that b/Dmax is the critical spacing (``CRITICAL_B_OVER_DMAX``).
This study asks whether the DEM shows the same, and reports what it shows; nothing in it is
tuned towards the paper.

* **Cases** (:func:`study_specs`): the paper's two groups (20 deg / Cs 0.4 / two slits and
  25 deg / Cs 0.6 / one slit, the example campaign's flume: 0.2 m wide, barrier 0.3 m high at
  x = 2.5 m, four face sensors, depth station 0.2 m upstream), each fed one approach flow
  (:mod:`pipeline.replicate.inflow`): depth h = ``depth_over_dmax`` Dmax, v = Fr sqrt(g h cos
  theta) at the set Froude number, bulk density Cs rho_s + (1 - Cs) rho_w, a constant depth
  for ``feed_s``; barrier a check dam and slit dams of the given b/Dmax (posts (w - n b) /
  (n + 1) wide), simulated on a periodic slice of whole slit periods (``width_m``), at the
  real grain size; ``replicas`` seeds each. Every case is one :func:`replicate_task`, so
  they run through any task runner (Dask workers).
* **Per case** (:func:`case_row`): the replicate reduced by the experiment's rules (v, h, rho,
  Fr, P_peak, F'_peak, alpha1, alpha2, runup) with its approach match, and the fraction of the
  fed grains that passed the barrier at the end (``passed_fraction``).
* **Summary** (:func:`summary_table`) per (group, b/Dmax): mean, spread (standard deviation
  over the replicas) and u = spread / sqrt(n) of alpha1, alpha2, the passed fraction, runup.
* **Claims** (:func:`claims_table`), judged on the summary: the alpha2 drop between the bands
  and the critical spacing by the experiment's own rules
  (:func:`pipeline.reduce.campaign_view.alpha2_bands`); alpha1 unchanged, alpha2 flat up to
  ``BAND_LOW_MAX`` and flat from ``BAND_HIGH_MIN`` on by a weighted straight-line fit over those
  slit spacings: flat when the fitted change over the range is within ``COVERAGE`` (of
  :mod:`pipeline.reduce.campaign_view`) standard errors of zero. Cases too shallow for
  their grains or whose approach flow missed are left out of the claims.

:func:`write_study` writes ``DIR/dem_slits.csv`` (cases), ``dem_slits_summary.csv`` and
``dem_slits_claims.csv`` atomically.
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from pipeline.paper import BAND_HIGH_MIN, BAND_LOW_MAX, CRITICAL_B_OVER_DMAX
from pipeline.physics import G_M_S2, mixture_density
from pipeline.reduce import campaign_view as cv

SLITS_CSV = "dem_slits.csv"
SLITS_SUMMARY_CSV = "dem_slits_summary.csv"
SLITS_CLAIMS_CSV = "dem_slits_claims.csv"
#: (inclination_deg, solid_fraction, n_slits) of the paper's two groups (the example campaign's).
GROUPS = ((20.0, 0.4, 2), (25.0, 0.6, 1))
#: Slit spacings b/Dmax studied by default (0, the check dam, is always added).
B_OVER_DMAX = (1.0, 1.4, 1.8, 2.4, 3.0, 3.6, 4.2, 5.0)
#: The fixed approach flow: Froude number and depth in Dmax (the example campaign's middle).
FROUDE = 3.5
DEPTH_OVER_DMAX = 3.5
#: The flume of the study (the example campaign's), m.
FLUME_WIDTH_M, BARRIER_X_M, BARRIER_HEIGHT_M, STATION_X_M, D_MAX_M = 0.20, 2.50, 0.30, 2.30, 0.010
SOLID_DENSITY_KG_M3, FLUID_DENSITY_KG_M3 = 2650.0, 1000.0
SENSOR_HEIGHTS_M = (0.015, 0.045, 0.075, 0.105)
#: Default slice (a check dam's; slit dams: whole periods, at least 4 grains), feed and length.
WIDTH_M, FEED_S, DURATION_S, REPLICAS = 0.05, 0.3, 1.2, 3

CASE_COLUMNS = (
    "group", "inclination_deg", "solid_fraction", "barrier_type", "b_over_dmax", "B", "replica", "seed",
    "froude_set", "velocity_m_s", "depth_m", "density_kg_m3", "froude", "approach_ok",
    "velocity_match_rel_dev", "depth_match_rel_dev", "alpha1", "alpha2", "p_peak_pa", "f_peak_n_per_m",
    "runup_m", "runup_ratio", "passed_fraction", "n_particles", "width_m", "simulated_s", "wall_s", "flags",
)
#: Quantities summed up over a case's replicas.
SUMMARISED = ("alpha1", "alpha2", "passed_fraction", "runup_m", "runup_ratio")
SUMMARY_COLUMNS = (
    "group", "inclination_deg", "solid_fraction", "barrier_type", "b_over_dmax", "B", "n",
    *(f"{q}{s}" for q in SUMMARISED for s in ("", "_spread", "_u")),
    "approach_ok", "flags",
)
CLAIMS_COLUMNS = ("group", "claim", "paper", "dem", "holds")
#: Cases the claims are not judged on: a flow too shallow for its grains, an approach missed.
NOT_JUDGED = ("dem_too_shallow", "dem_approach_mismatch")


def study_manifest(inclination_deg: float, solid_fraction: float, n_slits: int, b_over_dmax: float,
                   dem: dict[str, Any]) -> dict[str, Any]:
    """The run manifest of one case (module docstring); ``b_over_dmax = 0`` is the check dam."""
    barrier: dict[str, Any] = {"type": "check", "x_m": BARRIER_X_M, "height_m": BARRIER_HEIGHT_M}
    if b_over_dmax > 0:
        barrier.update(type="slit", slit_width_m=b_over_dmax * D_MAX_M, n_slits=n_slits)
    sensors = [{"name": f"P{i + 1}", "kind": "barrier_pressure", "log": "dem", "channel": f"P{i + 1}",
                "unit": "Pa", "height_m": h} for i, h in enumerate(SENSOR_HEIGHTS_M)]
    return {
        "schema": "flume-run/1", "run_id": case_id(inclination_deg, solid_fraction, b_over_dmax),
        "flume": {"inclination_deg": inclination_deg, "width_m": FLUME_WIDTH_M},
        "material": {"solid_fraction": solid_fraction, "solid_density_kg_m3": SOLID_DENSITY_KG_M3,
                     "fluid_density_kg_m3": FLUID_DENSITY_KG_M3, "d_max_m": D_MAX_M},
        "barrier": barrier, "logs": [], "sensors": sensors,
        "video": {"depth_station_x_m": STATION_X_M}, "dem": dict(dem),
    }


def case_id(inclination_deg: float, solid_fraction: float, b_over_dmax: float) -> str:
    return f"{cv.group_label(inclination_deg, solid_fraction)}-b{b_over_dmax:g}"


def approach_flow(inclination_deg: float, solid_fraction: float, froude: float, depth_over_dmax: float) -> dict[str, Any]:
    """The fixed approach flow of a group (module docstring), as an inflow's approach dict."""
    h = depth_over_dmax * D_MAX_M
    v = froude * math.sqrt(G_M_S2 * h * math.cos(math.radians(inclination_deg)))
    rho = mixture_density(solid_fraction, SOLID_DENSITY_KG_M3, FLUID_DENSITY_KG_M3)
    return {"velocity_m_s": v, "depth_m": h, "bulk_density_kg_m3": rho, "hydrograph_t_s": [],
            "hydrograph_depth": [], "source": "values"}


def study_specs(*, b_over_dmax: Sequence[float] = B_OVER_DMAX, froude: float = FROUDE,
                depth_over_dmax: float = DEPTH_OVER_DMAX, replicas: int = REPLICAS,
                width_m: float = WIDTH_M, feed_s: float = FEED_S, duration_s: float = DURATION_S,
                groups: Sequence[tuple[float, float, int]] = GROUPS, dem: dict[str, Any] | None = None,
                seed: int = 0) -> list[dict[str, Any]]:
    """Replicate task specs of every case and replica (module docstring).

    Raises
    ------
    pipeline.errors.InputError
        A ``[dem]`` value the replicate refuses (e.g. a slice under four grains), naming it.
    """
    from pipeline.replicate.config import dem_config

    specs = []
    for inclination, cs, n_slits in groups:
        approach = approach_flow(inclination, cs, froude, depth_over_dmax)
        for b in (0.0, *sorted(set(b_over_dmax) - {0.0})):
            table = {"width_m": width_m, "feed_s": feed_s, "duration_s": duration_s, **(dem or {})}
            manifest = study_manifest(inclination, cs, n_slits, b, table)
            config = dem_config(manifest, file="pipeline dem slits")
            for k in range(replicas):
                specs.append({
                    "run_id": manifest["run_id"], "manifest": manifest,
                    "config": {**config.to_dict(), "seed": seed + k, "replicas": 1},
                    "pore_pressure_ratio": None, "approach": approach, "replica": k,
                    "files": {}, "study": {"inclination_deg": inclination, "solid_fraction": cs,
                                           "b_over_dmax": b, "froude_set": froude},
                })
    return specs


def case_row(spec: dict[str, Any], result: dict[str, Any]) -> dict[str, Any]:
    """One case's row (module docstring) from its spec and :func:`replicate_task`'s result."""
    from pipeline.analytical import verdict
    from pipeline.replicate.replica import reduce_replicate

    run, reduced = reduce_replicate(spec["manifest"], result)
    values = reduced.values
    study = spec["study"]
    match = verdict.approach_match(spec["approach"], values)
    geometry = result["geometry"]
    passed = np.asarray(result["arrays"]["passed_fraction"], float)
    flags = list(dict.fromkeys(run.flags + list(reduced.flags)))
    if not match["ok"]:
        flags.append("dem_approach_mismatch")
    return {
        "group": cv.group_label(study["inclination_deg"], study["solid_fraction"]),
        "inclination_deg": study["inclination_deg"], "solid_fraction": study["solid_fraction"],
        "barrier_type": geometry["barrier_type"], "b_over_dmax": study["b_over_dmax"],
        "B": float(geometry["open_fraction"]), "replica": int(spec["replica"]), "seed": int(spec["config"]["seed"]),
        "froude_set": study["froude_set"],
        **{k: verdict.number(values.get(k)) for k in ("velocity_m_s", "depth_m", "density_kg_m3", "froude",
                                                     "alpha1", "alpha2", "p_peak_pa", "f_peak_n_per_m",
                                                     "runup_m", "runup_ratio")},
        "approach_ok": match["ok"], "velocity_match_rel_dev": match["velocity_rel_dev"],
        "depth_match_rel_dev": match["depth_rel_dev"],
        "passed_fraction": float(passed[-1]) if passed.size else math.nan,
        "n_particles": int(result["n_particles"]), "width_m": float(geometry["width_m"]),
        "simulated_s": float(result["simulated_s"]), "wall_s": float(result["wall_s"]),
        "flags": ";".join(flags),
    }


def summary_table(cases: pd.DataFrame) -> pd.DataFrame:
    """Mean, spread and u of the mean per (group, b/Dmax) (module docstring)."""
    rows = []
    for (group, b), part in cases.groupby(["group", "b_over_dmax"], sort=True):
        row: dict[str, Any] = {"group": group, "b_over_dmax": b, "n": len(part)}
        for key in ("inclination_deg", "solid_fraction", "barrier_type", "B"):
            row[key] = part[key].iloc[0]
        for q in SUMMARISED:
            values = pd.to_numeric(part[q], errors="coerce").dropna().to_numpy()
            row[q] = float(values.mean()) if values.size else math.nan
            row[f"{q}_spread"] = float(values.std(ddof=1)) if values.size > 1 else math.nan
            row[f"{q}_u"] = row[f"{q}_spread"] / math.sqrt(values.size) if values.size > 1 else math.nan
        row["approach_ok"] = bool(part["approach_ok"].astype(bool).all())
        row["flags"] = ";".join(sorted({f for text in part["flags"].fillna("") for f in str(text).split(";") if f}))
        rows.append(row)
    return pd.DataFrame(rows, columns=list(SUMMARY_COLUMNS))


def flat(b: np.ndarray, y: np.ndarray, u: np.ndarray) -> tuple[float, float]:
    """Fitted change of y over the range of b (a weighted straight line) and its standard error."""
    ok = np.isfinite(b) & np.isfinite(y)
    b, y, u = b[ok], y[ok], u[ok]
    if b.size < 2 or np.ptp(b) == 0:
        return math.nan, math.nan
    sigma = np.where(np.isfinite(u) & (u > 0), u, np.nanmax(np.where(np.isfinite(u), u, 0.0)) or abs(np.mean(y)) * 0.05)
    design = np.vstack([np.ones_like(b), b]).T / sigma[:, None]
    coef, *_ = np.linalg.lstsq(design, y / sigma, rcond=None)
    cov = np.linalg.inv(design.T @ design)
    dof = b.size - 2
    if dof > 0:  # scale by the scatter about the line when it is larger than the stated u
        chi2 = float(np.sum(((y - (coef[0] + coef[1] * b)) / sigma) ** 2)) / dof
        cov = cov * max(1.0, chi2)
    span = float(np.ptp(b))
    return float(coef[1] * span), float(math.sqrt(cov[1, 1]) * span)


def _flat_claim(b: np.ndarray, y: np.ndarray, u: np.ndarray) -> dict[str, str]:
    """``dem`` and ``holds`` of a flatness claim over the given slit spacings."""
    change, se = flat(b, y, u)
    if not math.isfinite(change):
        return {"dem": "too few spacings", "holds": "n/a"}
    mean = float(np.nanmean(y))
    return {"dem": f"{100 * change / mean:+.1f} ± {100 * se / mean:.1f} % over b/Dmax {b.min():g}-{b.max():g} "
                   f"(mean {mean:.3g})",
            "holds": "yes" if abs(change) <= cv.COVERAGE * se else "no"}


def claims_table(cases: pd.DataFrame) -> pd.DataFrame:
    """The paper's findings, judged on the DEM (module docstring): the band drop and the
    critical spacing by the experiment's rules on the replicas (each a run, as repeated tests
    would be), the flatness claims on their summary. Cases flagged ``NOT_JUDGED`` are left out."""
    rows = []
    usable = ~cases["flags"].fillna("").astype(str).str.contains("|".join(NOT_JUDGED))
    if not usable.any():
        return pd.DataFrame([{"group": g, "claim": "all", "paper": "", "holds": "n/a",
                              "dem": "no case fit to judge (every one flagged " + " or ".join(NOT_JUDGED) + ")"}
                             for g in sorted(set(cases["group"]))], columns=list(CLAIMS_COLUMNS))
    cases = cases[usable]
    summary = summary_table(cases)
    bands = cv.alpha2_bands(cases.assign(run_id=cases["group"] + "-b" + cases["b_over_dmax"].map(str)
                                         + "-" + cases["replica"].map(str),
                                         alpha1_u=math.nan, alpha2_u=math.nan))
    for group, part in summary.groupby("group", sort=True):
        slits = part[part.barrier_type == "slit"]
        b = slits.b_over_dmax.to_numpy(float)

        for name, q, lo, hi in (("alpha1 unchanged by b/Dmax", "alpha1", -math.inf, math.inf),
                                (f"alpha2 flat up to b/Dmax {BAND_LOW_MAX:g}", "alpha2", 0.0, BAND_LOW_MAX),
                                (f"alpha2 flat from b/Dmax {BAND_HIGH_MIN:g} on", "alpha2", BAND_HIGH_MIN, math.inf)):
            sel = (b >= lo - 1e-9) & (b <= hi + 1e-9)
            rows.append({"group": group, "claim": name, "paper": "flat",
                         **_flat_claim(b[sel], slits[q].to_numpy(float)[sel], slits[f"{q}_u"].to_numpy(float)[sel])})
        for row in bands[bands.group == group].itertuples(index=False):
            paper = cv.paper_drop_range(float(row.solid_fraction))
            drop, u = row.drop_low_to_high, row.drop_low_to_high_u
            rows.append({"group": group, "claim": f"alpha2 drop from b/Dmax <= {BAND_LOW_MAX:g} to >= {BAND_HIGH_MIN:g}",
                         "paper": "n/a" if paper is None else f"{100 * paper[0]:.0f}-{100 * paper[1]:.0f} %",
                         "dem": f"{100 * drop:.1f} ± {100 * u:.1f} %" if math.isfinite(drop) else "a band has no case",
                         "holds": row.shows_paper_drop})
            crit = row.critical_b_over_dmax
            rows.append({"group": group, "claim": f"critical spacing near b/Dmax {CRITICAL_B_OVER_DMAX:g}",
                         "paper": f"{CRITICAL_B_OVER_DMAX:g}",
                         "dem": (f"{crit:g} (above {row.critical_bracket_below:g})" if math.isfinite(crit)
                                 else f"none: no plateau significantly below the b/Dmax <= {BAND_LOW_MAX:g} band"),
                         "holds": row.critical_matches_paper if math.isfinite(crit) else "no"})
    return pd.DataFrame(rows, columns=list(CLAIMS_COLUMNS))


def write_study(out_dir: Path, cases: pd.DataFrame) -> tuple[pd.DataFrame, pd.DataFrame]:
    """Write the three tables (module docstring) atomically; the summary and the claims."""
    from pipeline.reduce.results import csv_text, write_text_if_changed

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    cases = cases.sort_values(["group", "b_over_dmax", "replica"], kind="stable").reset_index(drop=True)
    summary = summary_table(cases)
    claims = claims_table(cases)
    for name, table in ((SLITS_CSV, cases), (SLITS_SUMMARY_CSV, summary), (SLITS_CLAIMS_CSV, claims)):
        write_text_if_changed(out_dir / name, csv_text(table))
    return summary, claims
