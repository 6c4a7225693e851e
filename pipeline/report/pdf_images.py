"""PNG figures placed in the PDF as they are: their compressed data copied, not re-encoded.

ReportLab embeds a PNG by decoding it to RGB and deflating that again, which was most of the
layout time of a many-run report (the same pixels compressed at every build). A PDF image can
instead carry the PNG's own deflated rows: the PNG predictors are a PDF decode parameter
(``/DecodeParms << /Predictor 15 ... >>``, PDF 1.7 reference, 7.4.4.4), and a palette image is an
``/Indexed`` colour space over the PNG's palette (8.6.6.3). :func:`png_layout` accepts the PNGs
that can be carried so (8 bits, palette or RGB, not interlaced, no transparency);
:class:`PngFigure` draws one, and any other PNG goes through ReportLab's own path.
"""
from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass

_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: PNG colour types carried as they are: palette (one index per pixel) and RGB.
_COLOURS = {3: 1, 2: 3}


@dataclass(frozen=True)
class PngLayout:
    """What a PDF image needs of a PNG: size, channels, palette and the deflated rows."""

    width: int
    height: int
    colours: int
    palette: bytes
    data: bytes


def png_layout(png: bytes) -> PngLayout | None:
    """The PNG's layout when a PDF can carry its data as they are, else None."""
    if not png.startswith(_SIGNATURE):
        return None
    pos, header, palette, idat = len(_SIGNATURE), None, b"", []
    while pos + 8 <= len(png):
        length, kind = struct.unpack(">I4s", png[pos:pos + 8])
        body = png[pos + 8:pos + 8 + length]
        if len(body) != length or zlib.crc32(kind + body) != struct.unpack(">I", png[pos + 8 + length:pos + 12 + length])[0]:
            return None  # cut or corrupt: let the general path say so
        if kind == b"IHDR":
            header = struct.unpack(">IIBBBBB", body)
        elif kind == b"PLTE":
            palette = body
        elif kind == b"tRNS":
            return None  # transparency would need a soft mask
        elif kind == b"IDAT":
            idat.append(body)
        elif kind == b"IEND":
            break
        pos += 12 + length
    if header is None or not idat:
        return None
    width, height, depth, colour, _, _, interlace = header
    if depth != 8 or colour not in _COLOURS or interlace or (colour == 3 and not palette):
        return None
    return PngLayout(width, height, _COLOURS[colour], palette, b"".join(idat))


def _xobject(name: str, layout: PngLayout):
    from reportlab.pdfbase.pdfdoc import (
        PDFArray,
        PDFDictionary,
        PDFImageXObject,
        PDFName,
        PDFStream,
    )

    class PngXObject(PDFImageXObject):
        """An image XObject whose stream is the PNG's deflated rows with its predictors."""

        def __init__(self) -> None:
            super().__init__(name)
            self.width, self.height, self.bitsPerComponent = layout.width, layout.height, 8
            self.streamContent = layout.data

        def format(self, document):
            stream = PDFStream(content=layout.data)
            entries = stream.dictionary
            entries["Type"], entries["Subtype"] = PDFName("XObject"), PDFName("Image")
            entries["Width"], entries["Height"], entries["BitsPerComponent"] = layout.width, layout.height, 8
            if layout.colours == 1:
                entries["ColorSpace"] = PDFArray([PDFName("Indexed"), PDFName("DeviceRGB"),
                                                  len(layout.palette) // 3 - 1, b"<" + layout.palette.hex().encode() + b">"])
            else:
                entries["ColorSpace"] = PDFName("DeviceRGB")
            entries["Filter"] = PDFName("FlateDecode")
            entries["DecodeParms"] = PDFDictionary({"Predictor": 15, "Colors": layout.colours,
                                                    "BitsPerComponent": 8, "Columns": layout.width})
            entries["Length"] = len(layout.data)
            stream.filters = ()  # the data are deflated already: no filter of ReportLab's own
            return stream.format(document)

    return PngXObject()


def png_figure(png: bytes, width: float, height: float, name: str):
    """A flowable drawing ``png`` at ``width`` x ``height`` points: its data copied when a PDF can
    carry them (:func:`png_layout`), else through ReportLab's :class:`~reportlab.platypus.Image`.
    ``name`` identifies the image in the file (equal names: one image, drawn twice)."""
    import io

    from reportlab.platypus import Flowable, Image

    layout = png_layout(png)
    if layout is None:
        image = Image(io.BytesIO(png), width=width, height=height)
        image.hAlign = "CENTER"
        return image

    class PngFigure(Flowable):
        def wrap(self, available_width, available_height):
            return width, height

        def draw(self):
            # the steps of reportlab's Canvas.drawImage, with an image object of our own
            canvas = self.canv
            key = canvas._doc.getXObjectName(name)
            if canvas._doc.idToObject.get(key) is None:
                image = _xobject(name, layout)
                canvas._setXObjects(image)
                canvas._doc.Reference(image, key)
                canvas._doc.addForm(name, image)
            canvas.saveState()
            canvas.scale(width, height)
            canvas._code.append(f"/{key} Do")
            canvas.restoreState()
            canvas._formsinuse.append(name)

    figure = PngFigure()
    figure.hAlign = "CENTER"
    return figure
