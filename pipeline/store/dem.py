"""``/dem`` in a run's HDF5 file: the replicate, written atomically beside the experiment, and read
back. Plain h5py, no pickles, JSON text for nested metadata (as :mod:`pipeline.store.run_file`).

Layout (format ``flume-dem/1``). ``/dem`` is a Run group, written and read by the same
functions as the file's root (:func:`pipeline.store.run_file.write_run_group`): the replica
(its channels, tracks, flags, manifest and video measurements) is a :class:`~pipeline.run.Run`
like the experiment, plus the replicate's own records::

    /dem                 the Run's attrs: flags (JSON), manifest_toml, manifest_json (the
                                replica's manifest), video (JSON: the measurements from the DEM
                                tracks); the replicate's: format, dem_fingerprint,
                                package_version, dem_utc, config (JSON: the [dem] settings in
                                effect), geometry (JSON: grain size, widths, open fraction,
                                b/Dmax, frictions, lambda), layout (JSON: the virtual sensors),
                                wall_names (JSON), replicas (JSON: every replica's seed, values,
                                cost and approach match; mean, spread; the measured approach
                                flow), n_particles, mass_kg, dt_s, dt_limit_s, contact_time_s,
                                record_dt_s, snapshots, simulated_s, settle_s, wall_s, n_steps,
                                max_overlap, threads, stopped_early, stop_reason
    /dem/channels/<sensor>   as /channels: values (Pa); attrs kind, unit, sample_rate_hz, dt_s,
                             t0_s, meta (JSON), height_m or x_m
    /dem/sources         as /sources (empty: a replica reads no raw file)
    /dem/tracks          as /tracks: t_s, front_x_m, depth_station_m, face_height_m,
                         bulk_density_station_kg_m3, passed_fraction, kinetic_energy_j,
                         barrier_force_x_sampled_n (the virtual sensors' records); attrs: the
                         video measurements
    /dem/barrier         t_s, force_x_n (x-force on the barrier walls, averaged over each record
                         interval), force_per_width_n_per_m (the same over the barrier's solid
                         width: the check of F'); attrs solid_width_m, walls (JSON)
    /dem/walls           forces_n (records, walls, 3), every wall's force, order of /dem wall_names
    /dem/deposit         final_x_m (n, 3), radius_m (n,): the grains at the end
    /dem/reduced         the replicate's reduction, written and read as /reduced
                         (:func:`pipeline.reduce.results.write_reduced_group`)

Writing replaces ``/dem`` as a whole through :func:`pipeline.store.run_file.atomic_h5` (``mode="a"``: a
copy of the file with the new group, renamed over it), so the experiment's groups are never at
risk and a crash leaves the previous file.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import h5py
import numpy as np

from pipeline import __version__
from pipeline.run import Run
from pipeline.store.reduced import reduced_attrs, write_reduced_group
from pipeline.store.run_file import (
    atomic_h5,
    attr_text,
    attr_value,
    json_default,
    read_run_group,
    stored_fingerprint,
    write_run_group,
)

DEM_GROUP = "dem"
DEM_FORMAT = "flume-dem/1"
#: The virtual sensors' records stored in /dem/tracks (the replicate's sensors record them).
TRACKS = ("t_s", "front_x_m", "depth_station_m", "face_height_m", "bulk_density_station_kg_m3",
          "passed_fraction", "kinetic_energy_j", "barrier_force_x_sampled_n")
#: Scalar run figures of a replicate result stored as /dem attributes.
FIGURES = ("n_particles", "mass_kg", "dt_s", "dt_limit_s", "contact_time_s", "record_dt_s", "snapshots",
           "simulated_s", "settle_s", "wall_s", "n_steps", "max_overlap", "threads",
           "stopped_early", "stop_reason")
_JSON_ATTRS = ("flags", "config", "geometry", "layout", "video", "wall_names", "manifest_json", "replicas")
#: The replicate's own /dem attributes (the others are the replica Run's).
_OWN_ATTRS = ("format", "dem_fingerprint", "package_version", "dem_utc", *FIGURES, "config", "geometry",
              "layout", "wall_names", "replicas")


def _dumps(value: Any) -> str:
    return json.dumps(value, sort_keys=True, default=json_default)


def write_dem(path: Path, result: dict[str, Any], run: Run, reduced, fingerprint: str,
              replicas: dict[str, Any] | None = None, *, rules: dict | None = None,
              rule_codes: dict | None = None) -> None:
    """Replace ``/dem`` of a run file with a replicate (module docstring layout), atomically.

    Parameters
    ----------
    path : Path
        The run file ``OUT/runs/<run_id>.h5``.
    result : dict
        :func:`pipeline.replicate.replica.replicate`'s result.
    run : Run
        The replica (:func:`pipeline.replicate.replica.replica_run`), stored as a Run group;
        its tracks must be :data:`TRACKS`.
    reduced : pipeline.reduce.reduction.ReducedRun
        Its reduction, stored as ``/dem/reduced`` with the reduction's ``rules`` and
        ``rule_codes`` (as ``/reduced``).
    fingerprint : str
        The stage's fingerprint of the inputs (:func:`pipeline.replicate.stage.dem_fingerprint`).
    replicas : dict, optional
        Every replica's values, their mean and spread and the approach match
        (:func:`pipeline.replicate.stage.replicas_record`); ``result`` is the first replica's.
    """
    arrays = result["arrays"]
    if sorted(run.tracks) != sorted(TRACKS):
        raise ValueError(f"a replica's tracks are {TRACKS}, not {tuple(run.tracks)}")
    with atomic_h5(path, mode="a") as h5:
        if DEM_GROUP in h5:
            del h5[DEM_GROUP]
        group = h5.create_group(DEM_GROUP, track_order=True)
        write_run_group(group, run)  # as the experiment: channels, sources, tracks, flags, manifest, video
        group.attrs["format"] = DEM_FORMAT
        group.attrs["dem_fingerprint"] = fingerprint
        group.attrs["package_version"] = __version__
        group.attrs["dem_utc"] = datetime.now(UTC).isoformat(timespec="seconds")
        for key in FIGURES:
            group.attrs[key] = attr_value(result[key])
        group.attrs["config"] = _dumps(result["config"])
        group.attrs["geometry"] = _dumps(result["geometry"])
        group.attrs["layout"] = _dumps(result["layout"])
        group.attrs["wall_names"] = _dumps(result["wall_names"])
        group.attrs["replicas"] = _dumps(replicas or {})

        barrier = group.create_group("barrier")
        solid = float(result["geometry"]["barrier_solid_width_m"])
        barrier.create_dataset("t_s", data=np.asarray(arrays["t_s"], dtype=float))
        barrier.create_dataset("force_x_n", data=np.asarray(arrays["barrier_force_x_n"], dtype=float))
        barrier.create_dataset("force_per_width_n_per_m", data=np.asarray(arrays["barrier_force_x_n"]) / solid)
        barrier.attrs["solid_width_m"] = solid
        barrier.attrs["walls"] = _dumps(result["layout"]["barrier_walls"])
        group.create_group("walls").create_dataset("forces_n", data=np.asarray(arrays["wall_forces_n"], dtype=float))
        deposit = group.create_group("deposit")
        deposit.create_dataset("final_x_m", data=np.asarray(arrays["final_x_m"], dtype=float))
        deposit.create_dataset("radius_m", data=np.asarray(arrays["radius_m"], dtype=float))

        write_reduced_group(group.create_group("reduced", track_order=True), reduced, rules=rules,
                            rule_codes=rule_codes)


@dataclass
class DemRecord:
    """``/dem`` of a run file, read back.

    Attributes
    ----------
    attrs : dict
        The /dem attributes, JSON ones parsed (``config``, ``geometry``, ``layout``, ``flags``,
        ``video``, ``wall_names``, ``manifest_json``).
    run : Run
        The replica: its channels, tracks (``/dem/tracks``), manifest and ``attrs["video"]``.
    reduced : dict
        ``/dem/reduced`` attributes (``flags``, ``options``, ``details`` parsed).
    arrays : dict of str to ndarray
        ``barrier/...``, ``walls/forces_n``, ``deposit/...`` and ``reduced/<dataset>``.
    """

    attrs: dict[str, Any]
    run: Run
    reduced: dict[str, Any]
    arrays: dict[str, np.ndarray] = field(default_factory=dict)


def read_dem(path: Path) -> DemRecord | None:
    """``/dem`` of a run file, or None when it has none or cannot be read."""
    try:
        with h5py.File(path, "r") as h5:
            if DEM_GROUP not in h5:
                return None
            group = h5[DEM_GROUP]
            attrs = {k: attr_text(v) for k, v in group.attrs.items()}
            for key in _JSON_ATTRS:
                if isinstance(attrs.get(key), str):
                    attrs[key] = json.loads(attrs[key])
            run = read_run_group(group, path.stem, exclude=_OWN_ATTRS)
            arrays: dict[str, np.ndarray] = {}
            for sub_name in ("barrier", "walls", "deposit"):
                for name, ds in group[sub_name].items():
                    arrays[f"{sub_name}/{name}"] = ds[()]
            reduced = reduced_attrs(group["reduced"])
            group["reduced"].visititems(
                lambda name, obj: arrays.__setitem__(f"reduced/{name}", obj[()]) if isinstance(obj, h5py.Dataset) else None)
    except (OSError, KeyError, ValueError):
        return None
    return DemRecord(attrs=attrs, run=run, reduced=reduced, arrays=arrays)


def dem_fingerprint_of(path: Path) -> str | None:
    """The stored /dem fingerprint of a run file, or None."""
    return stored_fingerprint(path, DEM_GROUP, "dem_fingerprint")
