"""Helpers of the report tests: a small real campaign, a synthetic one, and HTML/PDF probes."""
from __future__ import annotations

import re
import shutil
import subprocess
from html.parser import HTMLParser
from pathlib import Path

import numpy as np
import pandas as pd

#: Runs of the bundled example campaign the tests ingest (one slit dam, one check dam).
EXAMPLE_RUNS = ["I20-C04-b36", "I25-C06-chk"]
SCRIPT_NOTE = "<script>alert('x')</script> & <b>bold</b>"
BROKEN_RUN = "I99-BROKEN"


def make_example(tmp: Path, runs=EXAMPLE_RUNS, script_run: str = EXAMPLE_RUNS[0], broken: bool = True,
                 reduce: bool = True) -> tuple[Path, Path]:
    """Example campaign (a <script> note, a run whose ingest fails), ingested and reduced."""
    from pipeline.ingest.campaign import ingest_campaign
    from pipeline.synthetic.campaign import write_example_campaign

    campaign, out = tmp / "campaign", tmp / "out"
    write_example_campaign(campaign, runs=list(runs))
    toml = campaign / script_run / "run.toml"
    text = re.sub(r'^notes = .*$', f'notes = "{SCRIPT_NOTE}"', toml.read_text(), count=1, flags=re.M)
    toml.write_text(text)
    if broken:
        (campaign / BROKEN_RUN).mkdir()
        (campaign / BROKEN_RUN / "run.toml").write_text(f'schema = "flume-run/1"\nrun_id = "{BROKEN_RUN}"\n')
    ingest_campaign(campaign, out)
    if reduce:
        reduce_and_compare(out)
    return campaign, out


def reduce_and_compare(out: Path) -> None:
    """``pipeline reduce`` (when importable) and comparison.csv at a given alpha_u."""
    try:
        from pipeline.reduce.stage import reduce_campaign
    except ImportError:  # the reduce stage not there yet: a results.csv of the contract columns
        write_results(out, [p.stem for p in (out / "runs").glob("*.h5")])
        return
    reduce_campaign(out)
    from pipeline.analytical.tables import comparison_table, read_results, write_comparison_csv

    write_comparison_csv(comparison_table(read_results(out), alpha_u=0.6), out / "comparison.csv")


def write_results(out: Path, run_ids: list[str], seed: int = 1, failed: tuple[str, ...] = ()) -> Path:
    """A results.csv with the contract columns and plausible values (synthetic campaigns)."""
    rng = np.random.default_rng(seed)
    n = len(run_ids)
    b_over_dmax = rng.choice([0.0, 1.2, 2.0, 3.0, 3.6, 5.0], n)
    incl = rng.choice([20.0, 25.0], n)
    v, h = rng.uniform(1.5, 2.5, n), rng.uniform(0.03, 0.05, n)
    froude = v / np.sqrt(9.81 * h * np.cos(np.radians(incl)))
    rho = np.where(incl == 20, 1660.0, 1990.0)
    alpha1, alpha2 = rng.uniform(1.2, 2.1, n), rng.uniform(2.0, 4.6, n)
    table = pd.DataFrame({
        "run_id": run_ids, "barrier_type": np.where(b_over_dmax == 0, "check", "slit"),
        "inclination_deg": incl, "solid_fraction": np.where(incl == 20, 0.4, 0.6),
        "B": b_over_dmax * 0.1, "b_over_dmax": b_over_dmax, "density_kg_m3": rho,
        "velocity_m_s": v, "depth_m": h, "froude": froude, "p_peak_pa": alpha1 * rho * v**2,
        "f_peak_n_per_m": alpha2 * rho * v**2 * h, "alpha1": alpha1, "alpha2": alpha2,
        "runup_m": 4 * h, "runup_ratio": 4.0 + 0 * h,
    })
    for name in ("density_kg_m3", "velocity_m_s", "depth_m", "froude", "p_peak_pa", "f_peak_n_per_m",
                 "alpha1", "alpha2", "runup_m", "runup_ratio"):
        table[f"{name}_u"] = 0.02 * table[name]
    table["flags"] = ["reduce_failed" if r in failed else "" for r in run_ids]
    table["shock_depth_ratio"] = 1.0 + 0.2 * froude
    table["shock_depth_ratio_u"] = 0.03
    path = out / "results.csv"
    table.to_csv(path, index=False)
    return path


def write_synthetic_runs(out: Path, n: int, samples: int = 20000, start: int = 0) -> list[str]:
    """``n`` run files without video (Run.from_arrays + write_run): barrier and trigger channels,
    numbered from ``start``."""
    from pipeline.run import Run
    from pipeline.store import write_run

    t = np.arange(samples) / 5000.0 - 0.5
    ids = []
    for i in range(start, start + n):
        run_id = f"S{i:03d}"
        load = 1e4 * np.exp(-((t - 1.0) / 0.1) ** 2) * (t > 0.9)
        channels = {
            f"P{k + 1}": {"values": load * (1 - 0.2 * k) + np.random.default_rng(i).normal(0, 30, samples),
                          "kind": "barrier_pressure", "sample_rate_hz": 5000.0, "t0_s": -0.5,
                          "meta": {"height_m": 0.015 + 0.03 * k}}
            for k in range(4)
        }
        channels["TRIG"] = {"values": 5.0 * (t > 0), "kind": "trigger", "sample_rate_hz": 5000.0, "t0_s": -0.5}
        manifest = {"run_id": run_id, "notes": f"synthetic run {i}", "barrier": {"type": "slit", "height_m": 0.3},
                    "flume": {"inclination_deg": 20.0}, "material": {"solid_fraction": 0.4}}
        run = Run.from_arrays(run_id, channels, manifest=manifest)
        run.manifest_text = f'run_id = "{run_id}"\nnotes = "synthetic run {i}"\n'
        write_run(run, out)
        ids.append(run_id)
    return ids


class PageProbe(HTMLParser):
    """Collects ids, link targets (src, href, style url()) and text of an HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.ids: set[str] = set()
        self.targets: list[str] = []
        self.text: list[str] = []
        self.tags: list[str] = []
        self._in_style = False

    def handle_starttag(self, tag, attrs):
        self.tags.append(tag)
        self._in_style = tag == "style"
        for name, value in attrs:
            if name == "id":
                self.ids.add(value)
            if name in ("src", "href", "srcset", "poster", "data", "action"):
                self.targets.append(value or "")
            if name == "style":
                self.targets += re.findall(r"url\(([^)]*)\)", value or "")

    def handle_endtag(self, tag):
        if tag == "style":
            self._in_style = False

    def handle_data(self, data):
        if self._in_style:
            self.targets += re.findall(r"url\(([^)]*)\)", data)
        else:
            self.text.append(data)


def probe(html_text: str) -> PageProbe:
    parser = PageProbe()
    parser.feed(html_text)
    parser.close()
    return parser


def pdf_text(path: Path) -> str | None:
    """The PDF's text with pdftotext (poppler) or pypdf; None when neither is available."""
    if shutil.which("pdftotext"):
        return subprocess.run(["pdftotext", str(path), "-"], check=True, capture_output=True, text=True).stdout
    try:
        from pypdf import PdfReader
    except ImportError:
        return None
    return "\n".join(page.extract_text() or "" for page in PdfReader(str(path)).pages)


def pdf_page_count(path: Path) -> int:
    """Pages of a PDF: pdfinfo, else pypdf, else the page objects of the file (matplotlib writes
    them uncompressed)."""
    if shutil.which("pdfinfo"):
        info = subprocess.run(["pdfinfo", str(path)], check=True, capture_output=True, text=True).stdout
        return int(re.search(r"^Pages:\s+(\d+)", info, re.M).group(1))
    try:
        from pypdf import PdfReader

        return len(PdfReader(str(path)).pages)
    except ImportError:
        return len(re.findall(rb"/Type\s*/Page\b", Path(path).read_bytes()))


#: Runs of the hand-made DEM comparison: approach matched, approach missed, no replicate.
DEM_MATCHED, DEM_MISSED, DEM_NONE = "R-OK", "R-MISS", "R-NODEM"
#: The experiment's value of each predicted quantity (results.csv; u = 5 %).
DEM_EXPERIMENT = {"p_peak_pa": 20000.0, "f_peak_n_per_m": 900.0, "alpha1": 1.5, "alpha2": 3.0,
                  "runup_m": 0.15, "static_f_n_per_m": 100.0}


def write_dem_comparison(out: Path, *, predicted=tuple(DEM_EXPERIMENT), approach: bool = True) -> None:
    """results.csv and a comparison.csv with the DEM columns of ``pipeline dem``, by hand.

    R-OK: approach matched (v +2.1 %, h +1.6 %, rho -14 %), every quantity agrees except alpha2
    (DEM 4.5 against 3.0 ± 0.15: differs); R-MISS: approach missed, nothing compared; R-NODEM:
    no replicate. ``predicted`` and ``approach`` leave columns out, as an older file would.
    """
    out.mkdir(parents=True, exist_ok=True)
    ids = [DEM_MATCHED, DEM_MISSED, DEM_NONE]
    results = pd.DataFrame({"run_id": ids, "velocity_m_s": [2.0, 2.5, 3.0], "depth_m": [0.03, 0.04, 0.05],
                            "froude": [3.7, 4.0, 4.3]})
    comparison = pd.DataFrame({"run_id": ids, "alpha_u": 0.3, "dem_froude": [3.8, 4.6, np.nan],
                               "dem_n_particles": [1500, 1600, np.nan], "dem_wall_s": [40.0, 50.0, np.nan]})
    if approach:
        comparison = comparison.assign(
            dem_replicas=[2, 2, np.nan], dem_velocity_match_rel_dev=[0.021, 0.08, np.nan],
            dem_depth_match_rel_dev=[0.016, 0.02, np.nan], dem_density_match_rel_dev=[-0.14, -0.12, np.nan],
            dem_approach_ok=[True, False, False], dem_comparable=[True, False, False],
            dem_agreements=["5/6", "", ""])
    for q, value in DEM_EXPERIMENT.items():
        results[q], results[f"{q}_u"] = [value, 1.1 * value, 1.2 * value], 0.05 * value
        if q not in predicted:
            continue
        dem = 1.5 * value if q == "alpha2" else 1.02 * value
        comparison[f"dem_{q}"] = [dem, 0.9 * value, np.nan]
        comparison[f"exp_{q}_u"] = [0.05 * value, 0.055 * value, 0.06 * value]
        comparison[f"dem_{q}_spread"] = [0.02 * value, 0.01 * value, np.nan]
        comparison[f"dem_{q}_u_c"] = np.hypot(comparison[f"exp_{q}_u"], np.nan_to_num(comparison[f"dem_{q}_spread"]))
        comparison[f"dem_{q}_verdict"] = ["differs" if q == "alpha2" else "agrees", "not compared", ""]
    results.to_csv(out / "results.csv", index=False)
    comparison.to_csv(out / "comparison.csv", index=False, na_rep="")


#: Groups of the hand-made slit study: (group, inclination, solid fraction).
SLIT_GROUPS = (("20-0.4", 20.0, 0.4), ("25-0.6", 25.0, 0.6))
SLIT_SPACINGS = (0.0, 1.2, 2.0, 3.6, 5.0)


def write_dem_slits(out: Path, *, claims: bool = True) -> None:
    """dem_slits_summary.csv (two groups, the check dam and four spacings) and dem_slits_claims.csv
    (one the DEM cannot judge, one that does not hold), as ``pipeline dem slits`` writes them."""
    out.mkdir(parents=True, exist_ok=True)
    rows = []
    for group, incl, cs in SLIT_GROUPS:
        for b in SLIT_SPACINGS:
            alpha2 = 3.0 if b <= 1.8 else 2.2
            rows.append({"group": group, "inclination_deg": incl, "solid_fraction": cs,
                         "barrier_type": "check" if b == 0 else "slit", "b_over_dmax": b, "B": b / 10, "n": 3,
                         "alpha1": 1.6 + (incl - 20) / 25, "alpha1_spread": 0.1, "alpha1_u": 0.08, "alpha2": alpha2,
                         "alpha2_spread": 0.2, "alpha2_u": 0.15, "passed_fraction": min(b / 6, 1.0),
                         "passed_fraction_spread": 0.02, "runup_m": 0.1 - 0.01 * b, "runup_m_spread": 0.005,
                         "runup_ratio": (0.1 - 0.01 * b) / 0.03, "approach_ok": True, "flags": ""})
    pd.DataFrame(rows).to_csv(out / "dem_slits_summary.csv", index=False)
    if claims:
        pd.DataFrame({"group": ["20-0.4", "20-0.4"],
                      "claim": ["alpha1 unchanged by b/Dmax", "alpha2 drops 23 % from 1.8 to 3.6"],
                      "paper": ["flat", "-23 %"], "dem": ["1.60 ± 0.10 at every b/Dmax", "-27 %"],
                      "holds": ["n/a", "no"]}).to_csv(out / "dem_slits_claims.csv", index=False)
