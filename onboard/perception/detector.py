"""AprilTag 36h11 detection behind one interface: AprilTag 3 (pupil-apriltags) or
OpenCV's ArUco module with DICT_APRILTAG_36h11, chosen in config.

Both report corners in one convention, the one the rest of perception uses:
- order TL, TR, BR, BL of the tag seen upright in its official orientation (the
  object-point order of cv2.SOLVEPNP_IPPE_SQUARE, tag_layout.tag_corners_in_tag);
- OpenCV's pixel convention (pixel (0, 0)'s centre at (0.0, 0.0)).
What each library returns, measured on rendered tags with known corners
(tests/onboard/perception/test_vision_corner_conventions.py, docs/perception.md):
- pupil-apriltags: corners wind the other way, starting at the bottom-left
  (BL, BR, TR, TL), and sit +0.5 px in x and y (the library puts pixel centres at
  half-integers): ours = theirs[::-1] - 0.5.
- ArUco: starts at the top-left of OpenCV's own marker image, which is the
  official tag turned by 180 deg (hil_sim/camera/tag_texture.py), so its first
  corner is the official tag's bottom-right: ours = roll(theirs, 2). With
  CORNER_REFINE_SUBPIX it has no pixel offset; CORNER_REFINE_APRILTAG inherits
  AprilTag's +0.5 px (measured), so we do not use it.

A detector is a long-lived object (the C detector and its buffers are built
once); detect() takes a grey uint8 image and never raises for a bad image other
than FrameError.
"""
from __future__ import annotations

import ctypes
import math
import time
from dataclasses import dataclass
from typing import Protocol

import cv2
import numpy as np

from onboard.perception.frame import check_gray8

DETECTOR_KINDS = ("apriltag3", "aruco")


@dataclass(frozen=True)
class TagDetection:
    tag_id: int
    corners_px: np.ndarray       # (4, 2) TL, TR, BR, BL, OpenCV pixel convention
    hamming: int                 # bits corrected (-1 when the library does not say)
    decision_margin: float       # AprilTag 3's decoding margin (nan for ArUco)

    @property
    def centre_px(self) -> np.ndarray:
        return self.corners_px.mean(axis=0)

    @property
    def side_px(self) -> float:
        """Mean side length: how big the tag is in the image."""
        c = self.corners_px
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


@dataclass(frozen=True)
class DetectorConfig:
    kind: str = "apriltag3"
    # AprilTag 3 (pupil-apriltags)
    nthreads: int = 1
    quad_decimate: float = 1.0
    quad_sigma: float = 0.0
    refine_edges: bool = True
    decode_sharpening: float = 0.25
    # The tile contrast (max - min grey) below which AprilTag's thresholding calls a
    # region "uniform" and does not segment it. Library default 5; image noise of a
    # few grey levels makes every tile pass that and floods the quad finder with
    # noise blobs (100+ ms per 1280x720 frame). We set it per frame to
    # noise_contrast_factor x the measured noise sd, within these bounds.
    min_white_black_diff: int = 5
    max_white_black_diff: int = 60
    noise_contrast_factor: float = 12.0
    # accept a decode with at most this many corrected bits (36h11 has Hamming
    # distance 11; the library corrects up to 2 with our settings)
    max_hamming: int = 1
    min_decision_margin: float = 20.0
    # ArUco
    aruco_corner_refinement: str = "subpix"

    def __post_init__(self) -> None:
        if self.kind not in DETECTOR_KINDS:
            raise ValueError(f"kind must be one of {', '.join(DETECTOR_KINDS)}, got {self.kind!r}")
        if not (isinstance(self.nthreads, int) and self.nthreads >= 1):
            raise ValueError(f"nthreads must be an integer >= 1, got {self.nthreads!r}")
        if not (1.0 <= self.quad_decimate <= 8.0):
            raise ValueError(f"quad_decimate must be in [1, 8], got {self.quad_decimate}")
        if not (0.0 <= self.quad_sigma <= 5.0):
            raise ValueError(f"quad_sigma must be in [0, 5], got {self.quad_sigma}")
        if not (0.0 <= self.decode_sharpening <= 2.0):
            raise ValueError(f"decode_sharpening must be in [0, 2], got {self.decode_sharpening}")
        if not (0 <= self.min_white_black_diff <= self.max_white_black_diff <= 255):
            raise ValueError("min_white_black_diff: needs 0 <= min_white_black_diff <= max_white_black_diff <= 255, got "
                             f"{self.min_white_black_diff}, {self.max_white_black_diff}")
        if not (self.noise_contrast_factor >= 0.0):
            raise ValueError(f"noise_contrast_factor must be >= 0, got {self.noise_contrast_factor}")
        if not (0 <= self.max_hamming <= 2):
            raise ValueError(f"max_hamming must be 0..2, got {self.max_hamming}")
        if self.aruco_corner_refinement not in ("subpix", "contour", "none"):
            raise ValueError("aruco_corner_refinement must be subpix, contour or none, "
                             f"got {self.aruco_corner_refinement!r}")


class TagDetector(Protocol):
    kind: str
    last_detect_ms: float

    def detect(self, image: np.ndarray) -> list[TagDetection]: ...


def estimate_noise_sd(image: np.ndarray, row_step: int = 8) -> float:
    """Image noise sd in grey levels from the median absolute difference of
    horizontally adjacent pixels on every row_step-th row. The median ignores
    the few large differences at edges; for white noise of sd s the difference
    has sd s*sqrt(2) and median |d| = 0.6745 * s * sqrt(2). The differences are
    integers, so the median is interpolated inside its histogram bin (bin k
    holding [k - 0.5, k + 0.5), bin 0 [0, 0.5)) - a plain integer median would
    move the estimate in steps of 1 / 0.95 grey levels."""
    rows = image[::row_step]
    diff = cv2.absdiff(rows[:, 1:], rows[:, :-1])
    hist = np.bincount(diff.ravel(), minlength=256).astype(float)
    cumulative = np.cumsum(hist)
    half = cumulative[-1] / 2.0
    k = int(np.searchsorted(cumulative, half))
    below = cumulative[k - 1] if k > 0 else 0.0
    low, width = (0.0, 0.5) if k == 0 else (k - 0.5, 1.0)
    median = low + width * (half - below) / max(hist[k], 1.0)
    return median / (0.6745 * math.sqrt(2.0))


# --------------------------------------------------------------------- AprilTag 3

class _QuadThreshParams(ctypes.Structure):
    _fields_ = [("min_cluster_pixels", ctypes.c_int), ("max_nmaxima", ctypes.c_int),
                ("critical_rad", ctypes.c_float), ("cos_critical_rad", ctypes.c_float),
                ("max_line_fit_mse", ctypes.c_float), ("min_white_black_diff", ctypes.c_int),
                ("deglitch", ctypes.c_int)]


class _DetectorHead(ctypes.Structure):
    """The head of AprilTag 3's `struct apriltag_detector` (apriltag.h): the fields
    pupil-apriltags maps, followed by `struct apriltag_quad_thresh_params qtp`,
    which it does not."""
    _fields_ = [("nthreads", ctypes.c_int), ("quad_decimate", ctypes.c_float),
                ("quad_sigma", ctypes.c_float), ("refine_edges", ctypes.c_int),
                ("decode_sharpening", ctypes.c_double), ("debug", ctypes.c_int),
                ("qtp", _QuadThreshParams)]


def _library_default_qtp_matches(qtp: _QuadThreshParams) -> bool:
    """apriltag_detector_create()'s defaults; if they read back, our layout is right."""
    # (apriltag_detector_create sets cos_critical_rad = cos(10 deg) and leaves critical_rad 0)
    return (qtp.min_cluster_pixels == 5 and qtp.max_nmaxima == 10
            and abs(qtp.cos_critical_rad - math.cos(math.radians(10))) < 1e-6
            and abs(qtp.max_line_fit_mse - 10.0) < 1e-6 and qtp.min_white_black_diff == 5 and qtp.deglitch == 0)


class AprilTag3Detector:
    kind = "apriltag3"

    def __init__(self, config: DetectorConfig = DetectorConfig()):
        from pupil_apriltags import Detector   # imported here: only this detector needs it
        self.config = config
        self._detector = Detector(families="tag36h11", nthreads=config.nthreads,
                                  quad_decimate=config.quad_decimate, quad_sigma=config.quad_sigma,
                                  refine_edges=int(config.refine_edges),
                                  decode_sharpening=config.decode_sharpening)
        head = ctypes.cast(self._detector.tag_detector_ptr, ctypes.POINTER(_DetectorHead)).contents
        # pupil-apriltags 1.0.4 stores int(decode_sharpening), i.e. 0 for the default
        # 0.25 (bindings.py); the field is a double, so set what was asked for.
        head.decode_sharpening = float(config.decode_sharpening)
        self._qtp = head.qtp if _library_default_qtp_matches(head.qtp) else None
        self.threshold_control = self._qtp is not None
        self.last_detect_ms = 0.0
        self.last_white_black_diff = 5

    def close(self) -> None:
        """Free the C detector, detector first and tag family second.

        pupil-apriltags 1.0.4's own __del__ frees the family first and then the
        detector, whose destructor still reads the family's decode table: an
        intermittent segfault (pupil-labs/apriltags issues #34 and #46; the same
        bug was fixed in the duckietown fork, lib-dt-apriltags PR #26). We free in
        the right order and clear the pointer so its __del__ does nothing."""
        detector = getattr(self, "_detector", None)
        if detector is None or detector.tag_detector_ptr is None:
            return
        libc = detector.libc
        libc.apriltag_detector_destroy.restype = None
        libc.apriltag_detector_destroy(detector.tag_detector_ptr)
        detector.tag_detector_ptr = None
        self._qtp = None
        for name, family in detector.tag_families.items():
            destroy = getattr(libc, f"{name}_destroy")
            destroy.restype = None
            destroy(family)
        detector.tag_families = {}

    def __del__(self) -> None:
        self.close()

    def _set_contrast_threshold(self, image: np.ndarray) -> None:
        if self._qtp is None:
            return
        c = self.config
        wanted = c.noise_contrast_factor * estimate_noise_sd(image)
        value = int(round(min(c.max_white_black_diff, max(c.min_white_black_diff, wanted))))
        self._qtp.min_white_black_diff = value
        self.last_white_black_diff = value

    def detect(self, image: np.ndarray) -> list[TagDetection]:
        image = check_gray8(image)
        if self._detector.tag_detector_ptr is None:
            raise RuntimeError("AprilTag3Detector used after close()")
        start = time.perf_counter()
        self._set_contrast_threshold(image)
        raw = self._detector.detect(image)
        out = []
        for r in raw:
            if r.hamming > self.config.max_hamming or r.decision_margin < self.config.min_decision_margin:
                continue
            corners = np.asarray(r.corners, dtype=float)[::-1] - 0.5
            out.append(TagDetection(int(r.tag_id), corners, int(r.hamming), float(r.decision_margin)))
        self.last_detect_ms = (time.perf_counter() - start) * 1000.0
        return out


# --------------------------------------------------------------------- ArUco

class ArucoTagDetector:
    kind = "aruco"

    def __init__(self, config: DetectorConfig = DetectorConfig(kind="aruco")):
        self.config = config
        if not hasattr(cv2.aruco, "ArucoDetector"):
            raise RuntimeError(f"the aruco detector needs OpenCV 4.7 or newer (this is {cv2.__version__}); "
                               "use vision.detector.kind apriltag3")
        dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = {"subpix": cv2.aruco.CORNER_REFINE_SUBPIX,
                                         "contour": cv2.aruco.CORNER_REFINE_CONTOUR,
                                         "none": cv2.aruco.CORNER_REFINE_NONE}[config.aruco_corner_refinement]
        self._detector = cv2.aruco.ArucoDetector(dictionary, params)
        self.last_detect_ms = 0.0

    def detect(self, image: np.ndarray) -> list[TagDetection]:
        image = check_gray8(image)
        start = time.perf_counter()
        corners, ids, _ = self._detector.detectMarkers(image)
        out = []
        if ids is not None:
            for c, tag_id in zip(corners, ids.ravel()):
                out.append(TagDetection(int(tag_id), np.roll(np.asarray(c, dtype=float).reshape(4, 2), 2, axis=0),
                                        -1, float("nan")))
        self.last_detect_ms = (time.perf_counter() - start) * 1000.0
        return out


def make_detector(config: DetectorConfig = DetectorConfig()) -> TagDetector:
    if config.kind == "apriltag3":
        return AprilTag3Detector(config)
    return ArucoTagDetector(config)
