"""The slit-size study by DEM: its claims judged on constructed cases, and the command end to end
on a tiny grid."""
import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.studies import slits


def cases(alpha2_of_b, *, alpha1=2.0, replicas=3, noise=0.02, seed=1):
    """Replica rows of one group (25 deg, Cs 0.6) with alpha2 = alpha2_of_b(b) (1 + noise N(0, 1))."""
    rng = np.random.default_rng(seed)
    rows = []
    for b in (0.0, *slits.B_OVER_DMAX):
        for k in range(replicas):
            rows.append({"group": "25-0.6", "inclination_deg": 25.0, "solid_fraction": 0.6,
                         "barrier_type": "check" if b == 0 else "slit", "b_over_dmax": b, "B": 0.1 * b,
                         "replica": k, "alpha1": alpha1 * (1 + noise * rng.normal()),
                         "alpha2": alpha2_of_b(b) * (1 + noise * rng.normal()), "passed_fraction": 0.05 * b,
                         "runup_m": 0.2, "runup_ratio": 5.0, "approach_ok": True, "flags": ""})
    return pd.DataFrame(rows)


def paper_like(b):  # flat to 1.8, down by 35 % at 3.6, flat beyond
    return 3.0 if b <= 1.8 else (3.0 - 1.05 * (b - 1.8) / 1.8 if b < 3.6 else 1.95)


def claims_of(table):
    return slits.summary_table(table), slits.claims_table(table).set_index("claim")["holds"]


def test_a_dem_that_shows_the_papers_trends_is_judged_to_show_them():
    summary, holds = claims_of(cases(paper_like))
    assert holds["alpha1 unchanged by b/Dmax"] == "yes"
    assert holds["alpha2 flat up to b/Dmax 1.8"] == "yes" and holds["alpha2 flat from b/Dmax 3.6 on"] == "yes"
    assert holds["alpha2 drop from b/Dmax <= 1.8 to >= 3.6"] == "yes"
    assert holds["critical spacing near b/Dmax 3.6"] == "yes"
    row = summary.set_index("b_over_dmax").loc[3.6]
    assert row["n"] == 3 and row["alpha2_u"] == pytest.approx(row["alpha2_spread"] / np.sqrt(3))


def test_a_dem_without_the_trends_is_judged_not_to_show_them():
    _, holds = claims_of(cases(lambda b: 3.0 - 0.2 * b, alpha1=2.0))  # alpha2 falls steadily
    assert holds["alpha2 flat up to b/Dmax 1.8"] == "no" and holds["alpha2 flat from b/Dmax 3.6 on"] == "no"
    assert holds["critical spacing near b/Dmax 3.6"] == "no"
    _, holds = claims_of(cases(lambda b: 3.0))  # the slits change nothing
    assert holds["alpha2 drop from b/Dmax <= 1.8 to >= 3.6"] == "no"


def test_the_study_runs_on_a_tiny_grid_and_flags_too_shallow_flows(tmp_path, capsys):
    """One group, a check dam and one slit dam, two replicas each, a flow 2.5 Dmax deep (below
    the 3 Dmax a depth needs): the tables are written, every case flagged dem_too_shallow.
    Small slices: the check dam's four grains wide, the slit dam's one period of the two-slit
    group (0.079 m at b/Dmax 3.6; the one-slit group's is 0.118 m, 1.5x the grains)."""
    code = main(["dem", "slits", "--out", str(tmp_path), "--groups", "20-0.4", "--b-over-dmax", "3.6",
                 "--replicas", "2", "--depth-over-dmax", "2.5", "--feed", "0.06", "--duration", "0.3",
                 "--width", "0.04"])
    assert code == 0
    table = pd.read_csv(tmp_path / slits.SLITS_CSV)
    assert len(table) == 4 and sorted(set(table.b_over_dmax)) == [0.0, 3.6]
    assert table["flags"].str.contains("dem_too_shallow").all()
    assert (table.seed.to_numpy() == [0, 1, 0, 1]).all() and np.isfinite(table.alpha1).all()
    summary = pd.read_csv(tmp_path / slits.SLITS_SUMMARY_CSV)
    assert list(summary.columns) == list(slits.SUMMARY_COLUMNS) and (summary.n == 2).all()
    claims = pd.read_csv(tmp_path / slits.SLITS_CLAIMS_CSV, keep_default_na=False)
    assert (claims.holds == "n/a").all() and "dem_too_shallow" in claims.dem.iloc[0]  # not judged
    assert "no case fit to judge" in capsys.readouterr().out


def test_a_slice_too_narrow_for_the_grains_is_a_usage_error(tmp_path, capsys):
    assert main(["dem", "slits", "--out", str(tmp_path), "--width", "0.02"]) == 2
    assert "dem.width_m" in capsys.readouterr().err
