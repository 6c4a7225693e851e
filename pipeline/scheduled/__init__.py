"""The scheduled job: ``pipeline run CAMPAIGN --out OUT``, every stage, incrementally.

Modules:

- :mod:`~pipeline.scheduled.run_all`: :func:`run_campaign`, the whole job under the lock.
- :mod:`~pipeline.scheduled.stages`: ingest, reduce, added per-run stages (the DEM hook,
  :class:`Stage`) and the report, each logged and shown as progress.
- :mod:`~pipeline.scheduled.lock`: the lock on OUT (flock; stale locks taken over).
- the day log ``OUT/logs/pipeline-run-YYYY-MM-DD.log`` (append-only) is :mod:`pipeline.day_log`,
  which every command writes to.
- :mod:`~pipeline.scheduled.state`: when the report is out of date.

See ``docs/scheduled.md`` for systemd and cron set-ups.
"""
from __future__ import annotations

import importlib

_EXPORTS = {
    "Holder": "lock", "LockHeld": "lock", "RunLock": "lock", "RunLog": "logs",
    "RunSummary": "run_all", "run_campaign": "run_all", "Stage": "stages", "StageResult": "stages",
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    """Import on first use, so that the lock and log modules load without the stages' imports."""
    if name in _EXPORTS:
        return getattr(importlib.import_module(f"pipeline.scheduled.{_EXPORTS[name]}"), name)
    raise AttributeError(f"module 'pipeline.scheduled' has no attribute {name!r}")
