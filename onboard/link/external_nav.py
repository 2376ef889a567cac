"""The mission's own pose to the autopilot, for ArduPilot EKF3's ExternalNav
position source (`EK3_SRC1_POSXY 6`, `VISO_TYPE 1`; docs/field-link.md).

VISION_POSITION_ESTIMATE, not ODOMETRY: the pose is what the boat has (a
position in local NED with its covariance); its velocity comes from the same
cube fixes, and sending it as a second measurement (ODOMETRY's velocity, fused
when `EK3_SRC1_VELXY 6`) would have EKF3 count the fixes twice; ODOMETRY
would also need an attitude quaternion to rotate that velocity, and EKF3 uses
the compass for yaw here. Fields:

- `usec`: the pose's time on the autopilot clock (its `time_boot_ms`, in us),
  so ArduPilot's jitter correction maps it onto its own time with no offset to
  learn; the boat clock's reboot offset is taken back out.
- `x, y, z`: north, east, 0 (a boat's height is the water surface).
- `roll, pitch, yaw`: NaN. EKF3 then takes no attitude from the message
  (`writeExtNavData` skips a NaN quaternion); the heading is the compass's.
- `covariance` (the upper triangle of the 6x6 pose covariance, row-major): the
  position block from the estimate, (0.1 m)^2 down; the attitude variances a
  finite "unknown" (pi rad)^2 and the cross terms with attitude 0. They must be
  finite: ArduPilot turns them into an angle error and constrains it, and a NaN
  there is an internal error that blocks arming.
- `reset_counter`: changes whenever the estimate jumped (a filter reset), so EKF3
  resets to the new position instead of fusing the jump.
"""
from __future__ import annotations

import math
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.mission.base import PoseEstimate

DOWN_VARIANCE_M2 = 0.01
UNKNOWN_ANGLE_VARIANCE_RAD2 = math.pi ** 2


def pose_covariance(cov_ne_m2: tuple[float, float, float]) -> list[float]:
    """The 21 entries of VISION_POSITION_ESTIMATE.covariance for a horizontal position."""
    nn, ne, ee = cov_ne_m2
    cov = [0.0] * 21
    cov[0], cov[1], cov[6] = nn, ne, ee          # (x,x) (x,y) (y,y)
    cov[11] = DOWN_VARIANCE_M2                   # (z,z)
    cov[15] = cov[18] = cov[20] = UNKNOWN_ANGLE_VARIANCE_RAD2    # roll, pitch, yaw
    return cov


def vision_position_estimate(pose: PoseEstimate, offset_ms: int) -> mavlink2.MAVLink_message:
    """The message for a pose stamped on the boat clock (autopilot time + offset_ms)."""
    autopilot_us = max(int(round(pose.time_s * 1e6)) - offset_ms * 1000, 0)
    nan = float("nan")
    return mavlink2.MAVLink_vision_position_estimate_message(
        autopilot_us, pose.north_m, pose.east_m, 0.0, nan, nan, nan,
        pose_covariance(pose.cov_ne_m2), pose.reset_counter & 0xFF)


def set_gps_global_origin(target_system: int, lat_deg: float, lon_deg: float,
                          time_usec: int) -> mavlink2.MAVLink_message:
    """The EKF origin at the water surface (altitude 0 m: a boat's height is not its business)."""
    return mavlink2.MAVLink_set_gps_global_origin_message(
        target_system, int(round(lat_deg * 1e7)), int(round(lon_deg * 1e7)), 0, time_usec)


class ExternalNavSender:
    """One VISION_POSITION_ESTIMATE per control tick that has a pose (10 Hz at the
    default period: inside ArduPilot's 50 Hz limit and its 300 ms health timeout),
    and, when an origin is given, SET_GPS_GLOBAL_ORIGIN at the first tick and every
    ORIGIN_REPEAT_S after (ArduPilot keeps the first it gets and ignores the rest;
    the repeats cover an autopilot that rebooted or was not listening yet)."""

    ORIGIN_REPEAT_S = 10.0

    def __init__(self, send: Callable[[mavlink2.MAVLink_message], None], target_system: int,
                 origin_deg: tuple[float, float] | None = None):
        self._send = send
        self.target_system = target_system
        self.origin_deg = origin_deg
        self._origin_sent_s: float | None = None
        self.sent = 0
        self.ticks_without_pose = 0
        self.last_sent_s: float | None = None

    def tick(self, now_s: float, pose: PoseEstimate | None, offset_ms: int) -> None:
        if self.origin_deg is not None and (self._origin_sent_s is None
                                            or now_s - self._origin_sent_s >= self.ORIGIN_REPEAT_S - 1e-9):
            self._origin_sent_s = now_s
            self._send(set_gps_global_origin(self.target_system, *self.origin_deg,
                                             max(int(round(now_s * 1e6)) - offset_ms * 1000, 0)))
        if pose is None or not all(math.isfinite(v) for v in (pose.north_m, pose.east_m, *pose.cov_ne_m2)):
            self.ticks_without_pose += 1
            return
        self._send(vision_position_estimate(pose, offset_ms))
        self.sent += 1
        self.last_sent_s = pose.time_s

    def stats(self) -> dict:
        return {"external_nav_sent": self.sent, "external_nav_ticks_without_pose": self.ticks_without_pose}
