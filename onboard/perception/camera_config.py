"""The `cameras:` section: one entry per camera mounted on the boat.

    cameras:
      - name: front
        source: v4l2:///dev/v4l/by-id/usb-Arducam_12MP-video-index0
        width_px: 1280              # asked of a V4L2 device; the calibration's size must match
        height_px: 720
        rate_hz: 10                 # asked of a V4L2 device; a plain image folder's frame rate
        pixel_format: MJPG          # V4L2 FOURCC (MJPG, YUYV, GREY, ...)
        calibration: front.yaml     # OpenCV FileStorage YAML/XML or ROS camera_info YAML
        mount: {x_m: 0.55, y_m: 0.0, z_m: -0.4, yaw_deg: 0, pitch_deg: 0, roll_deg: 0}
        latency_ms: 30              # exposure to the read returning (live sources)
        playback: realtime          # file sources: realtime (its own rate) or clock (the autopilot's)
        start_ms: 0                 # file + clock: autopilot time of the first frame

Relative `calibration` and `file:` paths are taken from the config file's
folder. Everything is checked when the config is read: the source string, the
calibration file (loaded now, so a wrong or missing one stops the process with
one line), sizes, names. The mount is in the body frame (x forward, y
starboard, z down; docs/perception.md "Frames and the camera model"), angles in
degrees as people measure them.
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from onboard.config_reader import Section, show
from onboard.perception.calibration import CalibrationError, load_calibration
from onboard.perception.camera_model import CameraInfo, CameraModelError, MountPose
from onboard.perception.capture import RECORDING_INDEX, CaptureSettings, SourceSpec, parse_source

PLAYBACK_MODES = ("realtime", "clock")
_MOUNT_KEYS = ("x_m", "y_m", "z_m", "yaw_deg", "pitch_deg", "roll_deg")


@dataclass(frozen=True)
class CameraSetup:
    """One camera as the boat process runs it."""
    name: str
    source: SourceSpec
    settings: CaptureSettings
    camera: CameraInfo | None        # None: a recording folder whose index gives it
    mount: MountPose
    mount_given: bool                # the config's mount replaces a recording's
    calibration_file: str | None
    latency_ms: float
    playback: str                    # realtime | clock (file sources)
    start_ms: int


def _resolve(path: str, base: Path) -> str:
    p = Path(os.path.expanduser(path))
    return str(p if p.is_absolute() else base / p)


def _mount(s: Section) -> MountPose:
    values = {key: s.number(key, 0.0) for key in _MOUNT_KEYS}
    s.finish()
    for key in ("yaw_deg", "pitch_deg", "roll_deg"):
        if abs(values[key]) > 360.0:
            raise s.error(key, f"expected degrees in [-360, 360], got {show(values[key])}")
    return MountPose(values["x_m"], values["y_m"], values["z_m"], math.radians(values["yaw_deg"]),
                     math.radians(values["pitch_deg"]), math.radians(values["roll_deg"]))


def read_camera(s: Section, base: Path) -> CameraSetup:
    name = s.text("name")
    try:
        spec = parse_source(s.text("source"))
    except ValueError as exc:
        raise s.error("source", str(exc)) from None
    if spec.kind == "file":
        spec = SourceSpec("file", _resolve(str(spec.target), base), spec.text)
    width = s.integer("width_px", 0, ge=0, le=16384)
    height = s.integer("height_px", 0, ge=0, le=16384)
    if (width == 0) != (height == 0):
        raise s.error("width_px" if width == 0 else "height_px", "give both width_px and height_px, or neither")
    rate = s.number("rate_hz", 0.0, ge=0.0, le=1000.0)
    pixel_format = s.raw("pixel_format", "")
    if not isinstance(pixel_format, str) or len(pixel_format) > 4 or (pixel_format and not pixel_format.isprintable()):
        raise s.error("pixel_format", f"expected a V4L2 FOURCC of up to 4 characters (MJPG, YUYV, GREY), "
                      f"got {show(pixel_format)}")
    latency = s.number("latency_ms", 0.0, ge=0.0, le=2000.0)
    playback = s.choice("playback", PLAYBACK_MODES, "realtime")
    start_ms = s.integer("start_ms", 0, ge=0)
    if spec.kind != "file":
        for key in ("playback", "start_ms"):
            if s.has(key):
                raise s.error(key, f"only for file: sources (this camera's source is {spec.describe()})")
    mount_given = s.has("mount")
    mount = _mount(s.section("mount"))
    recording = spec.kind == "file" and os.path.isfile(os.path.join(str(spec.target), RECORDING_INDEX))
    calibration_file = None
    camera = None
    if s.has("calibration"):
        calibration_file = _resolve(s.text("calibration"), base)
        try:
            intrinsics = load_calibration(calibration_file)
        except CalibrationError as exc:
            raise s.error("calibration", str(exc)) from None
        if width and (width, height) != (intrinsics.width_px, intrinsics.height_px):
            raise s.error("calibration", f"{calibration_file} is for {intrinsics.width_px}x{intrinsics.height_px}, "
                          f"but this camera is set to {width}x{height}")
        if not width and spec.kind == "v4l2":      # ask the device for the calibrated size
            width, height = intrinsics.width_px, intrinsics.height_px
        try:
            camera = CameraInfo(name, intrinsics, mount)
        except CameraModelError as exc:
            raise s.error("mount", str(exc)) from None
    elif not recording:
        raise s.error("calibration", "missing (required): an OpenCV FileStorage or ROS camera_info file "
                      "(make one with `scarab camera calibrate`)")
    s.finish()
    return CameraSetup(name, spec, CaptureSettings(width, height, rate, pixel_format), camera, mount, mount_given,
                       calibration_file, latency, playback, start_ms)


def read_cameras(root: Section) -> tuple[CameraSetup, ...]:
    """The `cameras:` list of the boat config (empty when absent)."""
    root.used.add("cameras")
    raw: Any = root.data.get("cameras")
    if raw is None:
        return ()
    if not isinstance(raw, list) or not raw:
        raise root.error("cameras", f"expected a list of cameras (name, source, calibration, mount), got {show(raw)}")
    base = Path(root.file).resolve().parent if root.file and not root.file.startswith("<") else Path.cwd()
    setups = []
    for i, item in enumerate(raw):
        setups.append(read_camera(Section(root.file, f"cameras[{i}]", item), base))
    names = [c.name for c in setups]
    for i, name in enumerate(names):
        if name in names[:i]:
            raise root.error_at(f"cameras[{i}].name", f"{name!r} is used by another camera; names must differ")
    return tuple(setups)


