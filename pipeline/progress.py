"""Progress output: a bar on a terminal, plain log lines otherwise (scheduled runs, pipes).

:class:`Progress` counts a stage's runs; :class:`StepProgress` names the steps of a stage not
counted in advance (the report build); :class:`RunProgress` follows one DEM replicate in
simulated seconds (``pipeline dem``, ``pipeline run --dem``).
"""
from __future__ import annotations

import sys
import time
from typing import TextIO

#: Plain progress lines of :class:`RunProgress` at every this fraction of a run's simulated duration.
PLAIN_STEP = 0.1


class Progress:
    """Report per-item outcomes of a stage over ``total`` items.

    On a terminal a tqdm bar advances and each line is printed above it; elsewhere each item is
    one plain line, so a log file of a scheduled run reads well.
    """

    def __init__(self, stage: str, total: int, stream: TextIO | None = None):
        self.stage = stage
        self.total = total
        self.count = 0
        self.stream = stream or sys.stderr
        self._bar = None
        if total > 1 and self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=stage, unit="run", file=self.stream, leave=False)

    def line(self, text: str) -> None:
        self.count += 1
        message = f"{self.stage} [{self.count}/{self.total}] {text}"
        if self._bar is not None:
            self._bar.write(message, file=self.stream)
            self._bar.update(1)
        else:
            print(message, file=self.stream, flush=True)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


class StepProgress:
    """Report the steps of ``stage`` as they start.

    Parameters
    ----------
    stage : str
    stream : file, optional
        Default: standard error.
    """

    def __init__(self, stage: str, stream: TextIO | None = None):
        self.stage = stage
        self.stream = stream or sys.stderr
        self.count = 0
        self._bar = None
        if self.stream.isatty():
            from tqdm import tqdm

            self._bar = tqdm(desc=stage, unit="step", file=self.stream, leave=False)

    def line(self, text: str) -> None:
        """A step starts (or a note about the stage)."""
        self.count += 1
        if self._bar is not None:
            self._bar.set_postfix_str(text[:60], refresh=False)
            self._bar.update(1)
        else:
            print(f"{self.stage}: {text}", file=self.stream, flush=True)

    def close(self) -> None:
        """End the bar (nothing to do for plain lines)."""
        if self._bar is not None:
            self._bar.close()


class RunProgress:
    """Simulated-time progress of the run being replicated in the DEM.

    On a terminal a bar per replica in simulated seconds from its first second (the settling of
    its packing included), with tqdm's estimate of the time left; elsewhere (logs, pipes) a
    plain line at every tenth of the estimated total with the simulated time, the wall time so
    far and a linear estimate of the time left. Called as ``progress(run_id, t_s, duration_s)``.
    """

    def __init__(self, stream: TextIO | None = None, position: int = 0):
        self.stream = stream or sys.stderr
        self.position = position  # 1 below the stage's own bar (Progress)
        self.tty = self.stream.isatty()
        self.run_id: str | None = None
        self._bar = None
        self._start = 0.0
        self._next = 0.0

    def __call__(self, run_id: str, t_s: float, duration_s: float) -> None:
        if run_id != self.run_id:
            self.close()
            self.run_id, self._start, self._next = run_id, time.perf_counter(), PLAIN_STEP * duration_s
            if self.tty:
                from tqdm import tqdm

                self._bar = tqdm(total=round(duration_s, 6), desc=f"dem {run_id}", unit="s sim",
                                 file=self.stream, leave=False, position=self.position,
                                 bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3f}/{total:.3f} s "
                                            "simulated [{elapsed}<{remaining}]")
        if self._bar is not None:
            if abs(self._bar.total - duration_s) > 1e-9:  # the estimate firms up once settled
                self._bar.total = round(duration_s, 6)
            self._bar.update(round(t_s - self._bar.n, 6))
        elif t_s >= self._next and t_s > 0:
            wall = time.perf_counter() - self._start
            left = wall * (duration_s - t_s) / t_s
            print(f"dem {run_id}: {t_s:.3f}/{duration_s:.3f} s simulated, {wall:.0f} s wall, "
                  f"at most ~{left:.0f} s left", file=self.stream, flush=True)
            self._next += PLAIN_STEP * duration_s

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        self._bar, self.run_id = None, None
