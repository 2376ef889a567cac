"""AprilTag 36h11 images in the official orientation, as textures for the renderer.

OpenCV's `cv2.aruco.generateImageMarker(DICT_APRILTAG_36h11, id, ...)` draws the
tag rotated by 180 degrees against the official AprilTag images (the
apriltag-imgs PNGs, i.e. the bit layout `bit_x`/`bit_y` of AprilRobotics'
tag36h11.c). We checked it two ways (docs/perception.md, "Tag orientation"):
the code words and bit layout of tag36h11.c reproduce np.rot90(opencv_image, 2)
exactly for ids 0, 1 and 7, and pupil-apriltags reports the corners of an
upright OpenCV image in an order two steps round from the official upright
tag's; tests/hil_sim/camera/test_cam_tag_orientation.py keeps the second check. So the
official image is the OpenCV image turned by 180 degrees.

Texture layout: the whole official 10 x 10-cell image (8 x 8 black-bordered
square plus the one-cell white border), `TEXELS_PER_CELL` texels per cell, row 0
at the tag's top. Texel (i, j)'s centre is at (j, i) (OpenCV convention), so the
texture spans [-0.5, N - 0.5] and the black square's corners sit at
TEXELS_PER_CELL - 0.5 and 9 * TEXELS_PER_CELL - 0.5.
"""
from __future__ import annotations

from functools import lru_cache

import cv2
import numpy as np

TEXELS_PER_CELL = 8
CELLS_WITH_BORDER = 10
CELLS_BLACK_SQUARE = 8

_DICTIONARY = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)


def opencv_marker_image(tag_id: int, cell_px: int = 1) -> np.ndarray:
    """The 8 x 8-cell image OpenCV draws (no white border), for comparisons."""
    return cv2.aruco.generateImageMarker(_DICTIONARY, int(tag_id), CELLS_BLACK_SQUARE * cell_px, borderBits=1)


@lru_cache(maxsize=1024)
def official_tag_bits(tag_id: int) -> np.ndarray:
    """10 x 10 cells, 1 = white, in the official orientation (white border included)."""
    if not (0 <= tag_id < 587):
        raise ValueError(f"tag id {tag_id} is not in 36h11 (0..586)")
    black_square = np.rot90(opencv_marker_image(tag_id), 2) > 127
    bits = np.ones((CELLS_WITH_BORDER, CELLS_WITH_BORDER), dtype=bool)
    bits[1:9, 1:9] = black_square
    return bits


@lru_cache(maxsize=1024)
def tag_texture(tag_id: int, white_level: int, black_level: int) -> np.ndarray:
    bits = official_tag_bits(tag_id)
    cells = np.where(bits, np.uint8(white_level), np.uint8(black_level))
    texture = np.kron(cells, np.ones((TEXELS_PER_CELL, TEXELS_PER_CELL), dtype=np.uint8))
    texture.setflags(write=False)
    return texture
