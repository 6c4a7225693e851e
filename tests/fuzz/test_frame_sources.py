"""Frame sources on odd inputs: what a file states is validated, a bad frame is an InputError
naming it, never a crash further down the analysis."""
from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from pipeline.errors import InputError
from pipeline.video import frames
from pipeline.video.frames import open_frames


def _folder(tmp_path: Path, images: list[np.ndarray], ext: str = ".png") -> Path:
    folder = tmp_path / "frames"
    folder.mkdir()
    for k, image in enumerate(images):
        assert cv2.imwrite(str(folder / f"frame_{k:05d}{ext}"), image)
    return folder


def _grey8(value: int, shape=(24, 32)) -> np.ndarray:
    return np.full(shape, value, np.uint8)


def test_a_16_bit_frame_among_8_bit_frames_is_an_error_naming_it(tmp_path):
    images = [_grey8(10), _grey8(20), np.full((24, 32), 3000, np.uint16)]
    source = open_frames(_folder(tmp_path, images), file="frames")
    assert source.bit_depth == 8
    with pytest.raises(InputError) as info:
        list(source.frames())
    assert info.value.field == "frame_00002.png"
    assert "32x24 uint16 frame in a source of 32x24 8-bit frames" in info.value.message


def test_a_frame_of_another_size_is_an_error_naming_it(tmp_path):
    source = open_frames(_folder(tmp_path, [_grey8(10), _grey8(20, (12, 32))]), file="frames")
    with pytest.raises(InputError) as info:
        list(source.frames())
    assert info.value.field == "frame_00001.png" and "32x12" in info.value.message


def test_a_float_tiff_frame_is_unsupported_not_read_as_8_bit(tmp_path):
    folder = _folder(tmp_path, [np.full((24, 32), 0.5, np.float32)], ext=".tif")
    with pytest.raises(InputError) as info:
        open_frames(folder, file="frames")
    assert "unsupported pixels: float32" in info.value.message


def test_colour_and_alpha_frames_become_grey_of_their_depth(tmp_path):
    bgra = np.zeros((24, 32, 4), np.uint16)
    bgra[..., 1] = 1000
    source = open_frames(_folder(tmp_path, [bgra, bgra]), file="frames")
    assert (source.bit_depth, source.shape) == (16, (24, 32))
    (_, first), (_, second) = list(source.frames())
    assert first.dtype == np.uint16 and first.shape == (24, 32) and 0 < first[0, 0] < 1000


@pytest.mark.parametrize("claimed, count", [(float("nan"), 1), (float("inf"), 1), (-5.0, 1),
                                            (0.0, 1), (1e18, 1), (250.0, 250)])
def test_a_container_frame_count_counts_only_when_plausible(claimed, count):
    assert frames._frame_count(claimed) == count


@pytest.mark.parametrize("stamps", [[0.0, 2.0, float("nan"), 6.0], [8.0, 6.0, 4.0, 2.0, 0.0],
                                    [0.0, float("inf"), 4.0, 6.0]],
                         ids=["nan", "backwards", "inf"])
def test_timestamps_that_are_not_a_clock_give_no_flags(stamps):
    assert frames._timestamp_flags(np.array(stamps)) == []


def test_timestamps_with_a_gap_and_a_repeat_are_flagged():
    stamps = np.array([0.0, 2.0, 4.0, 8.0, 8.0, 10.0, 12.0])
    assert frames._timestamp_flags(stamps) == ["frames_dropped", "frames_duplicated"]
