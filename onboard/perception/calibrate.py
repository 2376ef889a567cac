"""`scarab camera calibrate`: intrinsics and distortion from views of a chessboard
or a ChArUco board (OpenCV), written as OpenCV FileStorage
(onboard/perception/calibration.py save_calibration), with the reprojection
error shown per view and overall.

Boards, as OpenCV counts them:
    chessboard:9x6:0.025            9 x 6 inner corners, 25 mm squares
    charuco:7x5:0.04:0.03           7 x 5 squares of 40 mm, markers of 30 mm,
    charuco:7x5:0.04:0.03:DICT_5X5_100   and the ArUco dictionary (default DICT_4X4_50)

From a live source, a view is kept at most every `min_interval_s` (move the
board between them); from files, every frame that shows the board.
"""
from __future__ import annotations

import math
import re
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from onboard.perception.calibration import save_calibration
from onboard.perception.camera_model import CameraIntrinsics
from onboard.perception.capture import CameraOpenError, CaptureSettings, make_reader, parse_source
from onboard.perception.frame import FrameError

DEFAULT_CHARUCO_DICT = "DICT_4X4_50"
BOARD_FORMS = "chessboard:COLSxROWS:SQUARE_M (inner corners) or charuco:COLSxROWS:SQUARE_M:MARKER_M[:DICT]"


class CalibrateError(RuntimeError):
    """What stops a calibration; one line."""


@dataclass(frozen=True)
class Board:
    kind: str                 # chessboard | charuco
    cols: int
    rows: int
    square_m: float
    marker_m: float = 0.0
    dictionary: str = DEFAULT_CHARUCO_DICT

    def describe(self) -> str:
        if self.kind == "chessboard":
            return f"chessboard {self.cols}x{self.rows} inner corners, {self.square_m * 1000:g} mm squares"
        return (f"ChArUco {self.cols}x{self.rows} squares of {self.square_m * 1000:g} mm, markers "
                f"{self.marker_m * 1000:g} mm, {self.dictionary}")


def parse_board(text: str) -> Board:
    m = re.fullmatch(r"(chessboard|charuco):(\d+)x(\d+):([0-9.eE+-]+)(?::([0-9.eE+-]+))?(?::(DICT_\w+))?", text.strip())
    if not m:
        raise ValueError(f"expected {BOARD_FORMS}, got {text!r}")
    kind, cols, rows, square, marker, dictionary = m.groups()
    try:
        square_m, marker_m = float(square), float(marker) if marker else 0.0
    except ValueError:
        raise ValueError(f"expected {BOARD_FORMS}, got {text!r}") from None
    if int(cols) < 2 or int(rows) < 2 or not square_m > 0:
        raise ValueError(f"a board needs at least 2 x 2 and a square size > 0, got {text!r}")
    if kind == "chessboard" and (marker or dictionary):
        raise ValueError(f"a chessboard has no markers: expected chessboard:COLSxROWS:SQUARE_M, got {text!r}")
    if kind == "charuco":
        if not hasattr(cv2.aruco, "CharucoDetector"):
            raise ValueError(f"ChArUco boards need OpenCV 4.7 or newer (this is {cv2.__version__}); "
                             "use a chessboard, or calibrate with the opencv-python-headless wheel")
        if not 0 < marker_m < square_m:
            raise ValueError(f"a ChArUco board's marker must be smaller than its square, got {text!r}")
        if dictionary and not hasattr(cv2.aruco, dictionary):
            raise ValueError(f"unknown ArUco dictionary {dictionary!r} (e.g. DICT_4X4_50, DICT_5X5_100)")
    return Board(kind, int(cols), int(rows), square_m, marker_m, dictionary or DEFAULT_CHARUCO_DICT)


class BoardFinder:
    """The board's object points (board frame, metres) and image points in one view."""

    def __init__(self, board: Board):
        self.board = board
        if board.kind == "chessboard":
            grid = np.mgrid[0:board.cols, 0:board.rows].T.reshape(-1, 2)
            self._object = np.hstack([grid * board.square_m, np.zeros((len(grid), 1))]).astype(np.float32)
        else:
            dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, board.dictionary))
            self.charuco = cv2.aruco.CharucoBoard((board.cols, board.rows), board.square_m, board.marker_m,
                                                  dictionary)
            self._detector = cv2.aruco.CharucoDetector(self.charuco)

    def find(self, gray: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        if self.board.kind == "chessboard":
            size = (self.board.cols, self.board.rows)
            found, corners = cv2.findChessboardCorners(
                gray, size, cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_FAST_CHECK)
            if not found:
                return None
            corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1),
                                       (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 50, 1e-3))
            return self._object, corners.reshape(-1, 1, 2).astype(np.float32)
        corners, ids, _, _ = self._detector.detectBoard(gray)
        if ids is None or len(ids) < 6:          # fewer corners than a homography plus checks needs
            return None
        obj, img = self.charuco.matchImagePoints(corners, ids)
        return obj.astype(np.float32), img.astype(np.float32)


@dataclass(frozen=True)
class CalibrationResult:
    intrinsics: CameraIntrinsics
    rms_px: float
    per_view_px: tuple[float, ...]
    views: int
    frames_read: int


def calibrate_views(views: list[tuple[np.ndarray, np.ndarray]], size: tuple[int, int], frames_read: int,
                    min_views: int) -> CalibrationResult:
    """cv2.calibrateCamera over the views (object, image points); k1, k2, p1, p2, k3."""
    if len(views) < min_views:
        raise CalibrateError(f"the board was found in {len(views)} of {frames_read} frames; need at least "
                             f"{min_views} views (tilt it, move it to the image's corners, keep it whole)")
    objects = [v[0] for v in views]
    images = [v[1] for v in views]
    rms, K, dist, rvecs, tvecs = cv2.calibrateCamera(objects, images, size, None, None)
    per_view = []
    for obj, img, r, t in zip(objects, images, rvecs, tvecs):
        projected, _ = cv2.projectPoints(obj, r, t, K, dist)
        per_view.append(float(np.sqrt(np.mean(np.sum((projected.reshape(-1, 2) - img.reshape(-1, 2)) ** 2, axis=1)))))
    width, height = size
    intrinsics = CameraIntrinsics(width, height, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                                  tuple(float(d) for d in np.asarray(dist).ravel()[:5]))
    return CalibrationResult(intrinsics, float(rms), tuple(per_view), len(views), frames_read)


def calibrate_source(source: str, board: Board, *, max_frames: int = 200, min_views: int = 8,
                     min_interval_s: float = 0.5, say=print) -> CalibrationResult:
    try:
        spec = parse_source(source, allow_bare_path=True)
    except ValueError as exc:
        raise CalibrateError(f"--source: {exc}") from None
    reader = make_reader(spec, CaptureSettings())
    try:
        reader.open()
    except CameraOpenError as exc:
        raise CalibrateError(f"--source: {exc}") from None
    finder = BoardFinder(board)
    views: list[tuple[np.ndarray, np.ndarray]] = []
    size = None
    frames = 0
    last_view = -math.inf
    say(f"scarab camera calibrate: {reader.description}, {board.describe()}")
    try:
        while frames < max_frames:
            try:
                raw = reader.read()
            except FrameError as exc:
                say(f"scarab camera calibrate: skipping a frame ({exc})")
                continue
            if raw is None:
                break
            frames += 1
            shape = (raw.image.shape[1], raw.image.shape[0])
            if size is None:
                size = shape
            elif shape != size:
                raise CalibrateError(f"frame {frames - 1} is {shape[0]}x{shape[1]}, the first was "
                                     f"{size[0]}x{size[1]}: calibrate one camera at one size")
            if spec.live and time.monotonic() - last_view < min_interval_s:
                continue
            found = finder.find(raw.image)
            if found is not None:
                views.append(found)
                last_view = time.monotonic()
                say(f"  view {len(views)}: board found in frame {frames - 1}"
                    + (f" ({raw.name})" if raw.name else ""))
    except KeyboardInterrupt:
        say("scarab camera calibrate: interrupted; calibrating with the views so far")
    finally:
        reader.close()
    if size is None:
        raise CalibrateError(f"--source: no frames from {reader.description}")
    return calibrate_views(views, size, frames, min_views)


def calibrate_command(source: str, board_text: str, out: str, *, max_frames: int, min_views: int, say=print) -> int:
    try:
        board = parse_board(board_text)
    except ValueError as exc:
        raise CalibrateError(f"--board: {exc}") from None
    result = calibrate_source(source, board, max_frames=max_frames, min_views=min_views, say=say)
    k = result.intrinsics
    for i, err in enumerate(result.per_view_px):
        say(f"  view {i + 1}: reprojection error {err:.3f} px")
    say(f"reprojection error (RMS over {result.views} views): {result.rms_px:.3f} px")
    say(f"fx {k.fx_px:.2f} fy {k.fy_px:.2f} cx {k.cx_px:.2f} cy {k.cy_px:.2f} px "
        f"(horizontal field of view {math.degrees(k.hfov_rad):.1f} deg); "
        f"distortion k1 k2 p1 p2 k3 = {', '.join(f'{d:.5f}' for d in k.dist)}")
    if result.rms_px > 1.0:
        say("warning: an RMS reprojection error above 1 px means blurred or badly spread views, or a board "
            "whose size is given wrong; take more views and check the board")
    try:
        save_calibration(out, k, reprojection_error_px=result.rms_px, frames=result.views, board=board.describe())
    except (OSError, cv2.error) as exc:
        raise CalibrateError(f"--out: cannot write {out}: {exc}") from None
    say(f"wrote {Path(out)} (OpenCV FileStorage: camera_matrix, distortion_coefficients, image_width, image_height)")
    return 0
