"""Render a :class:`~pipeline.report.document.Document` to a print-ready PDF with ReportLab.

Why ReportLab: it lays out flowing text, tables and images on pages (keeping a heading with what
follows it, repeating a table's header on each page, numbering pages), which a plotting library
does not. Layout: one paper size (A4, or US Letter), a title page with the campaign summary and
the contents, every top-level section on a new page, headings kept with their figure, figures
scaled to the text width (from the PNG drawn once for both outputs: :mod:`.drawing`), wide
tables on landscape pages of the same paper and split into column groups below
:data:`MIN_TABLE_PT`, "page i of N" on every page and a bookmark per section.

Fonts: DejaVu Sans and Sans Mono, shipped with matplotlib, embedded as TrueType (Greek symbols,
± and ≤ print; the text stays extractable).
"""
from __future__ import annotations

import io
from collections.abc import Callable
from pathlib import Path
from xml.sax.saxutils import escape

from pipeline.report.document import (
    BulletList,
    Document,
    Figure,
    Paragraph,
    Preformatted,
    Section,
    Table,
)
from pipeline.report.pdf_images import png_figure

#: Paper sizes by name, (width, height) in points.
PAPERS = {"a4": (595.2756, 841.8898), "letter": (612.0, 792.0)}
MARGIN_PT = 46.0
COLOURS = {"text": "#1d2733", "note": "#1f5f9e", "warning": "#9a5b00", "failure": "#a3262a", "missing": "#5b6675"}
#: Table text size, pt, and the smallest it may shrink to before a table is split into column groups.
TABLE_PT, MIN_TABLE_PT = 8.0, 7.0
#: Widest a free-text table column may grow before its text wraps, pt.
MAX_TEXT_COLUMN_PT = 170.0
FONT, BOLD, MONO, MONO_BOLD = "DejaVuSans", "DejaVuSans-Bold", "DejaVuSansMono", "DejaVuSansMono-Bold"


def _register_fonts() -> None:
    import matplotlib
    from reportlab.lib.fonts import addMapping
    from reportlab.pdfbase import pdfmetrics
    from reportlab.pdfbase.ttfonts import TTFont

    if FONT in pdfmetrics.getRegisteredFontNames():
        return
    folder = Path(matplotlib.get_data_path()) / "fonts" / "ttf"
    for name in (FONT, BOLD, MONO, MONO_BOLD):
        pdfmetrics.registerFont(TTFont(name, str(folder / f"{name}.ttf")))
    addMapping(FONT, 0, 0, FONT)
    addMapping(FONT, 1, 0, BOLD)
    addMapping(MONO, 0, 0, MONO)
    addMapping(MONO, 1, 0, MONO_BOLD)


def _styles() -> dict:
    from reportlab.lib import colors
    from reportlab.lib.styles import ParagraphStyle

    base = ParagraphStyle("text", fontName=FONT, fontSize=9, leading=12, textColor=colors.HexColor(COLOURS["text"]),
                          spaceAfter=4)
    styles = {kind: ParagraphStyle(kind, parent=base, textColor=colors.HexColor(colour))
              for kind, colour in COLOURS.items()}
    styles.update(
        title=ParagraphStyle("title", parent=base, fontName=BOLD, fontSize=22, leading=27, spaceAfter=10),
        subtitle=ParagraphStyle("subtitle", parent=styles["missing"], fontSize=10, leading=13, spaceAfter=18),
        h1=ParagraphStyle("h1", parent=base, fontName=BOLD, fontSize=15, leading=19, spaceBefore=4, spaceAfter=8,
                          keepWithNext=1),
        h2=ParagraphStyle("h2", parent=base, fontName=BOLD, fontSize=12, leading=15, spaceBefore=10, spaceAfter=5,
                          keepWithNext=1),
        h3=ParagraphStyle("h3", parent=base, fontName=BOLD, fontSize=10.5, leading=13, spaceBefore=8, spaceAfter=4,
                          keepWithNext=1),
        caption=ParagraphStyle("caption", parent=styles["missing"], fontSize=7.5, leading=9.5, spaceAfter=10),
        cell=ParagraphStyle("cell", parent=base, fontSize=TABLE_PT, leading=TABLE_PT * 1.2, spaceAfter=0),
        mono=ParagraphStyle("mono", parent=base, fontName=MONO, fontSize=6.5, leading=8, spaceAfter=6),
        contents=ParagraphStyle("contents", parent=base, leftIndent=12, spaceAfter=2),
    )
    return styles


def _text(text: str) -> str:
    """Plain text as ReportLab paragraph markup (escaped; line breaks kept)."""
    return escape(str(text)).replace("\n", "<br/>")


class _Builder:
    """Flowables of one document, for page size ``paper`` (points)."""

    def __init__(self, paper: tuple[float, float]) -> None:
        self.paper = paper
        self.styles = _styles()
        self.width = paper[0] - 2 * MARGIN_PT
        self.height = paper[1] - 2 * MARGIN_PT - 14  # the footer line
        self.landscape_width = paper[1] - 2 * MARGIN_PT
        self.story: list = []
        self.bookmarks = 0
        self.landscape = False

    def heading(self, title: str, level: int) -> None:
        from reportlab.platypus import Paragraph as P

        style = self.styles[f"h{min(level, 3)}"]
        flowable = P(_text(title), style)
        flowable.outline = (title, level - 1, f"s{self.bookmarks}")  # read by the template (bookmarks)
        self.bookmarks += 1
        self.story.append(flowable)

    def paragraph(self, text: str, kind: str = "text") -> None:
        from reportlab.platypus import Paragraph as P

        self.story.append(P(_text(text), self.styles.get(kind, self.styles["text"])))

    def bullets(self, block: BulletList) -> None:
        from reportlab.platypus import Paragraph as P

        style = self.styles.get(block.kind, self.styles["text"])
        for item in block.items:
            self.story.append(P(_text(item), style, bulletText="•"))

    def preformatted(self, block: Preformatted) -> None:
        from reportlab.platypus import Paragraph as P
        from reportlab.platypus import Preformatted as Pre

        if block.title:
            self.story.append(P(_text(block.title), self.styles["h3"]))
        chars = int(self.width / (6.5 * 0.61))
        self.story.append(Pre(block.text, self.styles["mono"], maxLineLength=chars, newLineChars=""))

    def figure(self, block: Figure) -> None:
        from reportlab.lib.utils import ImageReader
        from reportlab.platypus import KeepTogether
        from reportlab.platypus import Paragraph as P

        if block.png is None:
            self.paragraph(f"Figure not shown: {block.error or 'the figure was not drawn'}", "missing")
            return
        w_px, h_px = ImageReader(io.BytesIO(block.png)).getSize()
        caption = P(_text(block.caption), self.styles["caption"]) if block.caption else None
        room = self.height - (caption.wrap(self.width, self.height)[1] if caption else 0) - 60  # a heading above
        scale = min(self.width / w_px, room / h_px)
        image = png_figure(block.png, w_px * scale, h_px * scale, name=f"fig-{block.key or id(block)}")
        self.story.append(KeepTogether([image, caption] if caption else [image]))

    def table(self, block: Table) -> None:
        if block.wide:
            self.turn(landscape=True)
        width = self.landscape_width if block.wide else self.width
        if block.caption:
            self.paragraph(block.caption, "caption")
        widths = self._widths(block, TABLE_PT)  # of every column, once for all its parts
        for group in self._column_groups(block, width):
            self.story.append(self._table_part(block, group, width, widths))
        if block.wide:
            self.turn(landscape=False)

    def turn(self, landscape: bool) -> None:
        """Continue on a new landscape (or portrait) page, unless already on one."""
        from reportlab.platypus import NextPageTemplate, PageBreak

        if landscape != self.landscape:
            self.story += [NextPageTemplate("landscape" if landscape else "portrait"), PageBreak()]
            self.landscape = landscape

    def _widths(self, block: Table, size: float) -> list[float]:
        from reportlab.pdfbase.pdfmetrics import stringWidth

        widths = []
        for i, column in enumerate(block.columns):
            cells = [column] + [row[i] for row in block.rows if i < len(row)]
            widest = max(stringWidth(str(c), BOLD if c is column else FONT, size) for c in cells) + 8
            widths.append(min(widest, MAX_TEXT_COLUMN_PT) if i in block.text_columns else widest)
        return widths

    def _column_groups(self, block: Table, width: float) -> list[list[int]]:
        """Columns per part: all at once when they fit at >= MIN_TABLE_PT, else groups repeating column 0."""
        widths = self._widths(block, MIN_TABLE_PT)
        if sum(widths) <= width:
            return [list(range(len(block.columns)))]
        groups, current, used = [], [0], widths[0]
        for i in range(1, len(widths)):
            if used + widths[i] > width and len(current) > 1:
                groups.append(current)
                current, used = [0], widths[0]
            current.append(i)
            used += widths[i]
        return groups + [current]

    def _table_part(self, block: Table, group: list[int], width: float, all_widths: list[float]):
        from reportlab.lib import colors
        from reportlab.lib.styles import ParagraphStyle
        from reportlab.platypus import Paragraph as P
        from reportlab.platypus import Table as RLTable
        from reportlab.platypus import TableStyle

        natural = sum(all_widths[i] for i in group)
        size = max(MIN_TABLE_PT, min(TABLE_PT, TABLE_PT * width / natural))
        widths = [w * size / TABLE_PT for w in (all_widths[i] for i in group)]
        cell = ParagraphStyle("c", parent=self.styles["cell"], fontSize=size, leading=size * 1.2)
        head = ParagraphStyle("h", parent=cell, fontName=BOLD)

        def cells(values: list[str], style) -> list:
            out = []
            for i in group:
                value = values[i] if i < len(values) else ""
                out.append(P(_text(value), style) if i in block.text_columns else str(value))
            return out

        data = [cells(block.columns, head)] + [cells(row, cell) for row in block.rows]
        commands = [
            ("FONT", (0, 0), (-1, 0), BOLD, size), ("FONT", (0, 1), (-1, -1), FONT, size),
            ("ALIGN", (0, 0), (-1, -1), "RIGHT"), ("VALIGN", (0, 0), (-1, -1), "TOP"),
            ("LINEBELOW", (0, 0), (-1, 0), 0.6, colors.HexColor("#5b6675")),
            ("ROWBACKGROUNDS", (0, 1), (-1, -1), [colors.white, colors.HexColor("#f3f5f8")]),
            ("TOPPADDING", (0, 0), (-1, -1), 1.5), ("BOTTOMPADDING", (0, 0), (-1, -1), 1.5),
            ("LEFTPADDING", (0, 0), (-1, -1), 3), ("RIGHTPADDING", (0, 0), (-1, -1), 3),
        ]
        for j, i in enumerate(group):
            if i in block.text_columns:
                commands.append(("ALIGN", (j, 0), (j, -1), "LEFT"))
        for r, kind in enumerate(block.row_kinds or []):
            if kind in COLOURS and kind != "text":
                commands.append(("TEXTCOLOR", (0, r + 1), (-1, r + 1), colors.HexColor(COLOURS[kind])))
        table = RLTable(data, colWidths=widths, repeatRows=1, hAlign="LEFT")
        table.setStyle(TableStyle(commands))
        return table


def _walk(builder: _Builder, section: Section, level: int) -> None:
    from reportlab.platypus import PageBreak

    first = section.blocks[0] if section.blocks else None
    if isinstance(first, Table) and first.wide:
        builder.turn(landscape=True)  # the heading goes with its table onto the landscape page
    elif level == 1:
        builder.turn(landscape=False)
        builder.story.append(PageBreak())
    builder.heading(section.title, level)
    for block in section.blocks:
        if isinstance(block, Section):
            _walk(builder, block, level + 1)
        elif isinstance(block, Paragraph):
            builder.paragraph(block.text, block.kind)
        elif isinstance(block, BulletList):
            builder.bullets(block)
        elif isinstance(block, Table):
            builder.table(block)
        elif isinstance(block, Preformatted):
            builder.preformatted(block)
        elif isinstance(block, Figure):
            builder.figure(block)


def _title_page(builder: _Builder, document: Document) -> None:
    """Title, subtitle, the summary's opening paragraphs (counts, missing inputs) and the contents."""
    from reportlab.platypus import Paragraph as P
    from reportlab.platypus import Spacer

    styles = builder.styles
    builder.story += [Spacer(1, 60), P(_text(document.title), styles["title"])]
    if document.subtitle:
        builder.story.append(P(_text(document.subtitle), styles["subtitle"]))
    first = document.sections[0] if document.sections else None
    for block in first.blocks if first else []:
        if isinstance(block, Section):
            break
        if isinstance(block, Paragraph):
            builder.paragraph(block.text, block.kind)
        elif isinstance(block, BulletList):
            builder.bullets(block)
    builder.story += [Spacer(1, 14), P("Contents", styles["h2"])]
    sub_style = styles["contents"].clone("c2", leftIndent=26, fontSize=8)
    for section in document.sections:
        builder.story.append(P(_text(section.title), styles["contents"]))
        subs = [s.title for s in section.blocks if isinstance(s, Section)]
        if section.anchor in ("per-run", "provenance") and subs:  # one entry per run: one line here
            builder.story.append(P(_text(f"{len(subs)} runs: {', '.join(t.removeprefix('Run ') for t in subs)}"),
                                   sub_style))
        else:
            builder.story += [P(_text(title), sub_style) for title in subs]
    if document.footer:
        builder.story += [Spacer(1, 14), P(_text(document.footer), styles["caption"])]


def _numbered_canvas(title: str):
    """A canvas class that writes "title — page i of N" at the foot of every page once N is known."""
    from reportlab.pdfgen.canvas import Canvas

    class NumberedCanvas(Canvas):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self._pages: list[dict] = []

        def showPage(self):  # noqa: N802 (ReportLab's name)
            self._pages.append(dict(self.__dict__))
            self._startPage()

        def save(self):
            total = len(self._pages)
            for state in self._pages:
                self.__dict__.update(state)
                width, _ = self._pagesize
                self.setFont(FONT, 7.5)
                self.setFillColorRGB(0.36, 0.4, 0.46)
                self.drawString(MARGIN_PT, MARGIN_PT * 0.55, title)
                self.drawRightString(width - MARGIN_PT, MARGIN_PT * 0.55, f"page {self._pageNumber} of {total}")
                super().showPage()
            super().save()

    return NumberedCanvas


def render_pdf(document: Document, path: Path, *, paper: str = "a4",
               progress: Callable[[str], None] | None = None) -> int:
    """Write ``document`` to ``path`` (the caller makes the write atomic); returns the page count.

    Parameters
    ----------
    document : Document
        With its figures drawn (:func:`pipeline.report.drawing.draw_figures`).
    path : Path
    paper : {"a4", "letter"}
    progress : callable, optional
        Called once with a line of text before the layout.
    """
    from reportlab import rl_config
    from reportlab.platypus import BaseDocTemplate, Frame, PageTemplate

    rl_config.useA85 = 0  # binary streams: ASCII85 (pure Python here) cost most of the layout time
    if paper not in PAPERS:
        raise ValueError(f"paper must be one of {', '.join(PAPERS)}, not {paper!r}")
    _register_fonts()
    size = PAPERS[paper]
    builder = _Builder(size)
    _title_page(builder, document)
    for section in document.sections:
        _walk(builder, section, 1)
    if progress:
        progress(f"PDF: laying out {len(builder.story)} blocks on {paper.upper()} pages")

    class Template(BaseDocTemplate):
        def afterFlowable(self, flowable):  # noqa: N802 (ReportLab's name): bookmarks per heading
            outline = getattr(flowable, "outline", None)
            if outline:
                text, level, key = outline
                self.canv.bookmarkPage(key)
                self.canv.addOutlineEntry(text, key, level=level, closed=level > 0)

    landscape = (size[1], size[0])
    frame = Frame(MARGIN_PT, MARGIN_PT, size[0] - 2 * MARGIN_PT, size[1] - 2 * MARGIN_PT, id="portrait")
    wide = Frame(MARGIN_PT, MARGIN_PT, landscape[0] - 2 * MARGIN_PT, landscape[1] - 2 * MARGIN_PT, id="landscape")
    template = Template(str(path), pagesize=size, leftMargin=MARGIN_PT, rightMargin=MARGIN_PT, topMargin=MARGIN_PT,
                        bottomMargin=MARGIN_PT, title=document.title, creator="flume-pipeline report",
                        pageTemplates=[PageTemplate("portrait", [frame], pagesize=size),
                                       PageTemplate("landscape", [wide], pagesize=landscape)])
    template.build(builder.story, canvasmaker=_numbered_canvas(document.title))
    return template.page
