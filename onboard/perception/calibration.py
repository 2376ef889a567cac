"""Camera calibration files: the intrinsics and distortion people already have.

Two formats are read, one is written:

- OpenCV FileStorage, YAML (`%YAML:1.0` or `%YAML 1.2`, `!!opencv-matrix`) or XML, as OpenCV's
  calibration samples and `scarab camera calibrate` write it: `camera_matrix`
  (3 x 3), `distortion_coefficients` (1 x N or N x 1), `image_width`,
  `image_height`. Read with cv2.FileStorage, which is the only reader that
  understands its tags.
- ROS `camera_info` YAML (camera_calibration's output, what `camera_info_manager`
  loads): `image_width`, `image_height`, `camera_matrix: {rows, cols, data}`,
  `distortion_model` (`plumb_bob` or `rational_polynomial`: OpenCV's own
  coefficient order), `distortion_coefficients: {data}`.

Anything else, or a file whose numbers do not make a pinhole camera, is a
CalibrationError with one line naming the file and the problem. The result is a
CameraIntrinsics (onboard/perception/camera_model.py), in OpenCV's pixel
convention (pixel (0, 0)'s centre at (0, 0)), which both formats use.
"""
from __future__ import annotations

import datetime
import math
import os
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import yaml

from onboard.config_reader import read_yaml_document
from onboard.perception.camera_model import CameraIntrinsics, CameraModelError

# ROS distortion models that are OpenCV's Brown-Conrady coefficients in OpenCV's order.
ROS_PINHOLE_MODELS = ("plumb_bob", "rational_polynomial")


class CalibrationError(ValueError):
    """A calibration file that cannot be used; str() is the one-line reason."""


def _intrinsics(path: Path, width: Any, height: Any, K: np.ndarray, dist: np.ndarray) -> CameraIntrinsics:
    """Checks shared by both formats: a 3 x 3 pinhole matrix, a size, finite
    coefficients; trailing zero coefficients beyond what the model has are dropped
    (OpenCV writes 14 when asked for its tilted model)."""
    try:
        width, height = int(width), int(height)
    except (TypeError, ValueError):
        raise CalibrationError(f"{path}: image_width/image_height must be integers, "
                               f"got {width!r}, {height!r}") from None
    K = np.asarray(K, dtype=float)
    if K.shape != (3, 3):
        raise CalibrationError(f"{path}: camera_matrix must be 3 x 3, got {K.shape[0]} x "
                               f"{K.shape[1] if K.ndim > 1 else 1}")
    if not np.all(np.isfinite(K)) or abs(K[2, 2] - 1.0) > 1e-9 or np.any(np.abs(K[2, :2]) > 1e-12):
        raise CalibrationError(f"{path}: camera_matrix is not a pinhole matrix [[fx, s, cx], [0, fy, cy], "
                               f"[0, 0, 1]]: {K.tolist()}")
    if abs(K[0, 1]) > 1e-6 * max(abs(K[0, 0]), 1.0):
        raise CalibrationError(f"{path}: camera_matrix has a skew of {K[0, 1]:g}; skewed pixels are not "
                               "supported (recalibrate without CALIB_ZERO_SKEW off)")
    coeffs = [float(d) for d in np.asarray(dist, dtype=float).ravel()]
    while len(coeffs) > 8 and coeffs[-1] == 0.0:
        coeffs.pop()
    if len(coeffs) in (1, 2, 3):       # k1[, k2[, p1]]: the rest is zero
        coeffs += [0.0] * (4 - len(coeffs))
    if len(coeffs) == 0 or not any(coeffs):
        coeffs = []
    if len(coeffs) in (6, 7):
        coeffs += [0.0] * (8 - len(coeffs))
    if len(coeffs) > 8:
        raise CalibrationError(f"{path}: {len(coeffs)} distortion coefficients with thin-prism or tilt terms; "
                               "only OpenCV's k1, k2, p1, p2[, k3[, k4, k5, k6]] are supported")
    try:
        return CameraIntrinsics(width, height, float(K[0, 0]), float(K[1, 1]), float(K[0, 2]), float(K[1, 2]),
                                tuple(coeffs))
    except CameraModelError as exc:
        raise CalibrationError(f"{path}: {exc}") from None


def _read_filestorage(path: Path) -> CameraIntrinsics:
    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ | cv2.FILE_STORAGE_FORMAT_AUTO)
    except (cv2.error, SystemError) as exc:     # SystemError: the binding's wrapper of a parse error
        text = str(exc).strip() if isinstance(exc, cv2.error) else ""
        reason = text.splitlines()[-1] if text else "OpenCV cannot parse it"
        raise CalibrationError(f"{path}: not an OpenCV FileStorage file ({reason})") from None
    try:
        if not fs.isOpened():
            raise CalibrationError(f"{path}: cannot open as an OpenCV FileStorage file")
        missing = [key for key in ("camera_matrix", "image_width", "image_height") if fs.getNode(key).empty()]
        if missing:
            raise CalibrationError(f"{path}: no {', '.join(missing)} (an OpenCV calibration file has "
                                   "camera_matrix, distortion_coefficients, image_width, image_height)")
        K = fs.getNode("camera_matrix").mat()
        if K is None:
            raise CalibrationError(f"{path}: camera_matrix is not a matrix")
        node = fs.getNode("distortion_coefficients")
        dist = np.zeros(0) if node.empty() else node.mat()
        if dist is None:
            raise CalibrationError(f"{path}: distortion_coefficients is not a matrix")
        return _intrinsics(path, fs.getNode("image_width").real(), fs.getNode("image_height").real(), K, dist)
    finally:
        fs.release()


def _ros_matrix(path: Path, data: dict, key: str, rows: int | None, cols: int | None) -> np.ndarray:
    node = data.get(key)
    if not isinstance(node, dict) or not isinstance(node.get("data"), list):
        raise CalibrationError(f"{path}: {key} must be a mapping with rows, cols and a data list")
    values = node["data"]
    try:
        array = np.array([float(v) for v in values])
    except (TypeError, ValueError):
        raise CalibrationError(f"{path}: {key}.data must be numbers") from None
    if rows is not None:
        if len(values) != rows * cols:
            raise CalibrationError(f"{path}: {key}.data must hold {rows * cols} numbers, got {len(values)}")
        array = array.reshape(rows, cols)
    return array


def _read_ros_yaml(path: Path, data: Any) -> CameraIntrinsics:
    if not isinstance(data, dict) or "camera_matrix" not in data:
        raise CalibrationError(f"{path}: neither an OpenCV calibration file nor a ROS camera_info YAML "
                               "(expected camera_matrix, image_width, image_height)")
    for key in ("image_width", "image_height"):
        if key not in data:
            raise CalibrationError(f"{path}: no {key}")
    K = _ros_matrix(path, data, "camera_matrix", 3, 3)
    model = data.get("distortion_model", "plumb_bob")
    dist = np.zeros(0)
    if "distortion_coefficients" in data:
        dist = _ros_matrix(path, data, "distortion_coefficients", None, None)
    if model not in ROS_PINHOLE_MODELS and np.any(dist != 0):
        raise CalibrationError(f"{path}: distortion_model {model!r} is not supported (expected "
                               f"{' or '.join(ROS_PINHOLE_MODELS)}; a fisheye 'equidistant' lens needs "
                               "OpenCV's fisheye model)")
    return _intrinsics(path, data["image_width"], data["image_height"], K, dist)


def load_calibration(path: str | os.PathLike) -> CameraIntrinsics:
    """A calibration file (module doc) -> CameraIntrinsics, or CalibrationError."""
    path = Path(path)
    if not path.exists():
        raise CalibrationError(f"{path}: no such calibration file")
    if path.is_dir():
        raise CalibrationError(f"{path}: is a folder, expected a calibration file")
    try:
        head = path.read_bytes()[:4096]
    except OSError as exc:
        raise CalibrationError(f"{path}: cannot read ({exc.strerror or exc})") from None
    text = head.decode("utf-8", errors="replace").lstrip()
    if text.startswith("%YAML") or text.startswith("<?xml") or "!!opencv-matrix" in text \
            or path.suffix.lower() in (".xml", ".json"):
        return _read_filestorage(path)
    # the one YAML reader: a key given twice is refused with its line and column
    return _read_ros_yaml(path, read_yaml_document(path, "calibration file", CalibrationError))


def save_calibration(path: str | os.PathLike, intrinsics: CameraIntrinsics, *,
                     reprojection_error_px: float | None = None, frames: int | None = None,
                     board: str | None = None) -> None:
    """Write OpenCV FileStorage (YAML unless the name ends in .xml), the fields and
    names of OpenCV's calibration sample, which load_calibration reads back."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    k = intrinsics
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_WRITE)
    try:
        fs.write("calibration_time", datetime.datetime.now().strftime("%c"))
        if frames is not None:
            fs.write("nr_of_frames", int(frames))
        fs.write("image_width", int(k.width_px))
        fs.write("image_height", int(k.height_px))
        if board:
            fs.write("board", board)
        fs.write("camera_matrix", k.K)
        fs.write("distortion_coefficients", k.dist_coeffs.reshape(1, -1))
        if reprojection_error_px is not None and math.isfinite(reprojection_error_px):
            fs.write("avg_reprojection_error", float(reprojection_error_px))
    finally:
        fs.release()


def ros_camera_info_yaml(intrinsics: CameraIntrinsics, camera_name: str = "camera") -> str:
    """The ROS camera_info YAML of a camera (no rectification: identity R, P = [K | 0])."""
    k = intrinsics
    dist = list(k.dist) if k.dist else [0.0] * 5
    model = "rational_polynomial" if len(dist) == 8 else "plumb_bob"
    K = k.K
    P = np.hstack([K, np.zeros((3, 1))])
    doc = {"image_width": k.width_px, "image_height": k.height_px, "camera_name": camera_name,
           "camera_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in K.ravel()]},
           "distortion_model": model,
           "distortion_coefficients": {"rows": 1, "cols": len(dist), "data": [float(v) for v in dist]},
           "rectification_matrix": {"rows": 3, "cols": 3, "data": [float(v) for v in np.eye(3).ravel()]},
           "projection_matrix": {"rows": 3, "cols": 4, "data": [float(v) for v in P.ravel()]}}
    return yaml.safe_dump(doc, sort_keys=False)
