"""Drawn figures kept under ``OUT/report/figures``, named by a fingerprint of what they show.

A figure's key (:attr:`pipeline.report.document.Figure.key`) hashes its kind, its caption and
options, the stamps (path, size, modification time) of the files it is drawn from, and the
source of the code that draws it (:func:`code_stamp`): when any of these changes the key
changes, so a cached figure is never stale, and an unchanged run's figures are never drawn
again. Each entry is written by :func:`pipeline.atomic.write_bytes` (a reader sees a whole
file or none); entries no report uses any more are removed after each build
(:meth:`FigureCache.prune`).
"""
from __future__ import annotations

import hashlib
import json
from functools import cache
from pathlib import Path

from pipeline import __version__
from pipeline.atomic import write_bytes
from pipeline.report.document import Figure

CACHE_DIR = "figures"
#: Source files whose code draws the figures (the report package, the filter it reuses).
_CODE_ROOTS = ("report", "reduce/signal.py")


@cache
def code_stamp() -> str:
    """Hash of the drawing code (every module of the report package and the reduction's filter)."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256(__version__.encode())
    for part in _CODE_ROOTS:
        path = root / part
        for source in sorted(path.rglob("*.py")) if path.is_dir() else [path]:
            digest.update(source.name.encode())
            digest.update(source.read_bytes())
    return digest.hexdigest()


def file_stamp(path: Path | str | None) -> list:
    """What identifies a file's content cheaply: its path, size and modification time (ns)."""
    if path is None:
        return [None]
    path = Path(path)
    try:
        stat = path.stat()
    except OSError:
        return [str(path), None]
    return [str(path.resolve()), stat.st_size, stat.st_mtime_ns]


def figure_key(kind: str, *parts) -> str:
    """The key of a figure of ``kind`` drawn from ``parts`` (file stamps, options, caption)."""
    text = json.dumps([code_stamp(), kind, *parts], default=str, sort_keys=True)
    return hashlib.sha256(text.encode()).hexdigest()[:40]


class FigureCache:
    """The cache folder: ``<key>.png``, ``<key>.json`` (interactive series) and ``<key>.err``
    (why a figure could not be drawn, which is as stable as a drawing)."""

    def __init__(self, folder: Path) -> None:
        self.folder = Path(folder)

    def _path(self, key: str, suffix: str) -> Path:
        return self.folder / f"{key}{suffix}"

    def load(self, figure: Figure) -> bool:
        """Fill ``figure`` from the cache; True when it was there (whole), False otherwise."""
        if not figure.key:
            return False
        try:
            error = self._path(figure.key, ".err")
            if error.is_file():
                figure.error = error.read_text("utf-8")
                return True
            png = self._path(figure.key, ".png").read_bytes()
            traces = None
            if figure.traces is not None:
                traces = json.loads(self._path(figure.key, ".json").read_text("utf-8"))
        except (OSError, ValueError):
            return False
        figure.png, figure.trace_data = png, traces
        return True

    def store(self, figure: Figure) -> None:
        """Keep a drawn ``figure`` (a no-op for a figure without key); a full disk only costs speed."""
        if not figure.key:
            return
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
            if figure.png is None:
                write_bytes(self._path(figure.key, ".err"), figure.error.encode("utf-8"))
                return
            if figure.trace_data is not None:
                write_bytes(self._path(figure.key, ".json"),
                            json.dumps(figure.trace_data, separators=(",", ":")).encode("utf-8"))
            write_bytes(self._path(figure.key, ".png"), figure.png)  # last: it marks the entry whole
        except OSError:
            pass

    def prune(self, keep: set[str]) -> int:
        """Remove entries whose key is not in ``keep``; returns how many files were removed."""
        removed = 0
        if not self.folder.is_dir():
            return 0
        for path in self.folder.iterdir():
            if path.suffix in (".png", ".json", ".err") and path.stem not in keep:
                path.unlink(missing_ok=True)
                removed += 1
        return removed
