"""Render a :class:`~pipeline.report.document.Document` to one self-contained HTML page.

The page template, style sheet and script come from ``reports/``
(:mod:`pipeline.report.templates`); the CSS and the script are inlined and every figure is
embedded as a base64 PNG ``data:`` URI, so the file makes no network request and reads offline.
Every string from the document is escaped with :func:`html.escape`: user text (run notes,
names, manifest text) shows as text, never markup.

The page works without its script: tables, static figures and ``<details>`` sections are plain
HTML. The script (``reports/report.js``) adds what needs it: sortable tables, the filter bars
(rendered here, ``hidden`` until the script shows them), the zoomable trace views (their data
embedded once per figure as ``<script type="application/json">``, drawn only when opened), and
opening a collapsed run section when a link leads to it.
"""
from __future__ import annotations

import base64
import html
import json
from string import Template

from pipeline import __version__
from pipeline.report.document import (
    BulletList,
    Document,
    Figure,
    Paragraph,
    Preformatted,
    Section,
    Table,
)
from pipeline.report.formatting import MISSING, is_number
from pipeline.report.templates import load_template

#: Sections whose subsections are collapsed (one per run): the page opens at an overview.
COLLAPSED_PARENTS = ("per-run", "provenance")
#: Separator of the list cells of a filter column (e.g. flags "no_video, clock_unsynced"): the
#: filter offers each item, and a row matches when its list holds the chosen one.
LIST_SEPARATOR = ", "
#: The ``±`` of a "value ± u" cell: the cell may wrap before it, never inside "± u".
_PLUS_MINUS = " ± "


def esc(text: object) -> str:
    """HTML-escaped text (quotes too, so it is safe in attributes)."""
    return html.escape(str(text), quote=True)


def script_json(data: object) -> str:
    """``data`` as compact JSON safe inside a ``<script>`` element.

    ``</`` would end the element and ``<!--`` changes how the HTML parser reads its text, so
    both are escaped (``<\\/``, ``\\u003c!--``); JSON.parse reads the same values back.
    """
    text = json.dumps(data, separators=(",", ":"), ensure_ascii=False, allow_nan=False)
    return text.replace("</", "<\\/").replace("<!--", "\\u003c!--")


class _Renderer:
    """One page's rendering: numbers the trace views so each gets a unique id."""

    def __init__(self) -> None:
        self.views = 0

    def paragraph(self, block: Paragraph) -> str:
        cls = "" if block.kind == "text" else f' class="{esc(block.kind)}"'
        return f"<p{cls}>{esc(block.text)}</p>"

    def bullets(self, block: BulletList) -> str:
        items = "".join(f"<li>{esc(item)}</li>" for item in block.items)
        return f'<ul class="flags {esc(block.kind)}">{items}</ul>'

    def table(self, block: Table) -> str:
        links = block.row_links or [""] * len(block.rows)
        kinds = block.row_kinds or [""] * len(block.rows)
        head = "".join(f"<th{_text_class(block, i)} scope=\"col\">{esc(c)}</th>"
                       for i, c in enumerate(block.columns))
        body = []
        for row, kind, link in zip(block.rows, kinds, links, strict=True):
            cls = ' class="failed"' if kind == "failure" else ""
            cells = []
            for i, value in enumerate(row):
                content = _cell(value)
                if i == 0 and link:
                    content = f'<a href="#{esc(link)}">{content}</a>'
                cells.append(f"<td{_text_class(block, i)}>{content}</td>")
            body.append(f"<tr{cls}>{''.join(cells)}</tr>")
        caption = f"<caption>{esc(block.caption)}</caption>" if block.caption else ""
        wide = " wide" if block.wide else ""
        table = (f'<div class="table-wrap{wide}"><table class="data{wide}">{caption}<thead><tr>{head}</tr></thead>'
                 f"<tbody>{''.join(body)}</tbody></table></div>")
        if not block.filter_columns:
            return table
        return f'<div class="table-block">{filter_bar(block)}{table}</div>'

    def pre(self, block: Preformatted) -> str:
        pre = f"<pre>{esc(block.text)}</pre>"
        if block.title:
            return f"<details><summary>{esc(block.title)}</summary>{pre}</details>"
        return pre

    def figure(self, block: Figure) -> str:
        if block.png is None:
            reason = block.error or "the figure was not rendered"
            static = f'<p class="missing">Figure not shown: {esc(reason)}</p>'
        else:
            data = base64.b64encode(block.png).decode("ascii")
            static = (f'<figure><img src="data:image/png;base64,{data}" alt="{esc(block.alt or block.caption)}">'
                      f"<figcaption>{esc(block.caption)}</figcaption></figure>")
        if not block.trace_data or not block.trace_data.get("panels"):
            return static
        self.views += 1
        view_id = f"traces-{self.views}"
        label = esc(block.alt or block.caption or "traces")
        return (f'{static}\n<details class="zoom" data-traces="{view_id}" hidden>'
                f'<summary>Zoomable view</summary><div class="trace-view" aria-label="{label}"></div></details>\n'
                f'<script type="application/json" id="{view_id}">{script_json(block.trace_data)}</script>')

    def section(self, section: Section, level: int, collapsed: bool = False) -> str:
        tag = f"h{min(level + 1, 6)}"
        heading = f"<{tag}>{esc(section.title)}</{tag}>"
        inner = [self.block(b, level, section.anchor in COLLAPSED_PARENTS) for b in section.blocks]
        if not collapsed:
            return "\n".join([f'<section id="{esc(section.anchor)}">', heading, *inner, "</section>"])
        failed = any(isinstance(b, Paragraph) and b.kind == "failure" for b in section.blocks)
        mark = ' <span class="badge failure-badge">failed</span>' if failed else ""
        return "\n".join([f'<section id="{esc(section.anchor)}" class="collapsible">',
                          f'<details class="section"><summary>{heading}{mark}</summary>', *inner,
                          "</details></section>"])

    def block(self, block: object, level: int, collapsed: bool) -> str:
        if isinstance(block, Section):
            return self.section(block, level + 1, collapsed)
        if isinstance(block, Paragraph):
            return self.paragraph(block)
        if isinstance(block, BulletList):
            return self.bullets(block)
        if isinstance(block, Table):
            return self.table(block)
        if isinstance(block, Preformatted):
            return self.pre(block)
        if isinstance(block, Figure):
            return self.figure(block)
        return ""


def _text_class(block: Table, i: int) -> str:
    return ' class="text"' if i in block.text_columns else ""


def _cell(value: str) -> str:
    """A cell's text; "value ± u" keeps "± u" together so a narrow column wraps before it."""
    value = str(value)
    if _PLUS_MINUS in value:
        head, _, tail = value.partition(_PLUS_MINUS)
        return f'{esc(head)} <span class="u">± {esc(tail)}</span>'
    return esc(value)


def filter_values(block: Table, column: int) -> list[str]:
    """Distinct values of a filter column (each item of a list cell), numbers in numeric order."""
    values: set[str] = set()
    for row in block.rows:
        values.update(v.strip() for v in str(row[column]).split(LIST_SEPARATOR) if v.strip())

    def key(value: str) -> tuple:
        if value == MISSING:
            return (2, 0.0, "")
        return (0, float(value), "") if is_number(value) else (1, 0.0, value.lower())
    return sorted(values, key=key)


def filter_bar(block: Table) -> str:
    """The filter bar of a table: a value list per filter column, a search box and the count.

    Hidden until the script runs (it does nothing without it)."""
    noun = "runs" if block.columns and block.columns[0] == "run" else "rows"
    parts = ['<div class="filter-bar" hidden>']
    for column in block.filter_columns:
        options = "".join(f'<option value="{esc(v)}">{esc("— (none)" if v == MISSING else v)}</option>'
                          for v in filter_values(block, column))
        parts.append(f'<label>{esc(block.columns[column])} <select data-column="{column}">'
                     f'<option value="">all</option>{options}</select></label>')
    parts.append('<label>search <input type="search" class="filter-text" placeholder="any text"></label>')
    parts.append(f'<output class="filter-count" data-noun="{noun}" aria-live="polite">'
                 f"{len(block.rows)} of {len(block.rows)} {noun} shown</output>")
    parts.append('<button type="button" class="filter-clear">clear</button></div>')
    return "".join(parts)


def _toc(document: Document) -> str:
    items = []
    for section in document.sections:
        subs = [b for b in section.blocks if isinstance(b, Section)]
        inner = ""
        if subs and section.anchor != "provenance":  # per-run provenance: reached via the runs
            inner = "<ul>" + "".join(f'<li><a href="#{esc(s.anchor)}">{esc(s.title)}</a></li>' for s in subs) + "</ul>"
        items.append(f'<li><a href="#{esc(section.anchor)}">{esc(section.title)}</a>{inner}</li>')
    return "<ul>" + "".join(items) + "</ul>"


def render_html(document: Document) -> str:
    """The page as text (figures must have been rendered: :attr:`Figure.png` set, and
    :attr:`Figure.trace_data` for the figures with a zoomable view).

    Returns
    -------
    str
        A complete HTML5 document.
    """
    renderer = _Renderer()
    body = "\n".join(renderer.section(s, 1) for s in document.sections)
    values = {
        "title": esc(document.title),
        "subtitle": esc(document.subtitle),
        "css": load_template("style.css"),
        "script": load_template("report.js"),  # holds no "</" (a test checks)
        "toc": _toc(document),
        "body": body,
        "footer": esc(document.footer),
        "version": esc(__version__),
    }
    return Template(load_template("page.html")).substitute(values)
