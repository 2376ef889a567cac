"""The vision pipeline of one boat: frame -> tags -> cube fix + neighbour records.

    vision = VisionPipeline(vision_config_from_dict(yaml_section), own_boat_id=3)
    result = vision.process(frame, Attitude(roll, pitch, heading))   # never raises for bad frames
    result = await vision.process_async(frame, attitude)             # the same, off the event loop
    result.cube_fix, result.neighbours, result.error

One long-lived detector (chosen in config) serves every frame. The attitude is
the IMU's at the frame's capture time (the caller looks it up by
frame.capture_time_boot_ms). A frame that is not usable (None, wrong type, size
or dtype) gives a result with `error` set and nothing else - no fix, no crash.
The neighbour records are stamped with the frame's capture time (its clock:
VisionFrontEnd, onboard/localisation.py, moves them to the boat clock).

Config (YAML section, SI units, radians; every key optional):
    detector:  kind: apriltag3 | aruco, quad_decimate, nthreads, quad_sigma,
               refine_edges, decode_sharpening, min_white_black_diff,
               max_white_black_diff, noise_contrast_factor, max_hamming,
               min_decision_margin, aruco_corner_refinement
    cube:      enabled, north_m, east_m, down_m, yaw_rad, edge_m, tag_size_m, first_tag_id
    boats:     length_m, beam_m, height_m, tag_size_m
    fix:       method: auto | pose | bearing, far_range_m, corner_sd_px, compass_sd_rad
"""
from __future__ import annotations

import asyncio
import math
import re
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field, fields
from typing import Any

import cv2

from onboard.perception.cube import CORNER_SD_PX_BY_DETECTOR, CubeFix, CubeLocaliser, FixNoiseModel
from onboard.perception.detector import DetectorConfig, TagDetection, TagDetector, make_detector
from onboard.perception.frame import Frame, FrameError, check_gray8
from onboard.perception.pose import Attitude
from onboard.perception.record import NeighbourRecord
from onboard.perception.tag_layout import (DEFAULT_BOAT_BOX_HEIGHT_M, DEFAULT_BOAT_TAG_SIZE_M, DEFAULT_CUBE_EDGE_M,
                                           DEFAULT_CUBE_TAG_SIZE_M, CubePlacement, TaggedBox, boat_layout,
                                           cube_layout)
from onboard.perception.tag_neighbours import observe_neighbours


class VisionConfigError(ValueError):
    """A bad vision config; the message names the key."""


@dataclass(frozen=True)
class CubeConfig:
    enabled: bool = True
    north_m: float = 0.0
    east_m: float = 0.0
    down_m: float = 0.0
    yaw_rad: float = 0.0
    edge_m: float = DEFAULT_CUBE_EDGE_M
    tag_size_m: float = DEFAULT_CUBE_TAG_SIZE_M
    first_tag_id: int = 0

    @property
    def placement(self) -> CubePlacement:
        return CubePlacement(self.north_m, self.east_m, self.down_m, self.yaw_rad)

    def layout(self) -> TaggedBox:
        return cube_layout(self.edge_m, self.tag_size_m, self.first_tag_id)


@dataclass(frozen=True)
class BoatTagConfig:
    length_m: float = 1.2
    beam_m: float = 0.5
    height_m: float = DEFAULT_BOAT_BOX_HEIGHT_M
    tag_size_m: float = DEFAULT_BOAT_TAG_SIZE_M


@dataclass(frozen=True)
class FixConfig:
    method: str = "auto"
    far_range_m: float = 60.0
    corner_sd_px: float = 0.0          # 0: the detector's measured figure (cube.CORNER_SD_PX_BY_DETECTOR)
    compass_sd_rad: float = math.radians(1.0)


@dataclass(frozen=True)
class VisionConfig:
    detector: DetectorConfig = field(default_factory=DetectorConfig)
    cube: CubeConfig = field(default_factory=CubeConfig)
    boats: BoatTagConfig = field(default_factory=BoatTagConfig)
    fix: FixConfig = field(default_factory=FixConfig)


def _section(cls, data: Any, where: str):
    if data is None:
        return cls()
    if not isinstance(data, dict):
        raise VisionConfigError(f"{where}: expected a mapping, got {type(data).__name__}")
    known = {f.name: f for f in fields(cls)}
    values = {}
    for key, value in data.items():
        if key not in known:
            raise VisionConfigError(f"{where}.{key}: unknown key (expected one of {', '.join(known)})")
        default = getattr(cls(), key)
        if isinstance(default, bool):
            if not isinstance(value, bool):
                raise VisionConfigError(f"{where}.{key}: expected true or false, got {value!r}")
        elif isinstance(default, int):
            if isinstance(value, bool) or not isinstance(value, int):
                raise VisionConfigError(f"{where}.{key}: expected an integer, got {value!r}")
        elif isinstance(default, float):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
                raise VisionConfigError(f"{where}.{key}: expected a number, got {value!r}")
            value = float(value)
        elif isinstance(default, str):
            if not isinstance(value, str):
                raise VisionConfigError(f"{where}.{key}: expected text, got {value!r}")
        values[key] = value
    try:
        return cls(**values)
    except ValueError as exc:
        message = str(exc)
        field_name = re.split(r"[\s:]", message, maxsplit=1)[0]
        if field_name in known:      # "kind must be ..." -> "vision.detector.kind: must be ..."
            raise VisionConfigError(f"{where}.{field_name}: {message[len(field_name):].lstrip(': ')}") from None
        raise VisionConfigError(f"{where}: {message}") from None


def vision_config_from_dict(data: dict | None, where: str = "vision") -> VisionConfig:
    """The `vision` YAML section -> VisionConfig; VisionConfigError names the bad key."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise VisionConfigError(f"{where}: expected a mapping")
    sections = {"detector": DetectorConfig, "cube": CubeConfig, "boats": BoatTagConfig,
                "fix": FixConfig}
    for key in data:
        if key not in sections:
            raise VisionConfigError(f"{where}.{key}: unknown key (expected one of {', '.join(sections)})")
    parts = {key: _section(cls, data.get(key), f"{where}.{key}") for key, cls in sections.items()}
    cfg = VisionConfig(**parts)
    try:     # geometry that cannot be built is a config error now, not a crash later
        cfg.cube.layout()
        boat_layout(1, cfg.boats.length_m, cfg.boats.beam_m, cfg.boats.height_m, cfg.boats.tag_size_m)
        CubeLocaliser(cfg.cube.placement, cfg.cube.layout(), cfg.fix.far_range_m, method=cfg.fix.method)
    except ValueError as exc:
        raise VisionConfigError(f"{where}: {exc}") from None
    return cfg


@dataclass(frozen=True)
class VisionResult:
    time_boot_ms: int | None
    camera: str | None
    detections: tuple[TagDetection, ...] = ()
    cube_fix: CubeFix | None = None
    neighbours: tuple[NeighbourRecord, ...] = ()
    error: str | None = None
    detect_ms: float = 0.0
    total_ms: float = 0.0


class VisionPipeline:
    def __init__(self, config: VisionConfig = VisionConfig(), own_boat_id: int | None = None):
        self.config = config
        self.own_boat_id = own_boat_id
        self.detector = make_detector(config.detector)
        c = config.cube
        self.localiser = None
        if c.enabled:
            corner_sd = config.fix.corner_sd_px or CORNER_SD_PX_BY_DETECTOR[config.detector.kind]
            noise = FixNoiseModel(corner_sd_px=corner_sd, compass_sd_rad=config.fix.compass_sd_rad)
            self.localiser = CubeLocaliser(c.placement, c.layout(), config.fix.far_range_m, noise, config.fix.method)
        b = config.boats
        self._boat_layouts: dict[int, TaggedBox] = {}
        self._boat_dims = (b.length_m, b.beam_m, b.height_m, b.tag_size_m)
        self.frames = 0
        self.bad_frames = 0
        self._executor: ThreadPoolExecutor | None = None

    async def process_async(self, frame: Frame | Any, attitude: Attitude) -> VisionResult:
        """process() on a dedicated worker thread, for the asyncio shell: detection
        takes milliseconds, and both pupil-apriltags (ctypes) and OpenCV release the
        GIL while they work, so the event loop keeps serving the autopilot link.
        Calls are serialised (one detector, one thread)."""
        if self._executor is None:
            self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="vision")
        return await asyncio.get_running_loop().run_in_executor(self._executor, self.process, frame, attitude)

    def close(self) -> None:
        if self._executor is not None:
            self._executor.shutdown(wait=True)
            self._executor = None
        close = getattr(self.detector, "close", None)
        if close is not None:
            close()

    def _layout_for(self, boat_id: int) -> TaggedBox:
        if boat_id not in self._boat_layouts:
            self._boat_layouts[boat_id] = boat_layout(boat_id, *self._boat_dims)
        return self._boat_layouts[boat_id]

    def process(self, frame: Frame | Any, attitude: Attitude) -> VisionResult:
        """detect() then locate(): the whole pipeline on one frame."""
        return self.locate(self.detect(frame), attitude)

    def detect(self, frame: Frame | Any) -> "DetectedFrame":
        """The pixel work (tags in the image), with no attitude: what a camera's
        detector thread runs (onboard/perception/camera_feed.py)."""
        detected = detect_tags(self.detector, frame)
        if detected.error is not None:
            self.bad_frames += 1
        return detected

    def locate(self, detected: "DetectedFrame", attitude: Attitude) -> VisionResult:
        """The geometry of detected tags: the cube fix and the neighbour records,
        with the IMU attitude at the frame's capture time."""
        frame = detected.frame
        if detected.error is not None:
            if frame is None:
                return VisionResult(None, None, error=detected.error)
            return VisionResult(frame.capture_time_boot_ms, frame.camera.name, error=detected.error)
        start = time.perf_counter()
        detections = list(detected.detections)
        try:
            fix = None
            if self.localiser is not None:
                fix = self.localiser.locate(detections, frame.camera, attitude, frame.capture_time_boot_ms)
            neighbours = observe_neighbours(detections, frame.camera, attitude, frame.capture_time_boot_ms,
                                            self.own_boat_id, self._layout_for)
        except _BAD_FRAME_ERRORS as exc:
            self.bad_frames += 1
            return VisionResult(frame.capture_time_boot_ms, frame.camera.name,
                                error=f"{type(exc).__name__}: {exc}")
        self.frames += 1
        return VisionResult(frame.capture_time_boot_ms, frame.camera.name, tuple(detections), fix,
                            tuple(neighbours), None, detected.detect_ms,
                            detected.detect_ms + (time.perf_counter() - start) * 1000.0)


# A frame the maths cannot handle is a bad frame, not a crash.
_BAD_FRAME_ERRORS = (FrameError, cv2.error, ValueError, FloatingPointError, ArithmeticError, IndexError)


@dataclass(frozen=True)
class DetectedFrame:
    """A frame and the tags found in it: the pipeline's first half (frame None:
    not a frame at all; error set: nothing found, say why)."""
    frame: Frame | None
    detections: tuple[TagDetection, ...] = ()
    detect_ms: float = 0.0
    error: str | None = None


def detect_tags(detector: TagDetector, frame: Frame | Any) -> DetectedFrame:
    """One frame through a detector; a frame that is not usable gives `error`."""
    if not isinstance(frame, Frame):
        return DetectedFrame(None, error=f"not a frame: {type(frame).__name__}")
    try:
        image = check_gray8(frame.image, frame.camera)
    except FrameError as exc:
        return DetectedFrame(frame, error=str(exc))
    try:
        detections = detector.detect(image)
    except _BAD_FRAME_ERRORS as exc:
        return DetectedFrame(frame, error=f"{type(exc).__name__}: {exc}")
    return DetectedFrame(frame, tuple(detections), detector.last_detect_ms)
