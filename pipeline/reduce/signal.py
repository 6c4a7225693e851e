"""Signal conditioning of the sensor records: NaN gaps, isolated spikes, zero-phase low-pass, pre-trigger noise.

Numerics only: arrays in, arrays out, no I/O.

Rules:

* **Low-pass**: a Butterworth filter of order :data:`FILTER_ORDER`, applied forward and
  backward (:func:`scipy.signal.sosfiltfilt`: zero phase, so peaks are not delayed). The cutoff
  is the ``[reduce] lowpass_hz`` of the run when given, else :func:`default_cutoff_hz`
  ``min(rate / 5, 1000 Hz)``. Why these numbers: the example's frontal spikes rise in
  3-5 ms and are 4-7 ms wide at half height; with a 4000-5000 Hz DAQ a 800-1000 Hz cutoff
  changes their peak by < 0.1 %, 500 Hz by up to 0.3 % and 300 Hz by +1.5 % (the filter's
  overshoot), while it removes 60-70 % of the white noise's standard deviation.
* **NaN samples** (dropped-out DAQ samples) are filled by linear interpolation in time
  before filtering (the nearest valid value at the record's ends) and counted; the caller
  flags ``nan_samples``. A channel with fewer than :data:`MIN_VALID_SAMPLES` finite samples
  is not usable.
* **Isolated spikes** (:func:`isolated_spikes`; DAQ glitches, a bit error, an electrical
  pick-up): a physical load reaches the record through the sensor's bandwidth, well below the
  sampling rate (the low-pass above assumes no more than rate/5), so every peak it makes is
  seen by more than one sample. A sample is an isolated spike when it departs from both its
  neighbours, in the same direction, by more than :data:`SPIKE_SIGMAS` robust sigmas of the
  record's sample-to-sample noise and by more than :data:`SPIKE_NEIGHBOUR_RATIO` times every
  change among its neighbours (the two neighbours' difference and the smaller of their steps
  to the samples beyond): the neighbours agree and the sample alone does not. The top of a peak a few
  samples wide changes from sample to sample about as much as its flanks do and is kept; a
  peak two samples wide or more is kept whatever its height. A spike is replaced by the
  interpolation of its neighbours before filtering (so neither the raw nor the filtered
  record, nor P_peak, F'_peak or the static load, carries it) and counted; the caller flags
  ``spikes_removed``. Replacement repeats (at most :data:`SPIKE_PASSES` passes) so spikes two
  samples apart are found too.
* **Irregularly sampled** channels (explicit time stamps) are not filtered: the filter needs
  a constant rate. The caller flags ``irregular_sampling``.
* **Noise**: the standard deviation of the (filtered) record before the trigger, t < 0, when
  at least :data:`MIN_NOISE_SAMPLES` samples lie there; else the first 5 % of the record. It is
  estimated robustly, as 1.4826 x the median absolute deviation from the median (Rousseeuw &
  Croux 1993): the standard deviation for Gaussian noise, but a glitch the spike rule lets
  through (two or three samples wide) or a step in the window cannot inflate it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal as sps

#: Butterworth order of the low-pass (applied twice by sosfiltfilt: effective order 8).
FILTER_ORDER = 4
#: Default cutoff: this fraction of the sampling rate ...
DEFAULT_CUTOFF_FRACTION = 0.2
#: ... but at most this, Hz (see the module docstring for why).
DEFAULT_CUTOFF_MAX_HZ = 1000.0
#: Fewer finite samples than this and a channel is not used.
MIN_VALID_SAMPLES = 16
#: Fewer pre-trigger samples than this and the noise comes from the record's first 5 %.
MIN_NOISE_SAMPLES = 32
#: An isolated spike departs from both neighbours by more than this many robust sigmas ...
SPIKE_SIGMAS = 8.0
#: ... and by more than this many times any change among its neighbours (module docstring).
SPIKE_NEIGHBOUR_RATIO = 4.0
#: Passes of spike detection and replacement.
SPIKE_PASSES = 3


@dataclass
class Conditioned:
    """A sensor record after conditioning.

    Attributes
    ----------
    t : ndarray, s
        Sample times.
    raw : ndarray
        The calibrated values as stored, NaN samples filled (same unit as the channel).
    filtered : ndarray
        ``raw`` low-passed; equal to ``raw`` when not filtered.
    cutoff_hz : float, Hz
        The cutoff used; NaN when not filtered.
    noise : float
        Standard deviation of ``filtered`` in the noise window (channel unit).
    noise_raw : float
        The same for ``raw``.
    nan_samples : int
        How many samples were NaN (and filled).
    nan_mask : ndarray of bool
        Where they were.
    filtered_ok : bool
        False when the channel is irregularly sampled (not filtered).
    spike_samples : int
        How many isolated spikes were replaced (:func:`isolated_spikes`).
    spike_mask : ndarray of bool
        Where they were.
    """

    t: np.ndarray
    raw: np.ndarray
    filtered: np.ndarray
    cutoff_hz: float
    noise: float
    noise_raw: float
    nan_samples: int
    nan_mask: np.ndarray
    filtered_ok: bool
    spike_samples: int = 0
    spike_mask: np.ndarray | None = None


def default_cutoff_hz(sample_rate_hz: float) -> float:
    """The default low-pass cutoff, Hz: ``min(rate / 5, 1000 Hz)`` (module docstring).

    Parameters
    ----------
    sample_rate_hz : float, Hz

    Returns
    -------
    float, Hz
    """
    return min(DEFAULT_CUTOFF_FRACTION * sample_rate_hz, DEFAULT_CUTOFF_MAX_HZ)


def fill_nan(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Fill NaN (and inf) samples by linear interpolation in time.

    Parameters
    ----------
    t : ndarray, s
    values : ndarray

    Returns
    -------
    filled : ndarray
        A copy with every non-finite sample replaced (by the nearest finite value beyond the
        first or last finite sample).
    mask : ndarray of bool
        True where a sample was replaced.

    Raises
    ------
    ValueError
        If fewer than :data:`MIN_VALID_SAMPLES` samples are finite.
    """
    values = np.asarray(values, dtype=float)
    mask = ~np.isfinite(values)
    if int((~mask).sum()) < MIN_VALID_SAMPLES:
        raise ValueError(f"only {int((~mask).sum())} finite samples (at least {MIN_VALID_SAMPLES} needed)")
    if not mask.any():
        return values.copy(), mask
    filled = values.copy()
    filled[mask] = np.interp(t[mask], t[~mask], values[~mask])
    return filled, mask


def isolated_spikes(values: np.ndarray) -> np.ndarray:
    """Where a finite record has isolated spikes (module docstring rule), one pass.

    Parameters
    ----------
    values : ndarray
        Finite samples, uniformly or irregularly spaced (the rule looks at neighbours only).

    Returns
    -------
    ndarray of bool
        True at every isolated spike.
    """
    x = np.asarray(values, dtype=float)
    n = len(x)
    if n < 3:
        return np.zeros(n, dtype=bool)
    pad = np.concatenate(([np.nan, np.nan], x, [np.nan, np.nan]))
    left2, left, right, right2 = pad[:-4], pad[1:-3], pad[3:-1], pad[4:]
    with np.errstate(invalid="ignore"):
        up = np.fmin(x - left, x - right)  # NaN-aware: a record's end has one neighbour
        down = np.fmin(left - x, right - x)
        departure = np.fmax(up, down)
        # the neighbours' difference, and the smaller of their steps outwards (the larger may
        # be another spike's)
        agreement = np.fmax(np.abs(right - left), np.fmin(np.abs(left - left2), np.abs(right2 - right)))
    agreement = np.nan_to_num(agreement, nan=0.0)
    # the sample-to-sample noise from the second difference (var 1.5 sigma^2 for white noise),
    # by its median absolute deviation: the spikes themselves and a few-ms peak do not move it;
    # at least the record's resolution (its smallest step), so a noise-free log's last digit
    # does not count
    second = x[1:-1] - 0.5 * (x[:-2] + x[2:])
    sigma = 1.4826 * float(np.median(np.abs(second - np.median(second)))) / np.sqrt(1.5)
    steps = np.abs(np.diff(x))
    steps = steps[steps > 0]
    sigma = max(sigma, float(steps.min()) if steps.size else 0.0)
    with np.errstate(invalid="ignore"):
        return (departure > SPIKE_SIGMAS * sigma) & (departure > SPIKE_NEIGHBOUR_RATIO * agreement)


def remove_spikes(t: np.ndarray, values: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Isolated spikes replaced by the interpolation of their neighbours in time.

    Returns
    -------
    cleaned : ndarray
    mask : ndarray of bool
        True where a sample was replaced.
    """
    cleaned = np.asarray(values, dtype=float).copy()
    mask = np.zeros(len(cleaned), dtype=bool)
    for _ in range(SPIKE_PASSES):
        found = isolated_spikes(cleaned) & ~mask
        if not found.any():
            break
        mask |= found
        cleaned[mask] = np.interp(t[mask], t[~mask], cleaned[~mask])
    return cleaned, mask


def lowpass(values: np.ndarray, sample_rate_hz: float, cutoff_hz: float) -> np.ndarray:
    """Zero-phase Butterworth low-pass (order :data:`FILTER_ORDER`, forward and backward).

    Parameters
    ----------
    values : ndarray
        Uniformly sampled, finite.
    sample_rate_hz : float, Hz
    cutoff_hz : float, Hz
        -3 dB frequency of each pass; must lie below the Nyquist frequency.

    Returns
    -------
    ndarray
        Same shape and unit. Records too short for the filter's padding are returned as is.

    Raises
    ------
    ValueError
        If the cutoff is not in (0, rate/2).
    """
    nyquist = 0.5 * sample_rate_hz
    if not 0.0 < cutoff_hz < nyquist:
        raise ValueError(f"cutoff {cutoff_hz:g} Hz is not between 0 and the Nyquist frequency {nyquist:g} Hz")
    sos = sps.butter(FILTER_ORDER, cutoff_hz, btype="low", fs=sample_rate_hz, output="sos")
    padlen = 3 * (2 * len(sos) + 1)  # sosfiltfilt's default padding
    if len(values) <= padlen:
        return np.asarray(values, dtype=float).copy()
    return sps.sosfiltfilt(sos, values)


def noise_window(t: np.ndarray) -> np.ndarray:
    """Boolean mask of the samples that estimate the noise: t < 0 (before the trigger, the gate
    opening), or the record's first 5 % when fewer than :data:`MIN_NOISE_SAMPLES` lie there."""
    before = t < 0.0
    if int(before.sum()) >= MIN_NOISE_SAMPLES:
        return before
    mask = np.zeros(len(t), dtype=bool)
    mask[: max(MIN_NOISE_SAMPLES, len(t) // 20)] = True
    return mask


def noise_std(values: np.ndarray, window: np.ndarray) -> float:
    """Robust standard deviation of ``values`` in ``window`` (module docstring, Noise)."""
    part = np.asarray(values, dtype=float)[window]
    part = part[np.isfinite(part)]
    if part.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(part - np.median(part))))


def condition(t: np.ndarray, values: np.ndarray, sample_rate_hz: float | None,
              cutoff_hz: float | None = None) -> Conditioned:
    """Fill NaNs, replace isolated spikes, low-pass and estimate the noise of one record (module docstring rules).

    Parameters
    ----------
    t : ndarray, s
        Sample times (t = 0 at the trigger).
    values : ndarray
        Calibrated samples (any unit; the outputs keep it).
    sample_rate_hz : float or None, Hz
        None for an irregularly sampled record (not filtered).
    cutoff_hz : float, Hz, optional
        Default :func:`default_cutoff_hz`.

    Returns
    -------
    Conditioned

    Raises
    ------
    ValueError
        Too few finite samples, or a cutoff at or above the Nyquist frequency.
    """
    t = np.asarray(t, dtype=float)
    raw, mask = fill_nan(t, values)
    raw, spikes = remove_spikes(t, raw)
    window = noise_window(t)
    if sample_rate_hz is None:
        filtered, cutoff, ok = raw.copy(), float("nan"), False
    else:
        cutoff = default_cutoff_hz(sample_rate_hz) if cutoff_hz is None else float(cutoff_hz)
        filtered, ok = lowpass(raw, sample_rate_hz, cutoff), True
    return Conditioned(
        t=t, raw=raw, filtered=filtered, cutoff_hz=cutoff,
        noise=noise_std(filtered, window & ~mask), noise_raw=noise_std(raw, window & ~mask),
        nan_samples=int(mask.sum()), nan_mask=mask, filtered_ok=ok,
        spike_samples=int(spikes.sum()), spike_mask=spikes,
    )
