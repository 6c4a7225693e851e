"""DEM replicate of each flume run (docs/dem_replicate.md).

Modules, in the order data flows through them:

* :mod:`~pipeline.replicate.config`: the ``[dem]`` table: defaults, validation, resolution.
* :mod:`~pipeline.replicate.inflow`: the run's measured approach flow, fed through an inlet.
* :mod:`~pipeline.replicate.scene`: manifest + config -> ``dem.Scene`` + sensor layout (pure).
* :mod:`~pipeline.replicate.sensors`: virtual sensors read from the live DEM state (numerics).
* :mod:`~pipeline.replicate.replica`: settle, release, simulate (the picklable
  :func:`replicate_task`), and the replicate as a :class:`pipeline.run.Run` reduced by
  :func:`pipeline.reduce.reduction.reduce_run`.
* :mod:`pipeline.analytical.verdict` (used here): replicas' mean and spread, the approach match, verdicts.
* ``/dem`` in the run's HDF5 file is written and read by :mod:`pipeline.store.dem`.
* :mod:`~pipeline.replicate.stage`: ``pipeline dem OUT``: incremental, per-run isolation,
  ``OUT/dem_results.csv`` and ``OUT/comparison.csv``.
"""
from pipeline.replicate.config import DemConfig, dem_config
from pipeline.replicate.replica import reduce_replicate, replica_run, replicate, replicate_task
from pipeline.replicate.scene import ReplicaScene, SensorLayout, build_scene
from pipeline.replicate.stage import dem_campaign, write_dem_tables
from pipeline.store import read_dem, write_dem

__all__ = ["DemConfig", "ReplicaScene", "SensorLayout", "build_scene", "dem_campaign", "dem_config",
           "read_dem", "reduce_replicate", "replica_run", "replicate", "replicate_task", "write_dem",
           "write_dem_tables"]
