"""The pinhole camera model shared by the renderer (hil_sim/camera) and the
detector side (onboard/perception): intrinsics, distortion, and the mount of
the camera on the boat.

Pixel convention: OpenCV's - pixel (0, 0)'s centre is at (0.0, 0.0), so a W x H
image spans [-0.5, W-0.5] x [-0.5, H-0.5] and its centre is ((W-1)/2, (H-1)/2).

Frames: body (x forward, y starboard, z down) and camera (OpenCV: x right, y
down, z along the optical axis). The mount gives the camera's position on the
body and the yaw/pitch/roll (Z-Y-X) of a camera-forward frame (x along the
optical axis, y right, z down) relative to the body: yaw 0, pitch 0, roll 0 is a
camera looking over the bow with the image upright; yaw +90 deg looks to
starboard; pitch is nose-up positive as for a boat, so pitch -5 deg looks 5 deg
down at the water.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from onboard.perception.geometry import R_FWD_CV, Pose, euler_zyx


class CameraModelError(ValueError):
    """A camera description that cannot be used; the message names the field."""


@dataclass(frozen=True)
class CameraIntrinsics:
    width_px: int
    height_px: int
    fx_px: float
    fy_px: float
    cx_px: float
    cy_px: float
    # Brown-Conrady coefficients in OpenCV's order (k1, k2, p1, p2[, k3]); empty = none
    dist: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        if not (isinstance(self.width_px, int) and isinstance(self.height_px, int)
                and self.width_px > 0 and self.height_px > 0):
            raise CameraModelError(f"camera size must be positive integers, got {self.width_px}x{self.height_px}")
        for name in ("fx_px", "fy_px", "cx_px", "cy_px"):
            value = getattr(self, name)
            if not math.isfinite(value):
                raise CameraModelError(f"camera {name} must be finite, got {value}")
        if self.fx_px <= 0 or self.fy_px <= 0:
            raise CameraModelError(f"camera focal lengths must be > 0, got {self.fx_px}, {self.fy_px}")
        if len(self.dist) not in (0, 4, 5, 8) or not all(math.isfinite(d) for d in self.dist):
            raise CameraModelError(f"camera dist must be 0, 4, 5 or 8 finite numbers, got {list(self.dist)}")

    @staticmethod
    def from_hfov(width_px: int, height_px: int, hfov_rad: float, dist: tuple[float, ...] = ()) -> "CameraIntrinsics":
        """Square pixels, principal point at the image centre, focal length from
        the horizontal field of view: fx = (W/2) / tan(hfov/2)."""
        if not (0.0 < hfov_rad < math.pi):
            raise CameraModelError(f"horizontal field of view must be in (0, 180) deg, got {math.degrees(hfov_rad)}")
        f = (width_px / 2.0) / math.tan(hfov_rad / 2.0)
        return CameraIntrinsics(width_px, height_px, f, f, (width_px - 1) / 2.0, (height_px - 1) / 2.0, tuple(dist))

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]])

    @property
    def dist_coeffs(self) -> np.ndarray:
        return np.array(self.dist if self.dist else (0.0, 0.0, 0.0, 0.0, 0.0), dtype=float)

    @property
    def has_distortion(self) -> bool:
        return any(d != 0.0 for d in self.dist)

    @property
    def hfov_rad(self) -> float:
        return 2.0 * math.atan((self.width_px / 2.0) / self.fx_px)

    def project(self, points_cam: np.ndarray) -> np.ndarray:
        """Points (N,3) in the camera frame (z > 0) -> pixels (N,2), with distortion."""
        p = np.asarray(points_cam, dtype=float).reshape(-1, 3)
        x = p[:, 0] / p[:, 2]
        y = p[:, 1] / p[:, 2]
        if self.has_distortion:
            d = list(self.dist) + [0.0] * (8 - len(self.dist))
            k1, k2, p1, p2, k3, k4, k5, k6 = d
            r2 = x * x + y * y
            radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
            xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
            yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
            x, y = xd, yd
        return np.stack([self.fx_px * x + self.cx_px, self.fy_px * y + self.cy_px], axis=1)


@dataclass(frozen=True)
class MountPose:
    """Where the camera sits on the body and which way it looks (see module doc)."""

    x_m: float = 0.0
    y_m: float = 0.0
    z_m: float = 0.0
    yaw_rad: float = 0.0
    pitch_rad: float = 0.0
    roll_rad: float = 0.0

    def __post_init__(self) -> None:
        for name in ("x_m", "y_m", "z_m", "yaw_rad", "pitch_rad", "roll_rad"):
            if not math.isfinite(getattr(self, name)):
                raise CameraModelError(f"camera mount {name} must be finite, got {getattr(self, name)}")

    @property
    def R_body_cam(self) -> np.ndarray:
        """OpenCV camera frame -> body frame."""
        return euler_zyx(self.yaw_rad, self.pitch_rad, self.roll_rad) @ R_FWD_CV

    @property
    def t_body_cam(self) -> np.ndarray:
        return np.array([self.x_m, self.y_m, self.z_m])

    @property
    def T_body_cam(self) -> Pose:
        return Pose(self.R_body_cam, self.t_body_cam)


@dataclass(frozen=True)
class CameraInfo:
    """Everything a frame needs to be turned into geometry."""

    name: str
    intrinsics: CameraIntrinsics
    mount: MountPose = field(default_factory=MountPose)

    def to_wire(self) -> dict[str, Any]:
        """The `frame` packet header fields of onboard/perception/wire.py."""
        k = self.intrinsics
        m = self.mount
        return {"camera": self.name, "width": k.width_px, "height": k.height_px,
                "intrinsics": {"fx": k.fx_px, "fy": k.fy_px, "cx": k.cx_px, "cy": k.cy_px,
                               "dist": list(k.dist)},
                "mount": {"x_m": m.x_m, "y_m": m.y_m, "z_m": m.z_m, "yaw_rad": m.yaw_rad,
                          "pitch_rad": m.pitch_rad, "roll_rad": m.roll_rad}}

    @staticmethod
    def from_wire(header: dict[str, Any]) -> "CameraInfo":
        """Inverse of to_wire; CameraModelError names the missing or bad field."""
        try:
            intr = header["intrinsics"]
            mount = header.get("mount") or {}
            intrinsics = CameraIntrinsics(
                int(header["width"]), int(header["height"]), float(intr["fx"]), float(intr["fy"]),
                float(intr["cx"]), float(intr["cy"]), tuple(float(d) for d in intr.get("dist", ()) or ()))
            mount_pose = MountPose(**{key: float(mount.get(key, 0.0)) for key in
                                      ("x_m", "y_m", "z_m", "yaw_rad", "pitch_rad", "roll_rad")})
            return CameraInfo(str(header.get("camera", "camera")), intrinsics, mount_pose)
        except KeyError as exc:
            raise CameraModelError(f"frame header lacks {exc.args[0]!r}") from None
        except (TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, CameraModelError):
                raise
            raise CameraModelError(f"frame header has a bad camera field: {exc}") from None


# The project's default camera: 1280 x 720, 60 deg horizontal field of
# view, no distortion, 0.4 m above the waterline at the bow, looking ahead.
DEFAULT_WIDTH_PX = 1280
DEFAULT_HEIGHT_PX = 720
DEFAULT_HFOV_RAD = math.radians(60.0)


def default_camera(name: str = "front", mount: MountPose | None = None) -> CameraInfo:
    return CameraInfo(name, CameraIntrinsics.from_hfov(DEFAULT_WIDTH_PX, DEFAULT_HEIGHT_PX, DEFAULT_HFOV_RAD),
                      mount if mount is not None else MountPose(x_m=0.5, z_m=-0.4))
