"""Camera-native video: multi-page TIFF stacks (tifffile) and Photron MRAW (pyMRAW).

Both are streamed one frame at a time and handed to :class:`~pipeline.video.frames.FrameSource`,
which checks every frame's size and depth as for any other source. Formats and conventions are
in ``docs/video_formats.md``; in short:

* **TIFF stack** (``.tif``/``.tiff``): every page a frame, 8- or 16-bit, grey (min-is-black or
  min-is-white) or RGB(A), contiguous or planar. Pages are read one by one from
  :class:`tifffile.TiffFile` without keeping them. Frame times, when the file states them: the
  OME-XML ``Plane/@DeltaT`` of a single-image OME-TIFF, else a per-page ImageDescription that is
  a JSON object with ``"t_s"`` (seconds; what ``tifffile`` writes for ``description=`` or
  ``metadata=``). A timed page's camera-clock index is ``round((t - t_0) fps)``; a gap of more
  than 1.5 frame periods is flagged ``frames_dropped``; times that do not advance by at least
  half a period are an :class:`InputError` naming the page. Without times, page ``k`` is frame
  ``k``. Anything tifffile reports while reading the page chain (a truncated or corrupt file)
  and any strip or tile lying past the end of the file is an :class:`InputError`, never a
  silently shorter video.
* **Photron MRAW**: the ``.cihx``/``.cih`` header beside the ``.mraw`` (either may be named)
  gives frame count, size and bit depth; its record rate must agree with the manifest's fps to
  0.1 %. 8- and 16-bit frames are memory-mapped by pyMRAW's loader, 12-bit packed frames are
  unpacked one at a time. 16-bit frames holding fewer effective bits on the low side, and
  12-bit packed ones, are shifted up to the 16-bit scale (the MSB-aligned convention of 16-bit
  TIFFs), so noise floors scaled for 16 bits hold. pyMRAW is the optional extra ``camera``.
"""
from __future__ import annotations

import json
import logging
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from pipeline.errors import InputError

#: Most frames a video source may hold or claim (an hour at 2,800 fps): a container's or a
#: stack's count beyond it is corrupt (frames, :mod:`pipeline.video.frames`, and stacks and
#: MRAWs here).
MAX_FRAMES = 10_000_000

STACK_SUFFIXES = (".tif", ".tiff")
MRAW_SUFFIXES = (".cihx", ".cih", ".mraw")
CINE_SUFFIXES = (".cine",)
#: the manifest's fps and a camera header's record rate may differ by this share at most
FPS_TOLERANCE = 1e-3
#: a timed frame's gap beyond this many periods is a dropped frame
DROP_GAP_PERIODS = 1.5
_DELTA_T_UNITS = {"s": 1.0, "ms": 1e-3, "µs": 1e-6, "us": 1e-6, "ns": 1e-9}

Stream = Callable[[], Iterator[tuple[int, np.ndarray, str]]]


def video_files(path: Path) -> list[Path]:
    """The files whose bytes make a video file's frames (for the ingest fingerprint): an MRAW
    named by its header (or the reverse) is the pair; any other file is itself."""
    if path.suffix.lower() in MRAW_SUFFIXES and path.is_file():
        try:
            header, data = _mraw_pair(path, str(path), "")
        except InputError:
            return [path]
        return [header, data]
    return [path]


def reader_of(path: Path) -> str:
    """The library (with version) that reads a video path, for the run file's provenance."""
    suffix = path.suffix.lower()
    if suffix in STACK_SUFFIXES and not path.is_dir():
        import tifffile

        return f"tifffile {tifffile.__version__}"
    if suffix in MRAW_SUFFIXES:
        try:
            import pyMRAW
        except ImportError:
            return "pyMRAW (not installed)"
        return f"pyMRAW {pyMRAW.__version__}"
    import cv2

    return f"opencv {cv2.__version__}"


# --------------------------------------------------------------------------------------------
# TIFF stacks
# --------------------------------------------------------------------------------------------


@contextmanager
def _tifffile_problems():
    """Collect what tifffile logs (it logs, rather than raises, a broken page chain and drops
    the pages after it)."""
    records: list[str] = []

    class Collect(logging.Handler):
        def emit(self, record):
            records.append(record.getMessage())

    logger = logging.getLogger("tifffile")
    handler = Collect(logging.WARNING)
    logger.addHandler(handler)
    try:
        yield records
    finally:
        logger.removeHandler(handler)


def _clean(message: str) -> str:
    """tifffile's message without its object repr (``<tifffile.TiffPages @8> ...``)."""
    return re.sub(r"<tifffile\.\w+ @\d+>\s*", "", message).strip()


def open_stack(path: Path, file: str, field: str, fps: float | None) -> dict:
    """A TIFF stack's shape, depth, frame indices and flags, and a stream of its pages.

    Returns the keyword arguments of a :class:`FrameSource` (kind ``"stack"``).

    Raises
    ------
    InputError
        Naming ``file`` and the page: not a TIFF, truncated, pages of differing size, pixel
        format or photometric, an unsupported photometric, bad or non-advancing frame times.
    """
    import tifffile


    try:
        with _tifffile_problems() as problems, tifffile.TiffFile(path) as tif:
            tif.pages.cache = False  # a page is read when streamed, never all kept
            count = len(tif.pages)
            if problems:
                raise InputError(file, field, f"corrupt or truncated TIFF: {_clean(problems[0])}")
            if count < 1:
                raise InputError(file, field, "the TIFF holds no page")
            if count > MAX_FRAMES:
                raise InputError(file, field, f"{count} pages; at most {MAX_FRAMES} frames are "
                                 "read")
            size = path.stat().st_size
            first = _page_layout(tif.pages[0], file, 0, size)
            descriptions = [tif.pages[0].description]
            for k in range(1, count):
                page = tif.pages[k]
                layout = _page_layout(page, file, k, size)
                if layout != first:
                    raise InputError(file, f"page {k}", f"{_describe(layout)} in a stack of "
                                     f"{_describe(first)} pages")
                descriptions.append(page.description)
            if problems:
                raise InputError(file, field, f"corrupt or truncated TIFF: {_clean(problems[0])}")
            times = _ome_times(tif, count, file) if tif.is_ome else None
    except InputError:
        raise
    except Exception as exc:  # TiffFileError, struct.error, ValueError ... from a corrupt file
        raise InputError(file, field, f"not a readable TIFF ({type(exc).__name__}: "
                         f"{_clean(str(exc))})") from None
    if times is None:
        times = _description_times(descriptions, file)
    indices, flags = (np.arange(count), []) if times is None else _timed_indices(times, fps, file)
    shape, dtype, _, _ = first

    def stream() -> Iterator[tuple[int, np.ndarray, str]]:
        try:
            tif = tifffile.TiffFile(path)
        except tifffile.TiffFileError as exc:  # replaced since it was opened
            raise InputError(file, field, f"not a readable TIFF ({_clean(str(exc))})") from None
        with _tifffile_problems() as problems, tif:
            tif.pages.cache = False
            for k, index in enumerate(indices):
                which = f"page {k}"
                page = None
                try:
                    page = tif.pages[k]
                    image = _opencv_order(page.asarray(), page)
                except Exception as exc:
                    image = None if page is None else _opencv_page(path, k, page, exc)
                    if image is None:
                        raise InputError(file, which, f"unreadable page ({type(exc).__name__}: "
                                         f"{_clean(str(exc))})") from None
                if problems:
                    raise InputError(file, which, f"corrupt TIFF: {_clean(problems[0])}")
                yield int(index), image, which

    return {"kind": "stack", "indices": indices, "shape": shape[:2],
            "bit_depth": 8 if dtype == np.uint8 else 16, "flags": flags, "_stream": stream}


def _page_layout(page, file: str, k: int, file_size: int) -> tuple:
    """What a page's frame will be: (rows, columns), dtype, samples, photometric; checked to be
    a format the analysis takes and its data to lie inside the file."""
    from tifffile import PHOTOMETRIC

    which = f"page {k}"
    if not hasattr(page, "photometric"):  # pragma: no cover - only with useframes
        raise InputError(file, which, "not a full TIFF page")
    dtype = np.dtype(page.dtype) if page.dtype is not None else None
    if dtype not in (np.dtype(np.uint8), np.dtype(np.uint16)):
        raise InputError(file, which, f"unsupported pixels: {dtype} ({page.bitspersample} bits "
                         "per sample); frames must be 8- or 16-bit unsigned")
    photometric = PHOTOMETRIC(page.photometric)
    samples = int(page.samplesperpixel)
    grey = photometric in (PHOTOMETRIC.MINISBLACK, PHOTOMETRIC.MINISWHITE) and samples == 1
    colour = photometric == PHOTOMETRIC.RGB and samples in (3, 4)
    if not (grey or colour):
        raise InputError(file, which, f"unsupported photometric {photometric.name} with {samples} "
                         "samples; frames must be grey or RGB(A)")
    ends = [o + n for o, n in zip(page.dataoffsets, page.databytecounts, strict=False) if n]
    if not ends or max(ends) > file_size:
        raise InputError(file, which, "truncated TIFF: the page's image data lie past the end of "
                         f"the file ({file_size} bytes)")
    return (int(page.imagelength), int(page.imagewidth)), dtype, samples, photometric.name


def _describe(layout: tuple) -> str:
    (rows, cols), dtype, samples, photometric = layout
    return f"{cols}x{rows} {dtype} {photometric} ({samples} samples)"


def _opencv_order(image: np.ndarray, page) -> np.ndarray:
    """A decoded page as OpenCV orders pixels: grey, BGR or BGRA, min-is-black."""
    from tifffile import PHOTOMETRIC, PLANARCONFIG

    image = np.squeeze(image) if image.ndim > 3 else image
    if image.ndim == 3 and page.planarconfig == PLANARCONFIG.SEPARATE:
        image = np.moveaxis(image, 0, -1)
    if PHOTOMETRIC(page.photometric) == PHOTOMETRIC.MINISWHITE:
        return np.invert(image)
    if image.ndim == 3:  # RGB(A) -> BGR(A), the order the luma conversion expects
        image = image[..., [2, 1, 0, 3][: image.shape[2]]]
    return np.ascontiguousarray(image)


def _opencv_page(path: Path, k: int, page, error: Exception) -> np.ndarray | None:
    """Page ``k`` decoded by OpenCV's libtiff, for compressions tifffile decodes only with
    imagecodecs (LZW, the default of OpenCV's and many tools' TIFFs); None if that fails too."""
    import cv2
    from tifffile import PHOTOMETRIC

    if "imagecodecs" not in str(error) or PHOTOMETRIC(page.photometric) == PHOTOMETRIC.MINISWHITE:
        return None
    ok, mats = cv2.imreadmulti(str(path), k, 1, flags=cv2.IMREAD_UNCHANGED)
    return mats[0] if ok and len(mats) == 1 else None  # already grey, BGR or BGRA


def _description_times(descriptions: list[str], file: str) -> np.ndarray | None:
    """Per-page ``{"t_s": ...}`` JSON descriptions: every page has one, or none does."""
    times = []
    for k, text in enumerate(descriptions):
        t = None
        if text and text.lstrip().startswith("{"):
            try:
                data = json.loads(text)
            except ValueError:
                data = None
            if isinstance(data, dict) and "t_s" in data:
                t = data["t_s"]
                if isinstance(t, bool) or not isinstance(t, int | float) or not math.isfinite(t):
                    raise InputError(file, f"page {k}", f"frame time t_s = {t!r} is not a finite "
                                     "number of seconds")
        times.append(t)
    stated = [t is not None for t in times]
    if not any(stated):
        return None
    if not all(stated):
        missing = stated.index(False)
        raise InputError(file, f"page {missing}", "no frame time (ImageDescription JSON with "
                         "'t_s') while other pages state one")
    return np.array(times, dtype=float)


def _ome_times(tif, count: int, file: str) -> np.ndarray | None:
    """``DeltaT`` of a single-image OME-TIFF's planes, one plane a page in T order, s."""
    try:
        root = ET.fromstring(tif.ome_metadata)
    except ET.ParseError as exc:
        raise InputError(file, "page 0", f"unreadable OME-XML ({exc})") from None
    ns = {"ome": root.tag[1:].split("}")[0]} if root.tag.startswith("{") else {"ome": ""}
    images = root.findall("ome:Image", ns) if ns["ome"] else root.findall("Image")
    pixels = [im.find("ome:Pixels", ns) if ns["ome"] else im.find("Pixels") for im in images]
    planes = [p for px in pixels if px is not None
              for p in (px.findall("ome:Plane", ns) if ns["ome"] else px.findall("Plane"))]
    timed = [p for p in planes if p.get("DeltaT") is not None]
    if not timed:
        return None
    single = all(p.get("TheZ", "0") == "0" and p.get("TheC", "0") == "0" for p in timed)
    if len(images) != 1 or len(timed) != count or not single:
        raise InputError(file, "page 0", f"OME-XML states DeltaT for {len(timed)} planes of "
                         f"{len(images)} images; a stack's times need one T plane a page "
                         f"({count} pages, one image, one Z and C plane a time)")
    times = np.full(count, np.nan)
    for p in timed:
        unit = p.get("DeltaTUnit", "s")
        if unit not in _DELTA_T_UNITS:
            raise InputError(file, "page 0", f"OME-XML DeltaTUnit {unit!r} is not one of "
                             f"{sorted(_DELTA_T_UNITS)}")
        try:
            k, t = int(p.get("TheT", "0")), float(p.get("DeltaT")) * _DELTA_T_UNITS[unit]
        except ValueError:
            raise InputError(file, "page 0", f"OME-XML Plane TheT={p.get('TheT')!r} DeltaT="
                             f"{p.get('DeltaT')!r} is not a number") from None
        if not 0 <= k < count or not math.isfinite(t) or not np.isnan(times[k]):
            raise InputError(file, f"page {k}", f"OME-XML Plane TheT={k} DeltaT="
                             f"{p.get('DeltaT')!r}: TheT out of range or repeated, or DeltaT not "
                             "finite")
        times[k] = t
    return times


def _timed_indices(times: np.ndarray, fps: float | None, file: str) -> tuple[np.ndarray, list[str]]:
    """Camera-clock indices of timed frames, and ``frames_dropped`` when a gap shows.

    Without ``fps`` (a reader that only wants the frames) the median step is the period."""
    steps = np.diff(times)
    if fps is None:
        typical = float(np.median(steps)) if steps.size else 0.0
        fps = 1.0 / typical if typical > 0 else 1.0
    period = 1.0 / fps
    bad = np.flatnonzero(~(steps >= 0.5 * period))
    if bad.size:
        k = int(bad[0]) + 1
        raise InputError(file, f"page {k}", f"frame time {times[k]:.9g} s does not advance on page "
                         f"{k - 1}'s {times[k - 1]:.9g} s by half a frame period ({period:.6g} s)")
    indices = np.rint((times - times[0]) * fps).astype(np.int64)
    flags = ["frames_dropped"] if np.any(steps > DROP_GAP_PERIODS * period) else []
    return indices, flags


# --------------------------------------------------------------------------------------------
# Photron MRAW
# --------------------------------------------------------------------------------------------


def _pymraw(file: str):
    try:
        import pyMRAW
    except ImportError:
        raise InputError(file, "", "reading Photron MRAW needs pyMRAW: "
                         "pip install flume-pipeline[camera]") from None
    return pyMRAW


def _mraw_pair(path: Path, file: str, field: str) -> tuple[Path, Path]:
    """(header, data) of an MRAW named by either; the .cihx header before a .cih."""
    if path.suffix.lower() == ".mraw":
        for suffix in (".cihx", ".cih"):
            for candidate in (path.with_suffix(suffix), path.with_suffix(suffix.upper())):
                if candidate.is_file():
                    return candidate, path
        raise InputError(file, field, "no .cihx or .cih header beside the .mraw")
    for candidate in (path.with_suffix(".mraw"), path.with_suffix(".MRAW")):
        if candidate.is_file():
            return path, candidate
    raise InputError(file, field, "no .mraw data file beside the header")


def open_mraw(path: Path, file: str, field: str, fps: float | None) -> dict:
    """A Photron MRAW's shape, depth and frame stream (:class:`FrameSource` keyword arguments,
    kind ``"mraw"``).

    Raises
    ------
    InputError
        Naming ``file``: pyMRAW missing, header unreadable or implausible, colour, a record
        rate off the manifest's fps, data shorter or longer than the header says.
    """

    pymraw = _pymraw(file)
    header, data = _mraw_pair(path, file, field)
    shown_header = str(Path(file).with_name(header.name))
    try:
        cih = pymraw.get_cih(str(header))
    except Exception as exc:  # pyMRAW raises bare Exceptions (and KeyErrors on missing keys)
        raise InputError(shown_header, "", f"unreadable Photron header ({type(exc).__name__}: "
                         f"{exc})") from None
    # pyMRAW's own check_exceptions warns of any depth but 12 bits and cannot format its errors
    file_format = str(cih.get("File Format", "")).strip()
    if file_format.lower() != "mraw":
        raise InputError(shown_header, "File Format", f"{file_format!r}: only MRAW data are read "
                         "(a Photron TIFF export is read as a TIFF stack or frame folder)")
    try:
        rate = float(cih["Record Rate(fps)"])
        count, rows, cols = (int(cih[k]) for k in ("Total Frame", "Image Height", "Image Width"))
        bits = int(cih["Color Bit"])
        effective = int(cih.get("EffectiveBit Depth", bits))
        side = str(cih.get("EffectiveBit Side", "Lower")).strip().lower()
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(shown_header, "", f"incomplete Photron header ({exc})") from None
    colour = str(cih.get("Color Type", "Mono")).strip().lower()
    if not colour.startswith("mono") or _cihx_colour(header):
        raise InputError(shown_header, "Color Type", "colour MRAW is not read; export "
                         "monochrome, or a TIFF stack (docs/video_formats.md)")
    if not (1 <= count <= MAX_FRAMES and rows >= 1 and cols >= 1 and bits in (8, 12, 16)
            and 1 <= effective <= bits and side in ("lower", "higher")):
        raise InputError(shown_header, "", f"implausible header: {count} frames of {cols}x{rows} "
                         f"at {bits} bits ({effective} effective, {side} side)")
    if fps is not None and not (math.isfinite(rate) and abs(rate - fps) <= FPS_TOLERANCE * fps):
        raise InputError(shown_header, "Record Rate(fps)", f"the camera recorded at {rate:g} "
                         f"frames/s but video.fps is {fps:g}: correct the manifest (or the header)")
    frame_bytes = rows * cols * bits // 8
    if rows * cols * bits % 8:
        raise InputError(shown_header, "", "a 12-bit frame of an odd pixel count")
    size = data.stat().st_size
    if size != count * frame_bytes:
        shown_data = str(Path(file).with_name(data.name))
        raise InputError(shown_data, "", f"{size} bytes, but the header's {count} frames of "
                         f"{cols}x{rows} at {bits} bits need {count * frame_bytes}"
                         f"{' (truncated)' if size < count * frame_bytes else ''}")
    # 16-bit frames on the 16-bit scale: shift low-side effective bits up (module docstring)
    shift = 0 if bits == 8 or side == "higher" else 16 - (effective if bits == 16 else 12)

    def stream() -> Iterator[tuple[int, np.ndarray, str]]:
        if bits == 12:
            raw = np.memmap(data, dtype=np.uint8, mode="r")
            frames = (raw[k * frame_bytes:(k + 1) * frame_bytes] for k in range(count))
        else:
            stack = pymraw.load_images(str(data), rows, cols, count, bits, roll_axis=False)
            frames = (stack[k] for k in range(count))
        for k, frame in enumerate(frames):
            image = _unpack12(frame, rows, cols) if bits == 12 else np.array(frame)
            if shift:
                image <<= np.uint16(shift)
            yield k, image, f"frame {k}"

    return {"kind": "mraw", "indices": np.arange(count), "shape": (rows, cols),
            "bit_depth": 8 if bits == 8 else 16, "flags": [], "_stream": stream}


def _cihx_colour(header: Path) -> bool:
    """A .cihx whose colour info says colour (pyMRAW's header dict leaves it out)."""
    if header.suffix.lower() != ".cihx":
        return False
    text = header.read_text(encoding="utf-8", errors="ignore")
    match = re.search(r"<colorInfo>.*?<type>\s*([^<]*?)\s*</type>", text, re.S)
    return bool(match) and not match.group(1).lower().startswith("mono")


def _unpack12(packed: np.ndarray, rows: int, cols: int) -> np.ndarray:
    """One 12-bit packed frame (two pixels in three bytes, big-endian nibbles, as pyMRAW reads
    them) as uint16."""
    b = np.asarray(packed, dtype=np.uint16).reshape(-1, 3)
    out = np.empty((b.shape[0], 2), dtype=np.uint16)
    out[:, 0] = (b[:, 0] << 4) | (b[:, 1] >> 4)
    out[:, 1] = ((b[:, 1] & 0xF) << 8) | b[:, 2]
    return out.reshape(rows, cols)
