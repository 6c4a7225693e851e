"""The trigger step of a record: the edge of the gate-opening signal that sets t = 0.

Used by ingest (the DAQ's trigger channel, :mod:`pipeline.ingest.calibrate`) and by the video
clock (a trigger LED's brightness, :mod:`pipeline.video.sync`), so both find the step by one rule.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class TriggerStep:
    """Where a trigger record steps: a fractional sample index and the two levels."""

    index: float
    low_v: float
    high_v: float
    rising: bool

    def time_s(self, t0_s: float, dt_s: float | None, time_s: np.ndarray | None) -> float:
        """The step's time on a channel's time base, s."""
        if time_s is None:
            return t0_s + self.index * dt_s
        return float(np.interp(self.index, np.arange(len(time_s)), time_s))


#: samples a step must hold past the mid level (debounces noise spikes)
STEP_HOLD_SAMPLES = 5
#: the levels are estimated from at most this many evenly spaced samples
LEVEL_SAMPLES = 200_000


def find_trigger_step(values: np.ndarray, min_step: float = 0.5) -> TriggerStep | None:
    """The first clean step of a trigger record.

    The two levels are the 2nd and 98th percentiles (of an evenly spaced subsample on long
    records); the step is the first crossing of their mean after which the signal stays on the
    far side for ``STEP_HOLD_SAMPLES`` samples, its position interpolated linearly between
    the two samples around it. Samples that are not finite (an empty cell, a dropped read) are
    interpolated from their neighbours first, so that one of them neither hides the step (NaN
    percentiles) nor moves it.

    Parameters
    ----------
    values : ndarray, V
    min_step : float, V
        Smallest level difference that counts as a step.

    Returns
    -------
    TriggerStep or None
        ``None`` when the record holds no step.
    """
    values = interpolate_non_finite(np.asarray(values, dtype=float))
    n = len(values)
    if n < 2 * STEP_HOLD_SAMPLES or not np.isfinite(values).all():
        return None
    low, high = np.percentile(values[:: max(1, n // LEVEL_SAMPLES)], [2.0, 98.0])
    if not high - low >= min_step:
        return None
    mid = 0.5 * (low + high)
    # the level the record starts at gives the step's direction (active-high or active-low)
    rising = bool(np.median(values[: max(5, n // 100)]) < mid)
    past = values > mid if rising else values < mid
    for i in np.flatnonzero(past[1:] & ~past[:-1]) + 1:  # every crossing, in order
        if past[i : i + STEP_HOLD_SAMPLES].all():
            v0, v1 = values[i - 1], values[i]
            return TriggerStep(index=float(i - 1 + (mid - v0) / (v1 - v0)), low_v=float(low), high_v=float(high), rising=rising)
    return None


def interpolate_non_finite(values: np.ndarray, x: np.ndarray | None = None) -> np.ndarray:
    """``values`` with every non-finite sample replaced by linear interpolation between the
    finite samples around it (over ``x``, default the sample index; the nearest finite value
    at either end); the array itself when all are finite or none is."""
    bad = ~np.isfinite(values)
    if not bad.any() or bad.all():
        return values
    x = np.arange(len(values), dtype=float) if x is None else x
    out = values.copy()
    out[bad] = np.interp(x[bad], x[~bad], values[~bad])
    return out
