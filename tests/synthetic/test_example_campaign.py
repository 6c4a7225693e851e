"""The example campaign: contents, determinism, manifests, truth, and the truth recovered from the
raw files by plain reading (nptdms, pandas, a few lines for LVM), calibration and trigger alignment.

The campaigns here are written without their videos (``video=False``, the slow part); the videos,
their [video] tables and truth are tested in test_video.py."""
import hashlib
import json
import math
import tomllib
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from nptdms import TdmsFile

from pipeline.run import SENSOR_UNITS
from pipeline.synthetic import DEFAULT_SEED, plan_campaign, write_example_campaign
from pipeline.synthetic import signals as sg
from pipeline.synthetic.campaign import ExampleDirectoryError, campaign_run_ids

FIRST_GROUP = campaign_run_ids()[:6]  # covers every format and layout of both logs


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("example") / "campaign"
    return root, write_example_campaign(root, video=False)


@pytest.fixture(scope="module")
def quiet(tmp_path_factory):
    """Noise-free runs (baseline drifts remain)."""
    root = tmp_path_factory.mktemp("quiet") / "campaign"
    return root, write_example_campaign(root, noise_scale=0.0, runs=FIRST_GROUP, video=False)


def _hashes(root: Path) -> dict[str, str]:
    return {str(p.relative_to(root)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(root.rglob("*")) if p.is_file()}


def _merge(defaults: dict, run: dict) -> dict:
    merged = dict(defaults)
    for key, value in run.items():
        merged[key] = _merge(merged[key], value) if isinstance(value, dict) and isinstance(merged.get(key), dict) else value
    return merged


def _manifest(root: Path, run_id: str) -> dict:
    defaults = tomllib.loads((root / "campaign.toml").read_text("utf-8"))
    run = tomllib.loads((root / run_id / "run.toml").read_text("utf-8"))
    return _merge({k: v for k, v in defaults.items() if k not in ("schema", "model")}, run)  # campaign-only tables


# --------------------------------------------------------------------------------------------
# Contents and determinism
# --------------------------------------------------------------------------------------------


def test_same_seed_gives_identical_bytes_and_rewrites_an_earlier_example(campaign):
    root, _ = campaign
    before = _hashes(root)
    assert len(before) == 2 + 3 * 12  # truth.json, campaign.toml, run.toml + 2 logs per run
    write_example_campaign(root, video=False)  # into the earlier example: replaced
    assert _hashes(root) == before


def test_another_seed_gives_other_files(campaign, tmp_path):
    root, truth = campaign
    run_id = FIRST_GROUP[1]
    other = write_example_campaign(tmp_path / "other", seed=DEFAULT_SEED + 1, runs=[run_id], video=False)
    assert list(other["runs"]) == [run_id]
    mine, theirs = _hashes(root), _hashes(tmp_path / "other")
    for name in theirs:
        if name.startswith(run_id):
            assert theirs[name] != mine[name], name
    assert other["runs"][run_id]["velocity_m_s"] != truth["runs"][run_id]["velocity_m_s"]


def test_a_subset_of_runs_is_the_same_as_in_the_full_campaign(campaign, quiet):
    (root, truth), (qroot, qtruth) = campaign, quiet
    for run_id in FIRST_GROUP:
        assert (qroot / run_id / "run.toml").read_bytes() == (root / run_id / "run.toml").read_bytes()
        for key in ("velocity_m_s", "depth_m", "p_peak_pa", "f_peak_n_per_m", "runup_m"):
            assert qtruth["runs"][run_id][key] == truth["runs"][run_id][key]


def test_campaign_covers_barriers_slits_inclinations_solid_fractions_and_formats(campaign):
    root, truth = campaign
    runs = truth["runs"]
    assert len(runs) >= 8
    assert {r["barrier_type"] for r in runs.values()} == {"check", "slit"}
    assert {r["b_over_dmax"] for r in runs.values()} == {0.0, 1.2, 2.0, 3.0, 3.6, 5.0}
    assert {r["inclination_deg"] for r in runs.values()} == {20.0, 25.0}
    assert {r["solid_fraction"] for r in runs.values()} == {0.4, 0.6}
    for log in ("daq", "basal"):
        assert {r["logs"][log]["format"] for r in runs.values()} == {"tdms", "lvm", "delimited"}
    suffixes = {p.suffix for p in root.rglob("*.*") if p.parent != root}
    assert suffixes == {".toml", ".tdms", ".lvm", ".csv", ".txt"}
    assert sum(p.stat().st_size for p in root.rglob("*") if p.is_file()) < 20e6


def test_a_non_empty_folder_is_refused_unless_it_is_an_earlier_example(tmp_path):
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "notes.txt").write_text("mine")
    with pytest.raises(FileExistsError, match="not empty"):
        write_example_campaign(foreign, runs=FIRST_GROUP[:1], video=False)
    assert (foreign / "notes.txt").read_text() == "mine"
    example = tmp_path / "example"
    write_example_campaign(example, runs=FIRST_GROUP[:1], video=False)
    (example / "results.csv").write_text("x")
    with pytest.raises(ExampleDirectoryError, match="results.csv"):
        write_example_campaign(example, runs=FIRST_GROUP[:1], video=False)
    with pytest.raises(ValueError, match="unknown run"):
        write_example_campaign(tmp_path / "new", runs=["nope"])


# --------------------------------------------------------------------------------------------
# Manifests
# --------------------------------------------------------------------------------------------


def test_every_run_toml_follows_the_design_contract(campaign):
    root, truth = campaign
    campaign_toml = tomllib.loads((root / "campaign.toml").read_text("utf-8"))
    assert campaign_toml["schema"] == "flume-campaign/1"
    for run_id, tr in truth["runs"].items():
        m = _manifest(root, run_id)
        assert m["schema"] == "flume-run/1" and m["run_id"] == run_id
        assert m["date"].tzinfo is not None and isinstance(m["notes"], str)
        assert "video" not in m and "video" not in tr  # written without videos (test_video.py has them)
        assert set(m) == {"schema", "run_id", "date", "notes", "flume", "material", "barrier", "logs", "sensors"}
        assert set(m["flume"]) == {"inclination_deg", "width_m"}
        assert set(m["material"]) == {"solid_fraction", "solid_density_kg_m3", "fluid_density_kg_m3", "d_max_m"}
        barrier = m["barrier"]
        assert barrier["type"] == tr["barrier_type"] and barrier["x_m"] == 2.5 and barrier["height_m"] == 0.3
        b = barrier.get("slit_width_m", 0.0)
        assert tr["B"] == pytest.approx(barrier.get("n_slits", 0) * b / m["flume"]["width_m"], rel=1e-12)
        assert tr["b_over_dmax"] == pytest.approx(b / m["material"]["d_max_m"], rel=1e-12)
        assert tr["B"] < 1
        logs = {entry["name"]: entry for entry in m["logs"]}
        assert set(logs) == {"daq", "basal"}
        for entry in logs.values():
            assert (root / run_id / entry["file"]).is_file()
            assert set(entry) <= {"name", "file", "delimiter", "decimal", "skip_rows", "units_row",
                                  "time_column", "sample_rate_hz"}
        names = [s["name"] for s in m["sensors"]]
        assert len(set(names)) == len(names)
        for s in m["sensors"]:
            assert s["log"] in logs and s["unit"] in SENSOR_UNITS[s["kind"]]
            assert isinstance(s["gain"], float) and isinstance(s["offset"], float) and s["channel"]
            if s["kind"].startswith("barrier"):
                assert s["height_m"] in (0.015, 0.045, 0.075, 0.105)
            if s["kind"] == "barrier_force":
                assert s["area_m2"] > 0
            if s["kind"] in ("basal_normal", "pore_pressure"):
                assert s["x_m"] == 2.3
        kinds = [s["kind"] for s in m["sensors"]]
        assert kinds.count("trigger") == 2 and "basal_normal" in kinds and "pore_pressure" in kinds
        assert sum(k.startswith("barrier") for k in kinds) == 4


def test_manifests_pass_the_pipelines_own_validation(campaign):
    manifest = pytest.importorskip("pipeline.manifest")
    if not hasattr(manifest, "load_run_manifest"):
        pytest.skip("pipeline.manifest has no load_run_manifest yet")
    root, truth = campaign
    for run_id in truth["runs"]:
        assert manifest.load_run_manifest(root / run_id, root).run_id == run_id


def test_options_and_units_vary_across_runs(campaign):
    root, truth = campaign
    sensors = [s for run_id in truth["runs"] for s in _manifest(root, run_id)["sensors"]]
    assert {s["unit"] for s in sensors if s["kind"] == "barrier_pressure"} == {"Pa", "kPa"}
    lowest_force = [s for s in sensors if s["kind"] == "barrier_force" and s["height_m"] == 0.015]
    assert lowest_force  # P_peak from a load cell on some runs
    entries = [e for run_id in truth["runs"] for e in _manifest(root, run_id)["logs"]]
    assert {e.get("decimal") for e in entries} == {None, ".", ","}
    assert any("time_column" in e for e in entries) and any("sample_rate_hz" in e for e in entries)
    lvm_heads = {(root / r / e["file"]).read_text("latin-1")[:200] for r in truth["runs"]
                 for e in _manifest(root, r)["logs"] if e["file"].endswith(".lvm")}
    assert any("Decimal_Separator\t," in h for h in lvm_heads)
    assert any("Decimal_Separator" not in h for h in lvm_heads)


@pytest.mark.parametrize("run_index, reference", [(1, "short.lvm"), (4, "no_decimal_separator.lvm")])
def test_lvm_layout_copies_labview_files(quiet, external_data, run_index, reference):
    path = external_data / "lvm" / reference
    root, _ = quiet
    ours = (root / FIRST_GROUP[run_index] / "daq.lvm").read_text("latin-1").split("\n")
    theirs = path.read_text("latin-1").split("\n")

    def keys(lines):
        end = [i for i, line in enumerate(lines) if line.startswith("***End_of_Header***")][1]
        return [line.split("\t")[0] for line in lines[:end + 2]]

    assert keys(ours) == keys(theirs)
    assert ours[keys(ours).index("Channels")].count("\t") == len(ours[keys(ours).index("X_Value")].split("\t")) - 1


def test_tdms_is_written_in_segments_with_waveform_properties(quiet):
    root, truth = quiet
    run_id = FIRST_GROUP[0]
    path = root / run_id / "daq.tdms"
    assert path.read_bytes().count(b"TDSm") > 5  # one lead-in per segment
    channel = TdmsFile.read(path)["Barrier"]["P1"]
    props = channel.properties
    assert props["wf_increment"] == pytest.approx(1.0 / truth["runs"][run_id]["logs"]["daq"]["sample_rate_hz"])
    assert props["wf_start_offset"] == 0.0 and props["unit_string"] == "V"
    assert "wf_start_time" in props


# --------------------------------------------------------------------------------------------
# Truth
# --------------------------------------------------------------------------------------------


def test_truth_is_consistent_with_its_definitions(campaign):
    root, truth = campaign
    assert truth["schema"] == "flume-example-truth/1" and truth["generator"] == "pipeline.synthetic"
    assert truth["seed"] == DEFAULT_SEED and truth["g_m_s2"] == 9.81
    assert json.loads((root / "truth.json").read_text("utf-8")) == truth
    for run_id, r in truth["runs"].items():
        m = _manifest(root, run_id)
        mat, theta = m["material"], math.radians(m["flume"]["inclination_deg"])
        rho = mat["solid_fraction"] * mat["solid_density_kg_m3"] + (1 - mat["solid_fraction"]) * mat["fluid_density_kg_m3"]
        v, h = r["velocity_m_s"], r["depth_m"]
        assert r["density_kg_m3"] == pytest.approx(rho, rel=1e-12)
        assert r["alpha1"] == pytest.approx(r["p_peak_pa"] / (rho * v**2), rel=1e-12)
        assert r["alpha2"] == pytest.approx(r["f_peak_n_per_m"] / (rho * v**2 * h), rel=1e-12)
        assert r["froude"] == pytest.approx(v / math.sqrt(9.81 * h * math.cos(theta)), rel=1e-12)
        assert r["runup_ratio"] == pytest.approx(r["runup_m"] / h, rel=1e-12)
        # the values agree with the design targets they were solved for
        assert r["alpha1"] == pytest.approx(r["design"]["alpha1"], rel=1e-9)
        assert r["alpha2"] == pytest.approx(r["design"]["alpha2"], rel=1e-9)
        assert 1.5 <= v <= 3.0 and 0.03 <= h <= 0.06 and 2.0 <= r["froude"] <= 5.0
        assert h < r["shock_depth_m"] < r["runup_m"] < m["barrier"]["height_m"]
        assert 0 < r["static_f_n_per_m"] < r["f_peak_n_per_m"]
        assert r["arrival_time_s"] < r["depth_history"]["shock_arrival_s"]
        times = r["peak_times_s"]
        assert r["depth_history"]["front_passage_s"] < times["depth"] < r["depth_history"]["shock_arrival_s"]
        assert times["p_peak"] - r["arrival_time_s"] < 0.015 < times["f_peak"] - r["arrival_time_s"]
        assert r["arrival_time_s"] < times["runup"] < r["arrival_time_s"] + 0.3
        assert set(r["noise_std"]) == set(r["baseline_drift"]) == {s["name"] for s in m["sensors"]}
        assert "max(0, 1 - z / eta(t))" in r["pressure_profile"]


def test_truth_maxima_are_those_of_the_continuous_model(campaign):
    _, truth = campaign
    for plan in plan_campaign(runs=list(truth["runs"])[::5]):
        r = truth["runs"][plan.run_id]
        t_a = plan.front.arrival_time_s
        t = np.linspace(t_a, t_a + 0.03, 300001)
        p = sg.face_pressure(0.015, t, plan.load)
        assert p.max() == pytest.approx(r["p_peak_pa"], rel=1e-7) and p.max() <= r["p_peak_pa"] * (1 + 1e-12)
        t = np.linspace(t_a, t_a + 2.3, 400001)
        assert sg.force_per_width(t, plan.load, 0.3).max() == pytest.approx(r["f_peak_n_per_m"], rel=1e-7)
        assert sg.face_height(t, plan.face).max() == pytest.approx(r["runup_m"], rel=1e-9)
        t = np.linspace(0, r["depth_history"]["shock_arrival_s"], 400001)
        assert sg.approach_depth(t, plan.depth).max() == pytest.approx(r["depth_m"], rel=1e-7)


def test_design_coefficients_show_fig3_trends(campaign):
    _, truth = campaign
    for cs, drop in ((0.4, 0.23), (0.6, 0.35)):
        group = {r["b_over_dmax"]: r for r in truth["runs"].values() if r["solid_fraction"] == cs}
        alpha1 = [r["alpha1"] for r in group.values()]
        assert max(alpha1) / min(alpha1) < 1.07  # no trend with b/Dmax, tiny scatter
        narrow = np.mean([group[b]["alpha2"] for b in (0.0, 1.2)])
        wide = np.mean([group[b]["alpha2"] for b in (3.6, 5.0)])
        assert wide / narrow == pytest.approx(1 - drop, abs=0.04)
    assert min(r["alpha1"] for r in truth["runs"].values() if r["solid_fraction"] == 0.4) > \
        max(r["alpha1"] for r in truth["runs"].values() if r["solid_fraction"] == 0.6)


# --------------------------------------------------------------------------------------------
# Raw files back to the truth
# --------------------------------------------------------------------------------------------


def _read_lvm(path: Path) -> tuple[dict[str, np.ndarray], float]:
    lines = path.read_text("latin-1").splitlines()
    ends = [i for i, line in enumerate(lines) if line.startswith("***End_of_Header***")]
    header = dict(line.split("\t")[:2] for line in lines[:ends[0]] if "\t" in line)
    decimal = header.get("Decimal_Separator", ".")
    segment = {line.split("\t")[0]: line.split("\t")[1:] for line in lines[ends[0] + 1:ends[1]]}
    names = lines[ends[1] + 1].split("\t")[1:-1]
    rows = [line.split("\t")[1:1 + len(names)] for line in lines[ends[1] + 2:] if line]
    data = np.array([[float(v.replace(decimal, ".")) for v in row] for row in rows])
    assert int(segment["Samples"][0]) == len(data)
    return {n: data[:, i] for i, n in enumerate(names)}, 1.0 / float(segment["Delta_X"][0].replace(decimal, "."))


def _read_delimited(path: Path, entry: dict) -> tuple[dict[str, np.ndarray], float]:
    skip = entry.get("skip_rows", 0)
    skiprows = list(range(skip)) + ([skip + 1] if entry.get("units_row") else [])
    frame = pd.read_csv(path, sep=entry["delimiter"], decimal=entry["decimal"], skiprows=skiprows)
    if "time_column" in entry:
        t = frame.pop(entry["time_column"]).to_numpy()
        return {c: frame[c].to_numpy(float) for c in frame}, 1.0 / np.median(np.diff(t))
    return {c: frame[c].to_numpy(float) for c in frame}, entry["sample_rate_hz"]


def _read_log(path: Path, entry: dict) -> tuple[dict[str, np.ndarray], float]:
    if path.suffix == ".tdms":
        tdms = TdmsFile.read(path)
        columns = {f"{g.name}/{c.name}": c[:] for g in tdms.groups() for c in g.channels()}
        return columns, 1.0 / tdms.groups()[0].channels()[0].properties["wf_increment"]
    if path.suffix == ".lvm":
        return _read_lvm(path)
    return _read_delimited(path, entry)


def _calibrated(root: Path, run_id: str) -> dict[str, tuple[np.ndarray, np.ndarray, dict]]:
    """{sensor: (t, SI values, sensor entry)} aligned on each log's trigger step, baselines removed
    from the pre-trigger window, forces turned into pressures."""
    m = _manifest(root, run_id)
    out = {}
    for entry in m["logs"]:
        columns, rate = _read_log(root / run_id / entry["file"], entry)
        sensors = [s for s in m["sensors"] if s["log"] == entry["name"]]
        trig = next(s for s in sensors if s["kind"] == "trigger")
        volts = trig["gain"] * columns[trig["channel"]] + trig["offset"]
        k = int(np.argmax(volts > 0.5 * (volts.min() + volts.max())))  # first sample after the step
        t = (np.arange(len(volts)) - (k - 0.5)) / rate  # the step lies between samples k-1 and k
        for s in sensors:
            value = (s["gain"] * columns[s["channel"]] + s["offset"]) * (1000.0 if s["unit"].startswith("k") else 1.0)
            if s["kind"] != "trigger":
                value = value - value[t < -0.05].mean()
            if s["kind"] == "barrier_force":
                value = value / s["area_m2"]
            out[s["name"]] = (t, value, s)
    return out


def _force_from_sensors(channels) -> np.ndarray:
    """F'(t) from the barrier sensors with the stated profile rule: a line through the wet
    sensors (p > 0) vanishes at eta; F' = p0 eta / 2."""
    barrier = [c for c in channels.values() if c[2]["kind"].startswith("barrier")]
    z = np.array([c[2]["height_m"] for c in barrier])[:, None]
    p = np.array([c[1] for c in barrier])
    w = (p > 5.0).astype(float)
    s0, sz, szz = w.sum(0), (w * z).sum(0), (w * z * z).sum(0)
    sp, szp = (w * p).sum(0), (w * z * p).sum(0)
    ok = s0 >= 2
    denom = np.where(ok, s0 * szz - sz * sz, 1.0)
    slope = np.where(ok, (s0 * szp - sz * sp) / denom, -1.0)
    p0 = np.where(ok, (sp - slope * sz) / np.where(ok, s0, 1.0), 0.0)
    return np.where(ok & (slope < 0), p0 * (-p0 / slope) / 2.0, 0.0)


@pytest.mark.parametrize("run_id", FIRST_GROUP)
def test_noise_free_raw_files_give_back_the_truth_within_1_percent(quiet, run_id):
    root, truth = quiet
    r = truth["runs"][run_id]
    channels = _calibrated(root, run_id)
    for name, (t, _, s) in channels.items():  # alignment on the trigger gives the true start times
        assert t[0] == pytest.approx(r["logs"][s["log"]]["start_s"], abs=1e-9), name
    lowest = min((c for c in channels.values() if c[2]["kind"].startswith("barrier")), key=lambda c: c[2]["height_m"])
    t, p, _ = lowest
    assert p.max() == pytest.approx(r["p_peak_pa"], rel=0.01)
    assert t[np.argmax(p)] == pytest.approx(r["peak_times_s"]["p_peak"], abs=1e-3)
    assert np.abs(p[t < r["arrival_time_s"]]).max() < 1.0  # drift removed, nothing before impact
    force = _force_from_sensors(channels)
    assert force.max() == pytest.approx(r["f_peak_n_per_m"], rel=0.01)
    assert force[-100:].mean() == pytest.approx(r["static_f_n_per_m"], rel=0.01)
    t_n, sigma, _ = channels["N1"]
    depth = sigma / (r["density_kg_m3"] * 9.81 * math.cos(math.radians(r["inclination_deg"])))
    before_shock = t_n < r["depth_history"]["shock_arrival_s"]
    assert depth[before_shock].max() == pytest.approx(r["depth_m"], rel=0.01)
    plateau = (t_n > r["depth_history"]["shock_arrival_s"] + 0.03) & (t_n < r["depth_history"]["drain_start_s"])
    assert np.allclose(depth[plateau], r["shock_depth_m"], rtol=0.01)
    t_u, u, _ = channels["U1"]
    assert np.all(u <= sigma + 1.0) and u.max() > 0.5 * sigma.max()
    va = r["velocity_m_s"]
    assert p.max() / (r["density_kg_m3"] * va**2) == pytest.approx(r["alpha1"], rel=0.01)
    assert force.max() / (r["density_kg_m3"] * va**2 * depth[before_shock].max()) == pytest.approx(r["alpha2"], rel=0.01)


@pytest.mark.parametrize("run_id", FIRST_GROUP[:3])
def test_trigger_is_a_pulse_rising_at_zero_and_falling_at_its_truth(quiet, run_id):
    from pipeline.trigger import find_trigger_step

    root, truth = quiet
    fall_s = truth["runs"][run_id]["trigger"]["fall_s"]
    assert 1.2 <= fall_s <= 1.8
    for t, volts, sensor in (c for c in _calibrated(root, run_id).values() if c[2]["kind"] == "trigger"):
        mid = 0.5 * (volts.min() + volts.max())
        edges = np.flatnonzero(np.diff(volts > mid)) # sample before each 50 % crossing
        assert len(edges) == 2, sensor["name"]
        crossings = [t[i] + (mid - volts[i]) / (volts[i + 1] - volts[i]) * (t[i + 1] - t[i]) for i in edges]
        assert crossings == pytest.approx([0.0, fall_s], abs=1e-9)
        # the ingest's step finder still takes the rising edge at t = 0 (the first step)
        step = find_trigger_step(volts)
        assert step.rising and t[0] + step.index * (t[1] - t[0]) == pytest.approx(0.0, abs=1e-9)


def test_noisy_raw_files_give_p_peak_within_5_percent(campaign):
    root, truth = campaign
    for run_id, r in truth["runs"].items():
        channels = _calibrated(root, run_id)
        lowest = min((c for c in channels.values() if c[2]["kind"].startswith("barrier")), key=lambda c: c[2]["height_m"])
        assert lowest[1].max() == pytest.approx(r["p_peak_pa"], rel=0.05), run_id
        noise = lowest[1][lowest[0] < -0.05].std() * (lowest[2]["area_m2"] if "area_m2" in lowest[2] else 1.0)
        assert noise == pytest.approx(r["noise_std"][lowest[2]["name"]], rel=0.2)
