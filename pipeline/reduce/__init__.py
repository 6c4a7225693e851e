"""Reduction: calibrated, aligned run records -> P_peak, F'_peak, v, h, rho, Fr, alpha1, alpha2,
runup and their standard uncertainties (README, Commands and Reduction).

Modules, numerics apart from I/O:

- :mod:`pipeline.reduce.signal`: zero-phase low-pass filter, NaN gaps, pre-trigger noise.
- :mod:`pipeline.reduce.impact`: arrival, frontal peak, pressure profile and F'(t), static
  load, pore-pressure ratio (arrays in, numbers out).
- :mod:`pipeline.reduce.flow`: v, h, runup, shock depth, rho, Fr, B, b/Dmax from the video
  measurements, the manifest and the ``[reduce]`` overrides.
- :mod:`pipeline.reduce.uncertainty`: linear propagation to alpha1, alpha2, Fr and ratios.
- :mod:`pipeline.reduce.reduction`: one run in memory -> its reduced values (``ReducedRun``).
- :mod:`pipeline.reduce.results`: the ``/reduced`` group and ``OUT/results.csv`` (contract).
- :mod:`pipeline.reduce.campaign_view`: the tables behind the reference paper's Fig. 3.
- :mod:`pipeline.reduce.stage`: ``pipeline reduce OUT``, incremental, one run at a time.
"""
