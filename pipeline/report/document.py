"""The report as a neutral document: sections of paragraphs, lists, tables, figures and text.

The builders (:mod:`~pipeline.report.summary`, :mod:`~pipeline.report.per_run`, ...) fill a
:class:`Document`; :mod:`~pipeline.report.html` and :mod:`~pipeline.report.pdf` render the same
document, so the HTML page and the PDF hold the same content. Text here is plain text (never
markup): the HTML renderer escapes every string it is given.

A :class:`Figure` holds a function that draws a matplotlib figure; the PDF renderer calls it
once, saves the figure as a PDF page and as a PNG (kept in :attr:`Figure.png`), and closes it,
so a campaign of many runs never holds many figures in memory.
"""
from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

#: Paragraph kinds; the HTML renderer gives each its CSS class, the PDF its colour.
KINDS = ("text", "note", "warning", "failure", "missing")


class FigureUnavailable(Exception):
    """Raised by a figure's draw function when it cannot be drawn; the message says why."""


@dataclass
class Paragraph:
    """A paragraph of plain text.

    Parameters
    ----------
    text : str
    kind : str
        One of :data:`KINDS`.
    """

    text: str
    kind: str = "text"


@dataclass
class BulletList:
    """A list of plain-text items."""

    items: list[str]
    kind: str = "text"


@dataclass
class Table:
    """A table of plain-text cells.

    Parameters
    ----------
    columns : list of str
        Header cells (with units, e.g. ``"v (m/s)"``).
    rows : list of list of str
    caption : str
    text_columns : set of int
        Columns of free text (left-aligned, wrapped in HTML); the others are right-aligned.
    row_kinds : list of str, optional
        Per row, ``""`` or a paragraph kind (``"failure"`` marks a failed run).
    row_links : list of str, optional
        Per row, the anchor (section id) its first cell links to, or ``""``.
    filter_columns : tuple of int
        Columns the HTML page offers as filters (a value list each); every table there sorts by
        any column.
    wide : bool
        A wide table: the PDF sets it on landscape pages.
    """

    columns: list[str]
    rows: list[list[str]]
    caption: str = ""
    text_columns: set[int] = field(default_factory=lambda: {0})
    row_kinds: list[str] | None = None
    row_links: list[str] | None = None
    filter_columns: tuple[int, ...] = ()
    wide: bool = False


@dataclass
class Preformatted:
    """Text shown verbatim in a monospace font (manifest text, logs)."""

    text: str
    title: str = ""


@dataclass
class Figure:
    """A figure drawn on demand.

    Parameters
    ----------
    draw : callable
        Returns a :class:`matplotlib.figure.Figure` (not shown, not closed).
    caption : str
    alt : str
        Short text alternative for the HTML image.
    png : bytes or None
        The rendered PNG, filled in by the PDF renderer (or :func:`render_png`).
    error : str
        Why the figure could not be drawn, when it could not (the report says so).
    key : str
        Fingerprint of everything the figure shows (inputs, options, code version): figures with
        equal keys are equal, so a drawn figure is kept under its key and not drawn again.
        ``""``: not cached.
    traces : callable, optional
        Returns the JSON-able series of the figure's interactive view in the HTML page
        (:mod:`pipeline.report.interactive`); None when the figure has none.
    trace_data : dict or None
        What ``traces`` returned, filled in with :attr:`png`.
    """

    draw: Callable[[], Any]
    caption: str = ""
    alt: str = ""
    png: bytes | None = None
    error: str = ""
    key: str = ""
    traces: Callable[[], Any] | None = None
    trace_data: dict | None = None


Block = Paragraph | BulletList | Table | Preformatted | Figure


@dataclass
class Section:
    """A titled section; ``blocks`` may hold nested :class:`Section` objects (subsections)."""

    title: str
    anchor: str
    blocks: list[Any] = field(default_factory=list)

    def add(self, block: Any) -> Any:
        """Append a block (or subsection) and return it."""
        self.blocks.append(block)
        return block


@dataclass
class Document:
    """The whole report: a title, a subtitle and top-level sections."""

    title: str
    subtitle: str = ""
    sections: list[Section] = field(default_factory=list)
    footer: str = ""

    def figures(self) -> list[Figure]:
        """Every figure, in document order."""
        found: list[Figure] = []

        def walk(blocks: list[Any]) -> None:
            for block in blocks:
                if isinstance(block, Section):
                    walk(block.blocks)
                elif isinstance(block, Figure):
                    found.append(block)

        walk(self.sections)
        return found


_ANCHOR = re.compile(r"[^A-Za-z0-9_-]+")


def anchor_for(*parts: str) -> str:
    """An HTML id built from ``parts``: letters, digits, ``-`` and ``_`` only."""
    text = "-".join(_ANCHOR.sub("_", p).strip("_") for p in parts if p)
    return text or "section"
