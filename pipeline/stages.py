"""What every per-run stage shares: a run's outcome, and where the runs are.

A campaign folder holds one folder per run (:func:`discover_runs`, :func:`campaign_runs`); an
output folder holds one run file per run (:func:`run_files`). Each stage (ingest, reduce, the
DEM replicate) reports one :class:`RunOutcome` per run, which the commands summarise and the
scheduled job logs.
"""
from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from pipeline.errors import UsageError, os_error_text


@dataclass
class RunOutcome:
    """What happened to one run in a stage."""

    run_id: str
    status: str  # "done", "skipped" (unchanged inputs), "partial" (sensors only) or "failed"
    message: str = ""
    seconds: float = 0.0

    @property
    def failed(self) -> bool:
        """Whether the run needs attention (exit code 1): failed, or its video could not be used."""
        return self.status in ("failed", "partial")


def discover_runs(campaign_dir: Path, exclude: Path | None = None) -> Iterator[Path]:
    """Run folders of a campaign, sorted: every sub-folder not hidden or starting with '_'.

    A folder without run.toml is still yielded, so that it is reported as a failed run instead
    of being silently ignored. ``exclude`` (an OUT folder inside the campaign) is skipped.
    """
    exclude = exclude.resolve() if exclude else None
    for path in sorted(p for p in campaign_dir.iterdir() if p.is_dir()):
        if path.name.startswith((".", "_")) or (exclude and path.resolve() == exclude):
            continue
        yield path


def campaign_runs(campaign_dir: Path, exclude: Path | None = None) -> list[Path]:
    """The run folders of a campaign (:func:`discover_runs`), checked to be a campaign at all.

    Raises
    ------
    UsageError
        The folder is a run folder (run.toml at its top), holds no run folder, or cannot be read.
    """
    campaign_dir = Path(campaign_dir)
    if (campaign_dir / "run.toml").is_file():
        raise UsageError(f"{campaign_dir} is a run folder (it has run.toml at its top), not a campaign: "
                         f"give the campaign folder that holds the run folders, such as {campaign_dir.resolve().parent}")
    try:
        folders = list(discover_runs(campaign_dir, exclude=exclude))
    except OSError as exc:
        raise UsageError(f"cannot read the campaign folder ({os_error_text(exc)})") from None
    if not folders:
        raise UsageError(f"{campaign_dir} holds no run folders: a campaign is a folder with one sub-folder "
                         "per run, each holding its run.toml (and, optionally, campaign.toml at the top)")
    return folders


def run_files(out_dir: Path) -> list[Path]:
    """The run files of an output folder, sorted (hidden temporaries excluded)."""
    runs = Path(out_dir) / "runs"
    if not runs.is_dir():
        return []
    return sorted(p for p in runs.glob("*.h5") if not p.name.startswith("."))
