"""The run file ``OUT/runs/<run_id>.h5`` (format ``flume-run-h5/1``, docs/run_file.md): the only
package that reads or writes HDF5.

- :mod:`~pipeline.store.run_file`: the file, its root, ``/channels``, ``/sources`` and
  ``/tracks``; atomic writes; the attribute codec.
- :mod:`~pipeline.store.reduced`: ``/reduced`` and a replicate's ``/dem/reduced``.
- :mod:`~pipeline.store.dem`: ``/dem``, the DEM replicate.
"""
from pipeline.store.dem import DEM_GROUP, TRACKS, DemRecord, dem_fingerprint_of, read_dem, write_dem
from pipeline.store.reduced import (
    REDUCED_GROUP,
    read_reduced,
    read_reduced_series,
    reduced_attrs,
    stored_reduce_fingerprint,
    write_reduced_group,
)
from pipeline.store.run_file import (
    FORMAT,
    atomic_h5,
    attr_text,
    attr_value,
    check_writable,
    group_names,
    json_default,
    read_channels,
    read_fingerprint,
    read_run,
    read_run_header,
    read_tracks,
    remove_stale_temporaries,
    run_path,
    stored_fingerprint,
    write_channels,
    write_run,
)

__all__ = [
    "DEM_GROUP", "FORMAT", "REDUCED_GROUP", "TRACKS", "DemRecord", "atomic_h5", "attr_text", "attr_value",
    "check_writable", "dem_fingerprint_of", "group_names", "json_default", "read_channels", "read_dem",
    "read_fingerprint", "read_reduced", "read_reduced_series", "read_run", "read_run_header", "read_tracks",
    "reduced_attrs",
    "remove_stale_temporaries", "run_path", "stored_fingerprint", "stored_reduce_fingerprint",
    "write_channels", "write_dem", "write_reduced_group", "write_run",
]
