"""`pipeline dem OUT` end to end on a tiny example campaign: /dem, the tables, incremental runs,
per-run isolation, and /dem read back."""
import hashlib
import json
import shutil

import h5py
import numpy as np
import pandas as pd
import pytest

from pipeline.cli import main
from pipeline.reduce.results import RESULTS_COLUMNS
from pipeline.replicate.replica import reduce_replicate
from pipeline.replicate.stage import DEM_EXTRA_COLUMNS, dem_campaign, run_spec
from pipeline.scaleout import map_tasks
from pipeline.store import read_dem
from pipeline.synthetic.campaign import write_example_campaign

#: A check dam and a slit dam; the slit dam of the two-slit group, whose slit period (0.071 m at
#: b/Dmax 1.2) is the narrowest a slit dam's slice can be (the one-slit group's are >= 0.105 m).
GOOD = ["I25-C06-chk", "I20-C04-b12"]
#: The runs have no video: their approach flow (v, h) is given as [reduce] values.
APPROACH = {"I25-C06-chk": (1.91, 0.0325), "I20-C04-b12": (1.84, 0.0316)}
BAD = "I20-C04-chk"
#: Small: the real grains (Dmax 0.01 m) in a slice four grains wide (a whole slit period for the
#: slit dam), fed for 0.15 s and run for at most 0.35 s, two replicas. The runs have no video:
#: each replicate is fed the v and h of its run's [reduce] table. 0.35 s holds the whole fed
#: flow's impact and the deposit's static load (every DEM value of the comparison finite, alpha2
#: as after 0.5 s); a time step of 0.08 of the contact time keeps the largest overlap near 16 %
#: of a radius (0.04: 14 %; the blow-up limit is 25 %) at half the steps.
DEM_TABLE = """
[dem]
width_m = 0.04
feed_s = 0.15
duration_s = 0.35
time_step_fraction = 0.08
replicas = 2
"""
#: A replicate that costs little (one replica, 0.2 s: the flow has not reached the barrier) for
#: the tests of the stage's bookkeeping, not of the replicate's values.
CHEAP_DEM = dict(duration_s=0.2, replicas=1)


def digest(path):
    """sha256 of every dataset and every attribute outside /dem, by HDF5 path."""
    out = {}
    with h5py.File(path, "r") as h5:
        out["/"] = hashlib.sha256(repr(sorted((k, repr(v)) for k, v in h5.attrs.items())).encode()).hexdigest()

        def visit(name, obj):
            if name == "dem" or name.startswith("dem/"):
                return
            attrs = repr(sorted((k, repr(v)) for k, v in obj.attrs.items()))
            data = obj[()].tobytes() if isinstance(obj, h5py.Dataset) else b""
            out[name] = hashlib.sha256(attrs.encode() + data).hexdigest()
        h5.visititems(visit)
    return out


@pytest.fixture(scope="module")
def campaign(tmp_path_factory):
    root = tmp_path_factory.mktemp("dem_stage")
    camp, out = root / "campaign", root / "out"
    write_example_campaign(camp, runs=[*GOOD, BAD], video=False)  # v, h as [reduce] values
    with open(camp / "campaign.toml", "a") as f:
        f.write(DEM_TABLE)
    for run, (v, h) in APPROACH.items():
        with open(camp / run / "run.toml", "a") as f:
            f.write(f"\n[reduce]\nvelocity_m_s = {v}\ndepth_m = {h}\n")
    with open(camp / BAD / "run.toml", "a") as f:
        f.write("\n[dem]\nwidth_m = 0.03\n")  # fewer than 4 grains of 0.01 m across
    assert main(["ingest", str(camp), "--out", str(out)]) == 0
    assert main(["reduce", str(out)]) == 0
    before = {run: digest(out / "runs" / f"{run}.h5") for run in GOOD}
    return camp, out, before


@pytest.fixture(scope="module")
def first_dem(campaign):
    """The exit code of the first `pipeline dem OUT`."""
    return main(["dem", str(campaign[1])])


def test_dem_writes_the_replicates_and_the_comparison(campaign, first_dem, capsys):
    camp, out, before = campaign
    assert first_dem == 1  # the bad run failed, the others are done
    comparison = pd.read_csv(out / "comparison.csv", dtype={"run_id": str})
    good = comparison.set_index("run_id").loc[GOOD]
    for column in ("dem_froude", "dem_velocity_m_s", "dem_depth_m", "dem_f_peak_n_per_m", "dem_runup_m",
                   "dem_alpha2", "dem_H_energy", "dem_H_jump", "dem_n_particles", "dem_wall_s"):
        assert np.isfinite(good[column]).all(), column
    assert (good["dem_f_peak_n_per_m_vs_exp_rel_dev"].notna()).all()  # the experiment has F'_peak
    assert good["dem_H_energy"].to_numpy() == pytest.approx(1 + good["dem_froude"].to_numpy() ** 2 / 2)
    dem_results = pd.read_csv(out / "dem_results.csv", dtype={"run_id": str})
    assert list(dem_results.columns) == list(RESULTS_COLUMNS) + list(DEM_EXTRA_COLUMNS)
    assert sorted(dem_results.run_id) == sorted(GOOD)
    # the replicate is what was simulated: its grain size and slice, not the flume's
    assert dem_results.dem_d_max_m.to_numpy() == pytest.approx([0.01] * 2)
    check = dem_results.set_index("run_id").loc["I25-C06-chk"]
    assert check["b_over_dmax"] == 0 and bool(check["dem_periodic"]) and "dem_coarse_grained" not in check["flags"]
    # fed from the runs' [reduce] v and h (no video), two replicas with a spread
    results = pd.read_csv(out / "results.csv", dtype={"run_id": str}).set_index("run_id").loc[GOOD]
    by_run = dem_results.set_index("run_id").loc[GOOD]
    assert (by_run["dem_approach"] == "inflow").all() and (by_run["dem_approach_source"] == "values").all()
    assert by_run["dem_target_velocity_m_s"].to_numpy() == pytest.approx(results["velocity_m_s"].to_numpy())
    assert by_run["dem_target_depth_m"].to_numpy() == pytest.approx(results["depth_m"].to_numpy())
    assert (by_run["dem_replicas"] == 2).all() and (by_run["dem_p_peak_pa_spread"] > 0).all()


def test_a_bad_dem_value_fails_that_run_only_naming_file_and_field(campaign, first_dem):
    camp, out, before = campaign
    assert read_dem(out / "runs" / f"{BAD}.h5") is None
    with pytest.raises(Exception) as err:  # the same check the stage ran
        run_spec(out / "runs" / f"{BAD}.h5")
    assert str(err.value).startswith(f"{BAD}/run.toml: dem.width_m: ")
    assert all(read_dem(out / "runs" / f"{run}.h5") is not None for run in GOOD)


def test_writing_dem_leaves_the_experiment_untouched(campaign, first_dem):
    camp, out, before = campaign
    for run in GOOD:
        assert digest(out / "runs" / f"{run}.h5") == before[run]


def test_a_second_dem_is_skipped_and_force_redoes_it(campaign, first_dem, capsys):
    camp, out, before = campaign
    capsys.readouterr()
    comparison = (out / "comparison.csv").read_bytes()
    assert main(["dem", str(out)]) == 1  # the bad run fails again
    text = capsys.readouterr().out
    assert "dem: 0 done, 2 unchanged (skipped), 1 failed" in text
    assert "comparison.csv: unchanged" in text and (out / "comparison.csv").read_bytes() == comparison
    stamp = read_dem(out / "runs" / "I25-C06-chk.h5").attrs["dem_utc"]
    assert main(["dem", str(out), "--runs", "I25-C06-chk", "--force"]) == 0
    assert "dem: 1 done, 0 unchanged (skipped), 0 failed" in capsys.readouterr().out
    assert read_dem(out / "runs" / "I25-C06-chk.h5").attrs["dem_utc"] >= stamp


def test_dem_reads_back_as_written_also_through_a_task_runner(campaign, tmp_path):
    camp, out, before = campaign
    copy = tmp_path / "out"
    (copy / "runs").mkdir(parents=True)
    # the check dam's 4-grain slice (the slit dam's holds a whole slit period: 1.8x the grains)
    path = copy / "runs" / "I25-C06-chk.h5"
    shutil.copy(out / "runs" / "I25-C06-chk.h5", path)
    with h5py.File(path, "a") as h5:  # a cheap record: the flow has not reached the barrier
        manifest = json.loads(h5.attrs["manifest_json"])
        manifest["dem"].update(CHEAP_DEM)
        h5.attrs["manifest_json"] = json.dumps(manifest)
    kept = []

    def runner(func, specs, labels, on_done):  # pipeline.scaleout's serial map, keeping results
        return map_tasks(func, specs, labels=labels, on_done=lambda i, label, r: (kept.append(r), on_done(i, label, r)))

    outcomes = dem_campaign(copy, run_task=runner)
    assert [o.status for o in outcomes] == ["done"] and len(kept) == 1
    result = kept[0]
    run, reduced = reduce_replicate(manifest, result)
    back = read_dem(path)
    assert back.attrs["dem_fingerprint"] == run_spec(path)[1] and back.attrs["n_particles"] == result["n_particles"]
    assert back.attrs["config"] == result["config"] and back.attrs["geometry"] == result["geometry"]
    for name, channel in run.channels.items():
        assert np.array_equal(back.run.channels[name].values, channel.values)
        assert back.run.channels[name].meta == channel.meta and back.run.channels[name].t0_s == channel.t0_s
    for name in ("t_s", "front_x_m", "depth_station_m", "face_height_m", "passed_fraction"):
        assert np.array_equal(back.run.tracks[name], result["arrays"][name], equal_nan=True)
    assert np.array_equal(back.arrays["walls/forces_n"], result["arrays"]["wall_forces_n"])
    assert np.array_equal(back.arrays["deposit/final_x_m"], result["arrays"]["final_x_m"])
    assert np.array_equal(back.arrays["barrier/force_x_n"], result["arrays"]["barrier_force_x_n"])
    for key, value in reduced.values.items():
        stored = back.reduced[key]
        assert stored == value or (isinstance(value, float) and np.isnan(value) and np.isnan(stored)), key
    assert back.run.attrs["video"]["measurements"]["runup_m"] == run.attrs["video"]["measurements"]["runup_m"]
    assert (copy / "comparison.csv").is_file() and (copy / "dem_results.csv").is_file()


def test_a_bad_dem_value_in_a_manifest_fails_its_ingest_naming_the_field(tmp_path, capsys):
    from factory import write_csv_run

    camp = tmp_path / "campaign"
    for run_id in ("R1", "R2"):
        write_csv_run(camp, run_id)
    with open(camp / "R1" / "run.toml", "a") as f:
        f.write("\n[dem]\nscale = 0\n")
    assert main(["ingest", str(camp), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "R1/run.toml: dem.scale: 0 must be greater than 0" in err
    assert (tmp_path / "out" / "runs" / "R2.h5").is_file()


def test_a_scale_outside_0_1_is_a_usage_error(tmp_path):
    with pytest.raises(SystemExit) as err:
        main(["dem", str(tmp_path), "--scale", "0"])
    assert err.value.code == 2


def test_two_dask_workers_give_the_serial_replicates(campaign, first_dem, tmp_path):
    """`pipeline dem OUT --workers 2` (a LocalCluster on loopback) stores bit-identical
    replicates: every /dem dataset and the DEM values equal the serial run's."""
    camp, out, before = campaign
    copy = tmp_path / "out"
    (copy / "runs").mkdir(parents=True)
    for run in GOOD:
        shutil.copy(out / "runs" / f"{run}.h5", copy / "runs" / f"{run}.h5")
    assert main(["dem", str(copy), "--force", "--workers", "2"]) == 0
    for run in GOOD:
        serial, parallel = read_dem(out / "runs" / f"{run}.h5"), read_dem(copy / "runs" / f"{run}.h5")
        assert serial.arrays.keys() == parallel.arrays.keys()
        for name in serial.arrays:
            assert np.array_equal(serial.arrays[name], parallel.arrays[name], equal_nan=True), name
        for name, channel in serial.run.channels.items():
            assert np.array_equal(channel.values, parallel.run.channels[name].values), name
    columns = ["run_id", "velocity_m_s", "depth_m", "froude", "f_peak_n_per_m", "runup_m", "alpha2"]
    a = pd.read_csv(out / "dem_results.csv", dtype={"run_id": str}).set_index("run_id").loc[GOOD]
    b = pd.read_csv(copy / "dem_results.csv", dtype={"run_id": str}).set_index("run_id").loc[GOOD]
    pd.testing.assert_frame_equal(a[columns[1:]], b[columns[1:]])


def test_pipeline_run_with_dem_does_every_stage_then_nothing(campaign, first_dem, tmp_path, capsys):
    """`pipeline run CAMPAIGN --out OUT --dem` adds the replicate stage; a second run skips it."""
    camp, out, before = campaign
    small = tmp_path / "campaign"
    shutil.copytree(camp, small, ignore=shutil.ignore_patterns(BAD, GOOD[1]))
    with open(small / "I25-C06-chk" / "run.toml", "a") as f:  # the stages are the point, not the values
        f.write("\n[dem]\n" + "".join(f"{k} = {v}\n" for k, v in CHEAP_DEM.items()))
    target = tmp_path / "out"
    assert main(["run", str(small), "--out", str(target), "--dem"]) == 0
    text = capsys.readouterr().out
    assert "dem: 1 done" in text
    assert read_dem(target / "runs" / "I25-C06-chk.h5") is not None
    assert (target / "comparison.csv").is_file() and (target / "report" / "index.html").is_file()
    assert main(["run", str(small), "--out", str(target), "--dem"]) == 0
    assert "nothing to do" in capsys.readouterr().out


def test_workers_without_dem_is_a_usage_error(tmp_path, capsys):
    (tmp_path / "c").mkdir()
    assert main(["run", str(tmp_path / "c"), "--out", str(tmp_path / "o"), "--workers", "2"]) == 2
    assert "need --dem" in capsys.readouterr().err
