"""DEM studies under the analytical model's own assumptions (docs/dem_studies.md).

* :mod:`~pipeline.studies.runup_scene`: the steady-inflow runup scene (horizontal frictionless
  bed, a lateral periodic slice of one slit period, a conveyor inflow at a set depth and Froude
  number) with its measurement stations;
* :mod:`~pipeline.studies.measure`: the station recorder (a ``dem.simulate`` monitor) and the
  rules that turn its series into h0, u0, h1, face runup, shock speed and F'_peak;
* :mod:`~pipeline.studies.sweep`: the (Fr, B) runup sweep, the fit of alpha_u of eq. 5 on it and
  the map of where the model stays within the reference paper's deviation
  (:data:`pipeline.paper.DEVIATION`) of the DEM; ``OUT/dem_sweep.csv``;
* :mod:`~pipeline.studies.convergence`: error against wall time over time steps and particle
  scales (work-precision); ``OUT/dem_work_precision.csv``.

Definitions and how to read the outputs: ``docs/dem_studies.md``.
"""
from pipeline.studies.measure import RunupMeasurement, StationRecorder, StationSeries, measure_runup
from pipeline.studies.runup_scene import GrainMaterial, RunupScene, RunupSpec, build_runup_scene

__all__ = ["GrainMaterial", "RunupMeasurement", "RunupScene", "RunupSpec", "StationRecorder",
           "StationSeries", "build_runup_scene", "measure_runup"]
