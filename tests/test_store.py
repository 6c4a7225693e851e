"""The per-run HDF5 file: round trip, plain-h5py readability, atomic replacement."""
import json
import os

import h5py
import numpy as np
import pytest

from pipeline.run import Run, Source
from pipeline.store import atomic_h5, read_run, remove_stale_temporaries, run_path, write_run


def _run():
    run = Run.from_arrays(
        "R1",
        {
            "P1": {"values": np.linspace(0, 1, 50), "kind": "barrier_pressure", "sample_rate_hz": 1000.0, "t0_s": -0.5,
                   "meta": {"height_m": 0.015, "gain": 1250.0, "log": "daq"}},
            "U1": {"values": [1.0, 2.0, 4.0], "kind": "pore_pressure", "time_s": [0.0, 0.3, 1.2]},
        },
        manifest={"run_id": "R1", "flume": {"width_m": 0.2}},
        flags=["no_video"],
    )
    run.manifest_text = 'run_id = "R1"\n'
    run.sources["daq"] = Source("daq", "daq.tdms", "ab" * 32, 123, 456, "tdms", "npTDMS 1.13.0", {"k": [1, 2]}, ["truncated"])
    run.attrs["input_fingerprint"] = "f" * 64
    return run


def test_round_trip(tmp_path):
    path = write_run(_run(), tmp_path)
    assert path == run_path(tmp_path, "R1") and path.is_file()
    back = read_run(path)
    assert back.run_id == "R1" and back.flags == ["no_video"]
    assert back.manifest == {"run_id": "R1", "flume": {"width_m": 0.2}}
    p1, u1 = back.channels["P1"], back.channels["U1"]
    assert np.array_equal(p1.values, np.linspace(0, 1, 50)) and p1.dt_s == pytest.approx(1e-3) and p1.t0_s == -0.5
    assert p1.unit == "Pa" and p1.meta["height_m"] == 0.015
    assert u1.dt_s is None and np.array_equal(u1.time_s, [0.0, 0.3, 1.2])
    assert back.sources["daq"].header == {"k": [1, 2]} and back.sources["daq"].flags == ["truncated"]
    assert back.attrs["input_fingerprint"] == "f" * 64


def test_readable_with_plain_h5py(tmp_path):
    path = write_run(_run(), tmp_path)
    with h5py.File(path, "r") as h5:
        p1 = h5["channels/P1"]
        assert p1.attrs["unit"] == "Pa" and p1.attrs["sample_rate_hz"] == pytest.approx(1000.0)
        assert p1.attrs["height_m"] == 0.015 and p1.attrs["log"] == "daq"
        assert h5["channels/P1/values"].dtype == np.float64
        assert h5["sources/daq"].attrs["sha256"] == "ab" * 32
        assert json.loads(h5.attrs["flags"]) == ["no_video"]
        assert h5.attrs["manifest_toml"] == 'run_id = "R1"\n'
        assert "package_version" in h5.attrs


def test_failed_write_keeps_the_earlier_file_and_leaves_no_temporary(tmp_path):
    path = write_run(_run(), tmp_path)
    before = path.read_bytes()
    with pytest.raises(RuntimeError), atomic_h5(path) as h5:
        h5.create_dataset("x", data=np.arange(10))
        raise RuntimeError("crash mid-write")
    assert path.read_bytes() == before
    assert sorted(p.name for p in path.parent.iterdir()) == ["R1.h5"]


def test_append_mode_adds_to_a_copy(tmp_path):
    path = write_run(_run(), tmp_path)
    with atomic_h5(path, mode="a") as h5:
        h5.create_group("reduced").attrs["alpha1"] = 1.5
    with h5py.File(path) as h5:
        assert h5["reduced"].attrs["alpha1"] == 1.5 and "channels/P1/values" in h5


def test_stale_temporaries_of_dead_writers_are_removed(tmp_path):
    runs = tmp_path / "runs"
    runs.mkdir()
    dead, live = runs / ".R1.h5.tmp-999999", runs / f".R2.h5.tmp-{os.getpid()}"
    dead.write_bytes(b"half")
    live.write_bytes(b"busy")
    assert remove_stale_temporaries(runs, alive=lambda pid: pid == os.getpid()) == [dead]
    assert not dead.exists() and live.exists()


def test_every_group_round_trips(tmp_path):
    """The groups of docs/run_file.md that ingest and reduce write, written and read back:
    the root attributes, channels (uniform and irregular), sources, tracks with their
    measurements, and /reduced with values of every kind through the one attribute codec."""
    from pipeline.reduce.reduction import ReducedRun
    from pipeline.reduce.results import write_reduced
    from pipeline.store import (
        attr_value,
        group_names,
        read_reduced,
        read_reduced_series,
        read_run_header,
    )

    run = _run()
    run.attrs["video"] = {"measurements": {"velocity_m_s": 2.5}, "flags": ["clock_unsynced"]}
    run.attrs["campaign_dir"] = "/lab/campaign"
    run.tracks = {"t_s": np.array([0.0, 0.01, 0.02]), "front_x_m": np.array([1.0, 1.1, np.nan])}
    path = write_run(run, tmp_path)
    back = read_run(path)
    assert back.attrs["video"] == run.attrs["video"] and back.attrs["campaign_dir"] == "/lab/campaign"
    assert back.tracks.keys() == run.tracks.keys()
    assert all(np.array_equal(back.tracks[k], run.tracks[k], equal_nan=True) for k in run.tracks)
    fingerprint, manifest, text, flags = read_run_header(path)
    assert (fingerprint, manifest, text, flags) == ("f" * 64, run.manifest, run.manifest_text, run.flags)

    reduced = ReducedRun("R1")
    reduced.values.update(velocity_m_s=2.5, n_barrier_sensors=3, p_peak_sensor="P1", shock_depth_m=None,
                          clock_synced=True, froude=np.float64(4.2))
    reduced.flags.append("no_video")
    reduced.details["barrier_sensors"] = {"P1": {"cutoff_hz": 200.0}}
    reduced.datasets["time_s"] = np.linspace(0.0, 1.0, 11)
    reduced.datasets["force_per_width_n_per_m"] = np.arange(11.0)
    write_reduced(path, reduced, "r" * 64)
    stored = read_reduced(path)
    assert stored["velocity_m_s"] == 2.5 and stored["n_barrier_sensors"] == 3 and stored["p_peak_sensor"] == "P1"
    assert np.isnan(stored["shock_depth_m"]) and stored["clock_synced"] == 1 and stored["froude"] == 4.2
    assert stored["flags"] == ["no_video"] and stored["details"] == {"barrier_sensors": {"P1": {"cutoff_hz": 200.0}}}
    assert stored["reduce_fingerprint"] == "r" * 64
    series = read_reduced_series(path, ("time_s", "force_per_width_n_per_m", "absent"))
    assert series.keys() == {"time_s", "force_per_width_n_per_m"}
    assert np.array_equal(series["force_per_width_n_per_m"], np.arange(11.0))
    assert group_names(path) == {"channels", "sources", "tracks", "reduced"}
    assert read_run(path).channels.keys() == run.channels.keys()  # the experiment's groups kept
    # the codec: None is NaN everywhere (not the text "null"), containers are JSON text
    assert np.isnan(attr_value(None)) and attr_value({"b": 1, "a": [2]}) == '{"a": [2], "b": 1}'


def test_the_replicate_is_stored_as_a_run_group(tmp_path):
    """/dem holds the replica as the root holds the experiment (one writer and reader of a Run
    group), beside the replicate's own records; the experiment's groups are kept."""
    import h5py

    from pipeline.reduce.reduction import ReducedRun
    from pipeline.store import TRACKS, read_dem, write_dem
    from pipeline.store.run_file import read_run_group

    path = write_run(_run(), tmp_path)
    replica = _run()
    replica.manifest = {"run_id": "R1", "source": "dem"}
    replica.flags = ["dem_density_assumed"]
    replica.attrs["video"] = {"measurements": {"velocity_m_s": 2.1}}
    n = 5
    replica.tracks = {name: np.linspace(0.0, 1.0, n) + i for i, name in enumerate(TRACKS)}
    arrays = {"t_s": np.linspace(0, 1, n), "barrier_force_x_n": np.ones(n), "wall_forces_n": np.zeros((n, 2, 3)),
              "final_x_m": np.zeros((4, 3)), "radius_m": np.full(4, 0.002)}
    result = {"arrays": arrays, "config": {}, "geometry": {"barrier_solid_width_m": 0.1},
              "layout": {"barrier_walls": []}, "wall_names": ["a", "b"],
              **{k: 1.0 for k in ("n_particles", "mass_kg", "dt_s", "dt_limit_s", "contact_time_s", "record_dt_s",
                                  "snapshots", "simulated_s", "settle_s", "wall_s", "n_steps", "max_overlap",
                                  "threads")}, "stopped_early": False, "stop_reason": ""}
    write_dem(path, result, replica, ReducedRun("R1"), "d" * 64)
    record = read_dem(path)
    back = record.run
    assert back.channels.keys() == replica.channels.keys()
    assert all(np.array_equal(back.channels[k].values, replica.channels[k].values) for k in replica.channels)
    assert back.tracks.keys() == set(TRACKS)
    assert all(np.array_equal(back.tracks[k], replica.tracks[k]) for k in TRACKS)
    assert (back.flags, back.manifest, back.attrs) == (replica.flags, replica.manifest, replica.attrs)
    assert record.attrs["dem_fingerprint"] == "d" * 64 and record.attrs["wall_names"] == ["a", "b"]
    with h5py.File(path, "r") as h5:  # the same reader as the experiment's root
        assert read_run_group(h5["dem"], "R1", exclude=tuple(record.attrs)).channels.keys() == back.channels.keys()
        assert {"channels", "sources", "tracks"} <= set(h5["dem"]) and {"channels", "sources"} <= set(h5)
    assert read_run(path).channels.keys() == _run().channels.keys()  # the experiment kept
