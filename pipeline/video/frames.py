"""Frame sources: a video file (``cv2.VideoCapture``), a folder of numbered frames, a multi-page
TIFF stack or a Photron MRAW (:mod:`pipeline.video.native`; Phantom CINE is refused with how to
export it, ``docs/video_formats.md``).

Frames are streamed one at a time, never all held in memory, as grey arrays in their own depth
(uint8 or uint16; colour is converted with OpenCV's luma weights). Timing never
trusts the container: frame ``k`` is at ``k / fps`` on the camera clock with the manifest's
``fps``. Where the source states more, it is checked:

* a folder's file numbers are the frame indices, so a missing number is a dropped frame: its
  index is skipped (timing stays right) and the source is flagged ``frames_dropped``;
* a TIFF stack's frame times, when it states them, time its pages (gaps: ``frames_dropped``;
  times that do not advance: an :class:`InputError` naming the page);
* a video file's presentation timestamps (``CAP_PROP_POS_MSEC``), when they advance, are checked
  for gaps (dropped frames, ``frames_dropped``) and repeats (``frames_duplicated``); timestamps
  that are not finite, or that do not advance on the whole, tell nothing and are not used.

What a file states is validated before it is used: a container's frame count
(``CAP_PROP_FRAME_COUNT``, an estimate used only until the stream is read) counts when it is a
finite number from 1 to :data:`MAX_FRAMES`, else it is taken as 1; every frame must have the
pixel format the source opened with (8- or 16-bit unsigned, grey, BGR or BGRA) and its size,
else the source is an :class:`InputError` naming the file and the frame.
"""
from __future__ import annotations

import re
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from pipeline.errors import InputError
from pipeline.video import native
from pipeline.video.native import MAX_FRAMES

FRAME_SUFFIXES = (".png", ".tif", ".tiff", ".bmp", ".jpg", ".jpeg")
#: Pixel depths and channel counts a frame may have.
_DEPTHS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}
_CHANNELS = (1, 3, 4)
_NUMBER = re.compile(r"(\d+)(?=\.[^.]+$)")


@dataclass
class FrameSource:
    """A stream of frames with their indices on the camera clock.

    Attributes
    ----------
    path : Path
    kind : str
        ``"video"``, ``"folder"``, ``"stack"`` (TIFF) or ``"mraw"``.
    indices : ndarray of int
        Camera-clock frame index of each frame in the stream order (``k / fps`` is its time).
    shape : (int, int)
        Frame rows and columns.
    bit_depth : int
        8 or 16.
    flags : list of str
    """

    path: Path
    kind: str
    indices: np.ndarray
    shape: tuple[int, int]
    bit_depth: int
    flags: list[str] = field(default_factory=list)
    luma_plane: bool = False  # a video decoded straight to its luma plane
    _files: list[Path] = field(default_factory=list, repr=False)
    # native sources: (camera-clock index, raw frame in OpenCV order, which frame) per frame
    _stream: Callable[[], Iterator[tuple[int, np.ndarray, str]]] | None = field(default=None,
                                                                               repr=False)
    name: str = ""  # the file as the user knows it, for messages

    def __len__(self) -> int:
        return len(self.indices)

    def frames(self) -> Iterator[tuple[int, np.ndarray]]:
        """``(camera-clock index, grey frame)`` in order, read lazily.

        For a video file, streaming also checks the timestamps; afterwards ``indices`` holds
        the frames actually decoded and ``flags`` what the timestamps showed.
        """
        if self.kind == "folder":
            for index, path in zip(self.indices, self._files, strict=True):
                yield int(index), self._checked(_grey(_imread(path)), path.name)
            return
        if self._stream is not None:
            shown = self.name or self.path
            for index, image, which in self._stream():
                grey = _grey(_checked_pixels(image, shown, which))
                yield index, self._checked(grey, which)
            return
        import cv2

        cap = _capture(self.path, self.luma_plane)
        stamps = []
        try:
            while True:
                ok, frame = cap.read()
                if not ok:
                    break
                stamps.append(cap.get(cv2.CAP_PROP_POS_MSEC))
                which = f"frame {len(stamps) - 1}"
                yield len(stamps) - 1, self._checked(_grey(_checked_pixels(frame, self.path,
                                                                           which)), which)
        finally:
            cap.release()
            self.indices = np.arange(len(stamps))
            self.flags += [f for f in _timestamp_flags(np.array(stamps)) if f not in self.flags]

    def _checked(self, frame: np.ndarray, which: str) -> np.ndarray:
        """The frame, if it has the source's size and depth; else an :class:`InputError`."""
        if frame.shape != self.shape or _DEPTHS.get(frame.dtype) != self.bit_depth:
            raise InputError(self.name or self.path, which, f"a {frame.shape[1]}x{frame.shape[0]} "
                             f"{frame.dtype} frame in a source of {self.shape[1]}x"
                             f"{self.shape[0]} {self.bit_depth}-bit frames")
        return frame


def open_frames(path: Path, *, file: str, field: str = "video.file",
                fps: float | None = None) -> FrameSource:
    """Open a video file, a folder of numbered frames, a TIFF stack or an MRAW and check what it
    holds.

    ``fps`` is the manifest's frame rate: a TIFF stack's frame times are put on the frame clock
    with it, and an MRAW header's record rate must agree with it.

    Raises
    ------
    InputError
        Naming ``file`` and ``field``: unreadable, empty, or frames of differing sizes.
    """
    if path.is_dir():
        return _open_folder(path, file, field)
    if not path.is_file():
        raise InputError(file, field, "no such video file or frame folder")
    suffix = path.suffix.lower()
    if suffix in native.CINE_SUFFIXES:
        raise InputError(file, field, "Phantom CINE is not read: export the recording from PCC "
                         "as a TIFF stack, a folder of TIFF frames or an MRAW "
                         "(docs/video_formats.md)")
    if suffix in native.STACK_SUFFIXES:
        return FrameSource(path=path, name=file, **native.open_stack(path, file, field, fps))
    if suffix in native.MRAW_SUFFIXES:
        return FrameSource(path=path, name=file, **native.open_mraw(path, file, field, fps))
    return _open_video(path, file, field)


def _open_folder(path: Path, file: str, field: str) -> FrameSource:
    numbered = []
    for child in path.iterdir():
        match = _NUMBER.search(child.name)
        if child.suffix.lower() in FRAME_SUFFIXES and match:
            numbered.append((int(match.group(1)), child))
    if not numbered:
        raise InputError(file, field, f"folder holds no numbered frames ({', '.join(FRAME_SUFFIXES)})")
    numbered.sort()
    numbers = np.array([n for n, _ in numbered])
    if len(np.unique(numbers)) != len(numbers):
        raise InputError(file, field, "two frame files share a number")
    first = _grey(_imread(numbered[0][1]))
    flags = ["frames_dropped"] if np.any(np.diff(numbers) > 1) else []
    return FrameSource(
        path=path, kind="folder", indices=numbers - numbers[0], shape=first.shape,
        bit_depth=_DEPTHS[first.dtype], flags=flags, _files=[p for _, p in numbered],
    )


def _capture(path: Path, luma: bool):
    """A VideoCapture; with ``luma``, FFmpeg hands out the decoded luma plane itself (no
    conversion to BGR and back to grey: the analysis wants exactly that plane)."""
    import cv2

    if luma:
        return cv2.VideoCapture(str(path), cv2.CAP_FFMPEG, (cv2.CAP_PROP_CONVERT_RGB, 0))
    return cv2.VideoCapture(str(path))


def _open_video(path: Path, file: str, field: str) -> FrameSource:
    import cv2

    for luma in (True, False):
        cap = _capture(path, luma)
        try:
            ok, frame = cap.read() if cap.isOpened() else (False, None)
            # the luma plane must come as one channel of the frame's full size, else decode to BGR
            if luma and not (ok and frame.ndim == 2 and frame.shape[0] * frame.shape[1] > 0):
                continue
            if not cap.isOpened():
                raise InputError(file, field, "not a video OpenCV can open")
            if not ok:
                raise InputError(file, field, "the video holds no readable frame")
            # the container's count is an estimate; the stream itself has the last word
            count = _frame_count(cap.get(cv2.CAP_PROP_FRAME_COUNT))
        finally:
            cap.release()
        grey = _grey(_checked_pixels(frame, file, field))
        return FrameSource(path=path, kind="video", indices=np.arange(count), shape=grey.shape,
                           bit_depth=_DEPTHS[grey.dtype], luma_plane=luma)
    raise AssertionError("unreachable")  # the BGR attempt returns or raises


def _frame_count(claimed: float) -> int:
    """A container's frame count if it is plausible (module docstring), else 1."""
    if not (np.isfinite(claimed) and 1 <= claimed <= MAX_FRAMES):
        return 1
    return int(claimed)


def _timestamp_flags(stamps_ms: np.ndarray) -> list[str]:
    steps = np.diff(stamps_ms)
    if len(steps) < 2 or not np.any(steps):  # the container gives no timestamps
        return []
    if not np.isfinite(stamps_ms).all():
        return []  # corrupt timestamps tell nothing (timing is k / fps anyway)
    typical = np.median(steps)
    if not typical > 0:
        return []  # timestamps that do not advance on the whole: not a clock
    flags = []
    if np.any(steps > 1.5 * typical):
        flags.append("frames_dropped")
    if np.any(steps <= 0.5 * typical):
        flags.append("frames_duplicated")
    return flags


def _imread(path: Path) -> np.ndarray:
    import cv2

    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise InputError(path, "", "unreadable image")
    return _checked_pixels(image, path, "")


def _checked_pixels(image: np.ndarray, file, field: str) -> np.ndarray:
    """The image if its pixels are 8- or 16-bit unsigned, grey, BGR or BGRA (what the analysis
    takes); else an :class:`InputError` (a float or 32-bit TIFF, a two-channel PNG ...)."""
    channels = 1 if image.ndim == 2 else image.shape[2] if image.ndim == 3 else 0
    if image.dtype not in _DEPTHS or channels not in _CHANNELS or min(image.shape[:2]) < 1:
        raise InputError(file, field, f"unsupported pixels: {image.dtype} with {channels} "
                         "channels; frames must be 8- or 16-bit unsigned grey, BGR or BGRA")
    return image


def _grey(frame: np.ndarray) -> np.ndarray:
    """One grey channel in the frame's own depth (uint8 or uint16).

    Grey video in a colour container (codecs such as MJPG decode to three equal channels) gives
    its green channel, which is then the luma itself; true colour is converted with OpenCV's
    luma weights.
    """
    import cv2

    if frame.ndim == 3 and frame.shape[2] == 1:
        return frame[:, :, 0]
    if frame.ndim == 3:
        green = cv2.extractChannel(frame, 1)
        corner = frame[:8, :8]
        if np.array_equal(corner[..., 0], corner[..., 1]) and np.array_equal(corner[..., 1], corner[..., 2]):
            return green
        code = cv2.COLOR_BGRA2GRAY if frame.shape[2] == 4 else cv2.COLOR_BGR2GRAY
        frame = cv2.cvtColor(frame, code)
    return frame
