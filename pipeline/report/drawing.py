"""Draw a document's figures: from the cache where their key is there, else in parallel processes.

Each figure is drawn once to a PNG (the HTML embeds it, the PDF places it on a page) and, when
it has an interactive view, its series are computed with it. Figures not in the cache are
drawn by a pool of forked processes (the figures' draw functions close over the loaded run
files, which a forked child inherits without pickling); where ``fork`` is unavailable, or for a
handful of figures, they are drawn here.
"""
from __future__ import annotations

import io
import multiprocessing
import os
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

from pipeline.report.document import Figure, FigureUnavailable
from pipeline.report.figure_cache import FigureCache
from pipeline.report.style import plot_style

#: Resolution of every figure's PNG: a 10 in wide figure set at the PDF's text width (about
#: 7 in) prints at about 160 pixels per inch.
PNG_DPI = 110
#: Fewer figures than this to draw are drawn in this process (a pool costs more than it saves).
MIN_PARALLEL = 2

_PENDING: list[Figure] = []  # what a forked worker draws, by index (inherited, not pickled)


@dataclass
class DrawCounts:
    """How a build got its figures."""

    cached: int = 0
    drawn: int = 0
    workers: int = 1


def compact_png(data: bytes) -> bytes:
    """The PNG as an 8-bit palette image (plots have few colours: 3-4 times smaller). PNG's
    ``optimize`` would save a further sixth of the bytes at two and a half times the time."""
    from PIL import Image

    image = Image.open(io.BytesIO(data)).convert("RGB")
    buffer = io.BytesIO()
    image.quantize(colors=256, method=Image.Quantize.FASTOCTREE).save(buffer, format="PNG")
    return buffer.getvalue() if buffer.tell() < len(data) else data


def draw_one(figure: Figure) -> tuple[bytes | None, dict | None, str]:
    """PNG, interactive series and error text of one figure (the error when it cannot be drawn)."""
    with plot_style():
        try:
            fig = figure.draw()
        except FigureUnavailable as exc:
            return None, None, str(exc)
        buffer = io.BytesIO()
        # the least compression: the PNG is re-encoded by compact_png at once
        fig.savefig(buffer, format="png", dpi=PNG_DPI, pil_kwargs={"compress_level": 1})
    traces = figure.traces() if figure.traces is not None else None
    return compact_png(buffer.getvalue()), traces, ""


def _draw_pending(index: int) -> tuple[bytes | None, dict | None, str]:
    return draw_one(_PENDING[index])


def _workers(requested: int | None, pending: int) -> int:
    if pending < MIN_PARALLEL or "fork" not in multiprocessing.get_all_start_methods():
        return 1
    available = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, min(requested or available, available, pending))


def draw_figures(figures: list[Figure], cache: FigureCache | None = None, *, workers: int | None = None,
                 progress: Callable[[str], None] | None = None) -> DrawCounts:
    """Fill every figure's ``png`` / ``trace_data`` / ``error``: from ``cache``, else drawn (and cached).

    Parameters
    ----------
    figures : list of Figure
    cache : FigureCache, optional
    workers : int, optional
        Processes for the figures to draw (default: the cores this process may use).
    progress : callable, optional
        Called with one line saying how many figures are drawn and how many came from the cache.
    """
    counts = DrawCounts()
    pending = [f for f in figures if not (cache is not None and cache.load(f))]
    counts.cached, counts.drawn = len(figures) - len(pending), len(pending)
    counts.workers = _workers(workers, len(pending))
    if progress:
        progress(f"figures: {counts.drawn} to draw ({counts.workers} processes), {counts.cached} from the cache")
    if counts.workers > 1:
        global _PENDING
        _PENDING = pending
        try:
            with ProcessPoolExecutor(counts.workers, mp_context=multiprocessing.get_context("fork")) as pool:
                results = list(pool.map(_draw_pending, range(len(pending)), chunksize=1))
        finally:
            _PENDING = []
    else:
        results = [draw_one(f) for f in pending]
    for figure, (png, traces, error) in zip(pending, results, strict=True):
        figure.png, figure.trace_data, figure.error = png, traces, error
        if cache is not None:
            cache.store(figure)
    return counts
