"""`scarab camera calibrate` on views of a chessboard and of a ChArUco board
seen by a known camera (the board image warped by the camera's homography of
each pose): the intrinsics come back, the file is the FileStorage the boat
reads, the reprojection error is shown; too few views is a one-line error."""
from __future__ import annotations

import math
import subprocess
import sys

import cv2
import numpy as np
import pytest

from onboard.perception.calibrate import parse_board
from onboard.perception.calibration import load_calibration

K = np.array([[820.0, 0.0, 322.0], [0.0, 818.0, 241.0], [0.0, 0.0, 1.0]])
SIZE = (640, 480)


def _views(board_image: np.ndarray, board_w_m: float, board_h_m: float, n: int = 10) -> list[np.ndarray]:
    """The board (its image spanning board_w_m x board_h_m) at n poses, rendered by
    the pinhole K: image = K [r1 r2 t] (board plane z = 0) as one homography."""
    h_px, w_px = board_image.shape
    to_metres = np.array([[board_w_m / w_px, 0, 0], [0, board_h_m / h_px, 0], [0, 0, 1.0]])
    rng = np.random.default_rng(4)
    out = []
    for i in range(n):
        rvec = np.array([rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5), rng.uniform(-0.3, 0.3)])
        R, _ = cv2.Rodrigues(rvec)
        centre = np.array([board_w_m / 2, board_h_m / 2, 0.0])
        t = np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.04, 0.04), rng.uniform(0.45, 0.7)]) - R @ centre
        H = K @ np.column_stack([R[:, 0], R[:, 1], t]) @ to_metres
        out.append(cv2.warpPerspective(board_image, H, SIZE, flags=cv2.INTER_AREA, borderValue=128))
    return out


def _chessboard(cols: int, rows: int, px: int) -> np.ndarray:
    squares = np.indices((rows + 1, cols + 1)).sum(axis=0) % 2
    img = np.kron(squares, np.ones((px, px))).astype(np.uint8) * 255
    return cv2.copyMakeBorder(img, px, px, px, px, cv2.BORDER_CONSTANT, value=255)


def _run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "onboard.cli", "camera", "calibrate", *args],
                          capture_output=True, text=True, timeout=120)


def _write(folder, images):
    folder.mkdir()
    for i, img in enumerate(images):
        cv2.imwrite(str(folder / f"view{i:02d}.png"), img)


def test_chessboard_calibration_recovers_the_camera(tmp_path):
    px, square = 40, 0.025                      # 9 x 6 inner corners = 10 x 7 squares
    board = _chessboard(9, 6, px)
    side = board.shape[1] * square / px, board.shape[0] * square / px
    _write(tmp_path / "shots", _views(board, *side, n=12))
    out = tmp_path / "front.yaml"
    result = _run("--source", str(tmp_path / "shots"), "--board", "chessboard:9x6:0.025", "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    assert "reprojection error (RMS over 12 views)" in result.stdout
    k = load_calibration(out)
    assert (k.width_px, k.height_px) == SIZE
    assert k.fx_px == pytest.approx(820.0, rel=0.01) and k.fy_px == pytest.approx(818.0, rel=0.01)
    assert k.cx_px == pytest.approx(322.0, abs=4.0) and k.cy_px == pytest.approx(241.0, abs=4.0)
    # the views have no distortion: what was fitted moves no pixel of the image by 1 px
    corners = np.array([[x, y, 1.0] for x in (-0.39, 0.39) for y in (-0.29, 0.29)])   # image-corner rays
    ideal = np.column_stack([k.fx_px * corners[:, 0] + k.cx_px, k.fy_px * corners[:, 1] + k.cy_px])
    assert np.abs(k.project(corners) - ideal).max() < 1.0
    rms = float(result.stdout.split("reprojection error (RMS over 12 views): ")[1].split(" px")[0])
    assert rms < 0.3


def test_charuco_calibration_recovers_the_camera(tmp_path):
    board_def = parse_board("charuco:7x5:0.04:0.03")
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_4X4_50)
    board = cv2.aruco.CharucoBoard((7, 5), 0.04, 0.03, dictionary)
    image = board.generateImage((700, 500), marginSize=0)
    assert board_def.kind == "charuco"
    _write(tmp_path / "shots", _views(image, 0.28, 0.20, n=12))
    out = tmp_path / "front.xml"
    result = _run("--source", f"file:{tmp_path / 'shots'}", "--board", "charuco:7x5:0.04:0.03", "--out", str(out))
    assert result.returncode == 0, result.stdout + result.stderr
    k = load_calibration(out)
    assert k.fx_px == pytest.approx(820.0, rel=0.015) and k.fy_px == pytest.approx(818.0, rel=0.015)
    assert math.degrees(k.hfov_rad) == pytest.approx(math.degrees(2 * math.atan(320 / 820.0)), abs=1.0)


def test_too_few_views_and_bad_boards_are_one_line_errors(tmp_path):
    _write(tmp_path / "blank", [np.full((480, 640), 128, np.uint8)] * 3)
    result = _run("--source", str(tmp_path / "blank"), "--board", "chessboard:9x6:0.025", "--out",
                  str(tmp_path / "x.yaml"))
    assert result.returncode == 2
    assert result.stderr.strip().splitlines() == [
        "scarab camera calibrate: the board was found in 0 of 3 frames; need at least 8 views (tilt it, "
        "move it to the image's corners, keep it whole)"]
    for board, expected in [("chess:9x6:0.025", "expected chessboard:COLSxROWS"),
                            ("charuco:7x5:0.04:0.05", "marker must be smaller"),
                            ("charuco:7x5:0.04:0.03:DICT_9X9_1", "unknown ArUco dictionary")]:
        result = _run("--source", str(tmp_path / "blank"), "--board", board, "--out", str(tmp_path / "x.yaml"))
        assert result.returncode == 2 and expected in result.stderr and len(result.stderr.strip().splitlines()) == 1
