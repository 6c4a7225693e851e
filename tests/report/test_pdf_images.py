"""PNG figures copied into the PDF as they are: the PDF's image holds exactly the PNG's pixels,
and PNGs a PDF cannot carry so go through ReportLab's own embedding."""
from __future__ import annotations

import io
import shutil
import subprocess

import numpy as np
import pytest
from PIL import Image

from pipeline.report.drawing import compact_png
from pipeline.report.pdf_images import png_figure, png_layout

pypdf = pytest.importorskip("pypdf", reason="pypdf (the [test] extra) reads the PDF's images back")


def _plot_like(seed: int, width: int = 173, height: int = 61) -> np.ndarray:
    """An RGB image of a plot's kind: white ground, a few coloured lines, anti-aliased edges."""
    rng = np.random.default_rng(seed)
    pixels = np.full((height, width, 3), 255, np.uint8)
    for colour in rng.integers(0, 256, (4, 3)):
        rows = np.clip((height / 2 + height / 3 * np.sin(np.arange(width) / rng.uniform(5, 20))).astype(int),
                       0, height - 1)
        pixels[rows, np.arange(width)] = colour
        pixels[np.clip(rows + 1, 0, height - 1), np.arange(width)] = (colour + 255) // 2
    return pixels


def _png(pixels: np.ndarray, mode: str = "RGB") -> bytes:
    buffer = io.BytesIO()
    Image.fromarray(pixels).convert(mode).save(buffer, format="PNG")
    return buffer.getvalue()


def _pdf_with(png: bytes, tmp_path, name: str = "fig") -> bytes:
    from reportlab.platypus import SimpleDocTemplate

    path = tmp_path / "one.pdf"
    width, height = Image.open(io.BytesIO(png)).size
    SimpleDocTemplate(str(path)).build([png_figure(png, width * 0.75, height * 0.75, name=name)])
    return path


@pytest.mark.parametrize("seed", [1, 2])
def test_palette_and_rgb_pngs_are_carried_exactly(tmp_path, seed):
    pixels = _plot_like(seed)
    for png in (compact_png(_png(pixels)), _png(pixels)):  # the report's palette PNG, and plain RGB
        layout = png_layout(png)
        assert layout is not None and (layout.width, layout.height) == (pixels.shape[1], pixels.shape[0])
        path = _pdf_with(png, tmp_path)
        images = pypdf.PdfReader(path).pages[0].images
        assert len(images) == 1
        shown = np.asarray(images[0].image.convert("RGB"))
        assert np.array_equal(shown, np.asarray(Image.open(io.BytesIO(png)).convert("RGB")))


def test_a_viewer_draws_the_copied_image(tmp_path):
    if shutil.which("pdftoppm") is None:
        pytest.skip("pdftoppm (poppler-utils) renders the page")
    pixels = np.zeros((40, 80, 3), np.uint8)
    pixels[:, :40] = (200, 30, 30)  # left half red, right half blue
    pixels[:, 40:] = (30, 30, 200)
    path = _pdf_with(compact_png(_png(pixels)), tmp_path)
    done = subprocess.run(["pdftoppm", "-r", "96", "-png", "-singlefile", str(path), str(tmp_path / "page")],
                          capture_output=True)
    assert done.returncode == 0, done.stderr
    page = np.asarray(Image.open(tmp_path / "page.png").convert("RGB")).astype(int)
    red = np.all(np.abs(page - (200, 30, 30)) < 12, axis=2).sum()
    blue = np.all(np.abs(page - (30, 30, 200)) < 12, axis=2).sum()
    assert red > 1000 and blue > 1000 and abs(red - blue) < 0.1 * red


def test_pngs_a_pdf_cannot_carry_as_they_are_use_the_general_path(tmp_path):
    pixels = _plot_like(3)
    rgba = _png(pixels, "RGBA")  # transparency: a soft mask would be needed
    gray16 = io.BytesIO()
    Image.fromarray(pixels[..., 0].astype(np.uint16) * 257).save(gray16, format="PNG")
    for png in (rgba, gray16.getvalue(), b"\x89PNG\r\n\x1a\n" + b"cut"):
        assert png_layout(png) is None
    path = _pdf_with(rgba, tmp_path)
    shown = np.asarray(pypdf.PdfReader(path).pages[0].images[0].image.convert("RGB"))
    assert np.array_equal(shown, pixels)
