"""A scenario's camera rig (`sensing: {fidelity: camera, ...}`): which cameras
each boat carries, where, how fast they capture, and the docking cube.

    sensing:
      fidelity: camera
      frame_latency_s: 0.1         # capture -> arrival at the boat
      low_light: false
      cameras:                     # default: one forward camera, 1280x720, 60 deg
        - {name: front, yaw_deg: 0, hfov_deg: 60, rate_hz: 10}
    cube: {north_m: 0, east_m: 0, heading_deg: 180, height_m: 0.0}

Each camera sits on the hull's edge in its own direction (body frame: x
forward, y starboard), 0.4 m above the waterline, looking level.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from hil_sim.camera.renderer import CameraEffects
from hil_sim.camera.stream import CameraRig, RigCamera
from onboard.perception.camera_model import CameraInfo, CameraIntrinsics, MountPose
from onboard.perception.tag_layout import CubePlacement

CAMERA_KEYS = {"name", "yaw_deg", "hfov_deg", "width_px", "height_px", "rate_hz"}
SENSING_KEYS = {"fidelity", "cameras", "frame_latency_s", "low_light"}
CUBE_KEYS = {"north_m", "east_m", "heading_deg", "height_m"}
DEFAULT_CAMERAS = ({"name": "front", "yaw_deg": 0.0},)
# where a camera sits on a 1.2 m x 0.5 m hull: on the edge it looks out of
HULL_HALF_LENGTH_M = 0.55
HULL_HALF_BEAM_M = 0.25
CAMERA_HEIGHT_M = 0.4


class CameraRigError(ValueError):
    """A camera-rig or cube entry of a scenario that cannot be used."""


@dataclass(frozen=True)
class CameraRigSpec:
    cameras: tuple[RigCamera, ...]
    frame_latency_s: float


def _number(raw: Any, where: str, minimum: float | None = None) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        raise CameraRigError(f"{where}: expected a number, got {raw!r}")
    if minimum is not None and raw < minimum:
        raise CameraRigError(f"{where}: expected a number >= {minimum}, got {raw!r}")
    return float(raw)


def _mount(yaw_rad: float) -> MountPose:
    """On the hull's edge where the optical axis leaves it (a box of the hull's size)."""
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    reach = min(HULL_HALF_LENGTH_M / abs(c) if abs(c) > 1e-9 else math.inf,
                HULL_HALF_BEAM_M / abs(s) if abs(s) > 1e-9 else math.inf)
    return MountPose(x_m=reach * c, y_m=reach * s, z_m=-CAMERA_HEIGHT_M, yaw_rad=yaw_rad)


def camera_rig_spec(sensing: dict[str, Any], where: str = "sensing") -> CameraRigSpec:
    unknown = sorted(set(sensing) - SENSING_KEYS)
    if unknown:
        raise CameraRigError(f"{where}.{unknown[0]}: unknown key for fidelity camera; known: "
                             f"{', '.join(sorted(SENSING_KEYS))}")
    low_light = sensing.get("low_light", False)
    if not isinstance(low_light, bool):
        raise CameraRigError(f"{where}.low_light: expected true or false, got {low_light!r}")
    effects = CameraEffects.low_light() if low_light else CameraEffects()
    raw_cameras = sensing.get("cameras", list(DEFAULT_CAMERAS))
    if not isinstance(raw_cameras, list) or not raw_cameras:
        raise CameraRigError(f"{where}.cameras: expected a non-empty list of cameras")
    cameras = []
    for index, raw in enumerate(raw_cameras):
        at = f"{where}.cameras[{index}]"
        if not isinstance(raw, dict):
            raise CameraRigError(f"{at}: expected a mapping, got {raw!r}")
        unknown = sorted(set(raw) - CAMERA_KEYS)
        if unknown:
            raise CameraRigError(f"{at}.{unknown[0]}: unknown key; known: {', '.join(sorted(CAMERA_KEYS))}")
        yaw = math.radians(_number(raw.get("yaw_deg", 0.0), f"{at}.yaw_deg"))
        hfov = math.radians(_number(raw.get("hfov_deg", 60.0), f"{at}.hfov_deg", minimum=1.0))
        width = int(_number(raw.get("width_px", 1280), f"{at}.width_px", minimum=16))
        height = int(_number(raw.get("height_px", 720), f"{at}.height_px", minimum=16))
        rate = _number(raw.get("rate_hz", 10.0), f"{at}.rate_hz", minimum=0.1)
        name = raw.get("name", f"camera{index}")
        if not isinstance(name, str) or not name:
            raise CameraRigError(f"{at}.name: expected text, got {name!r}")
        info = CameraInfo(name, CameraIntrinsics.from_hfov(width, height, hfov), _mount(yaw))
        try:
            cameras.append(RigCamera(info, rate_hz=rate, effects=effects))
        except ValueError as exc:
            raise CameraRigError(f"{at}: {exc}") from None
    if len({c.camera.name for c in cameras}) != len(cameras):
        raise CameraRigError(f"{where}.cameras: camera names must differ")
    latency = _number(sensing.get("frame_latency_s", 0.1), f"{where}.frame_latency_s", minimum=0.0)
    return CameraRigSpec(tuple(cameras), latency)


def make_rig(spec: CameraRigSpec, boat_id: int, seed: int) -> CameraRig:
    return CameraRig(boat_id, list(spec.cameras), seed=seed)


def cube_placement(raw: dict[str, Any] | None, where: str = "cube") -> CubePlacement | None:
    if not raw:
        return None
    unknown = sorted(set(raw) - CUBE_KEYS)
    if unknown:
        raise CameraRigError(f"{where}.{unknown[0]}: unknown key; known: {', '.join(sorted(CUBE_KEYS))}")
    return CubePlacement(north_m=_number(raw.get("north_m", 0.0), f"{where}.north_m"),
                         east_m=_number(raw.get("east_m", 0.0), f"{where}.east_m"),
                         down_m=-_number(raw.get("height_m", 0.0), f"{where}.height_m"),
                         yaw_rad=math.radians(_number(raw.get("heading_deg", 0.0), f"{where}.heading_deg")))
