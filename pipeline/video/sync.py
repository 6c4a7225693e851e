"""Video clock -> DAQ clock from an LED that follows the DAQ trigger.

The LED in view lights while the trigger channel is high. Its mean grey level per frame steps
where the trigger steps; each step's camera time is the 50 % crossing between the LED's two
levels, interpolated between frames (so the offset is good to a fraction of a frame). The DAQ
time of the same edge comes from the calibrated trigger channel. One edge gives the offset
``t_daq = t_cam + d``; two edges (rising and falling) also give the camera clock's rate error,
``t_daq = d + s t_cam``, when that error is larger than the edges' timing resolves (else both
edges average into the offset). Without an LED the video's t = 0 is taken as the DAQ's and the run is
flagged ``clock_unsynced``.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from pipeline.trigger import find_trigger_step

#: a two-edge clock rate outside 1 +- this is not believed (wrong edges matched)
MAX_RATE_ERROR = 0.01


@dataclass
class VideoClock:
    """``t_daq = offset_s + scale * t_cam``."""

    offset_s: float = 0.0
    scale: float = 1.0
    rule: str = "none: video t = 0 taken as DAQ t = 0"
    events: int = 0
    flags: list[str] = field(default_factory=list)

    def to_daq(self, t_cam: np.ndarray) -> np.ndarray:
        return self.offset_s + self.scale * np.asarray(t_cam, float)

    @property
    def relative_u(self) -> float:
        """Relative standard uncertainty of video time intervals after this correction."""
        return 2e-5 if self.events >= 2 else 2e-4  # residual crystal tolerance; 100-200 ppm without it


def edges(values: np.ndarray, times: np.ndarray) -> list[tuple[float, bool]]:
    """Up to two steps of a two-level record: ``[(time, rising), ...]`` in order."""
    out: list[tuple[float, bool]] = []
    start = 0
    for _ in range(2):
        step = find_trigger_step(values[start:], min_step=0.0)
        if step is None or step.high_v - step.low_v < 5 * _noise(values):
            break
        index = start + step.index
        out.append((float(np.interp(index, np.arange(len(times)), times)), step.rising))
        start = int(np.ceil(index)) + 1
        if len(values) - start < 10:
            break
    return out


def video_clock(led: np.ndarray | None, t_cam: np.ndarray, trigger_t: np.ndarray | None,
                trigger_v: np.ndarray | None) -> VideoClock:
    """Match LED steps in the video to trigger steps in the DAQ record."""
    if led is None or trigger_v is None:
        return VideoClock(flags=["clock_unsynced"])
    video_edges, daq_edges = edges(led, t_cam), edges(trigger_v, trigger_t)
    pairs = [(c, d) for (c, rc), (d, rd) in zip(video_edges, daq_edges, strict=False) if rc == rd]
    if not pairs:
        return VideoClock(flags=["clock_unsynced"], rule="no LED step matched a trigger step")
    (c1, d1) = pairs[0]
    if len(pairs) == 2:
        (c2, d2) = pairs[1]
        scale = (d2 - d1) / (c2 - c1)
        # each edge is timed to about a frame / sqrt(12); a rate error smaller than twice what
        # that allows is not resolved, and both edges then serve the offset alone
        frame = float(np.median(np.diff(t_cam)))
        scale_u = np.sqrt(2.0) * frame / np.sqrt(12.0) / abs(c2 - c1)
        if abs(scale - 1) <= MAX_RATE_ERROR and abs(scale - 1) > 2 * scale_u:
            return VideoClock(offset_s=d1 - scale * c1, scale=scale, events=2,
                              rule="two LED steps matched to the trigger's rising and falling edges (offset and rate)")
        if abs(scale - 1) <= MAX_RATE_ERROR:
            return VideoClock(offset_s=0.5 * ((d1 - c1) + (d2 - c2)), scale=1.0, events=2,
                              rule="two LED steps matched to the trigger's edges (offset; the rate error is below resolution)")
    return VideoClock(offset_s=d1 - c1, scale=1.0, events=1, rule="one LED step matched to the trigger's first edge")


def _noise(values: np.ndarray) -> float:
    return float(1.4826 * np.median(np.abs(np.diff(values)))) / np.sqrt(2)
