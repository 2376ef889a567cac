"""The rendered tags are in the official AprilTag orientation, and OpenCV's
generateImageMarker image is that turned by 180 degrees.

Checked against pupil-apriltags (AprilTag 3, whose decoding defines the
official orientation): the official upright tag's corners come back as
(-1, 1), (1, 1), (1, -1), (-1, -1) of the tag frame with y down, i.e. BL, BR,
TR, TL in the image; the OpenCV image, drawn upright, comes back two corners
round - its "top" is the official bottom."""
from __future__ import annotations

import numpy as np
import pytest
from pupil_apriltags import Detector

from hil_sim.camera.tag_texture import official_tag_bits, opencv_marker_image, tag_texture

CELL = 20
IDS = [0, 1, 7, 42, 586]


def _on_white(black_square: np.ndarray) -> np.ndarray:
    image = np.full((14 * CELL, 14 * CELL), 255, np.uint8)
    image[3 * CELL:11 * CELL, 3 * CELL:11 * CELL] = black_square
    return image


@pytest.fixture(scope="module")
def detector():
    return Detector(families="tag36h11", nthreads=1, quad_decimate=1.0)


def _image_corners():
    lo, hi = 3 * CELL, 11 * CELL          # black-square edges in the pixel-edge convention AprilTag uses
    return {"TL": (lo, lo), "TR": (hi, lo), "BR": (hi, hi), "BL": (lo, hi)}


def _order(raw_corners) -> list[str]:
    ref = _image_corners()
    return [min(ref, key=lambda k: np.hypot(*(np.asarray(ref[k]) - c))) for c in raw_corners]


@pytest.mark.parametrize("tag_id", IDS)
def test_official_texture_decodes_upright(detector, tag_id):
    bits = official_tag_bits(tag_id)
    square = np.kron(np.where(bits[1:9, 1:9], 255, 0).astype(np.uint8), np.ones((CELL, CELL), np.uint8))
    found = detector.detect(_on_white(square))
    assert [d.tag_id for d in found] == [tag_id]
    assert _order(found[0].corners) == ["BL", "BR", "TR", "TL"]


@pytest.mark.parametrize("tag_id", IDS)
def test_opencv_image_is_the_official_one_turned_180(detector, tag_id):
    cv_image = opencv_marker_image(tag_id, CELL)
    found = detector.detect(_on_white(cv_image))
    assert [d.tag_id for d in found] == [tag_id]
    assert _order(found[0].corners) == ["TR", "TL", "BL", "BR"]          # two corners round
    assert np.array_equal(np.rot90(cv_image, 2) > 127,
                          np.kron(official_tag_bits(tag_id)[1:9, 1:9], np.ones((CELL, CELL), bool)))


def test_texture_has_the_white_border_and_levels():
    tex = tag_texture(3, 200, 30)
    assert tex.shape == (80, 80) and set(np.unique(tex)) == {200, 30}
    assert (tex[:8] == 200).all() and (tex[:, -8:] == 200).all()   # one white cell all round
    assert (tex[8:16, 8:72] == 30).all()                           # then the black border row
    with pytest.raises(ValueError):
        official_tag_bits(587)
