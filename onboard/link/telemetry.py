"""Autopilot telemetry -> boat time stamps and the own state.

The own state of a boat with GPS is the autopilot's own estimate
(LOCAL_POSITION_NED for position and velocity, ATTITUDE for heading and yaw
rate); this module is the one place that knows which MAVLink fields those are,
so an estimator of the boat's own (the dock's EKF) can produce the same OwnState.
"""
from __future__ import annotations

from onboard.control.own_state import AttitudeState, OwnState

# Messages whose stamp is milliseconds since autopilot boot.
_BOOT_MS_MESSAGES = frozenset({
    "ATTITUDE", "LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "SCALED_IMU", "SCALED_IMU2",
    "SCALED_IMU3", "SYSTEM_TIME", "ATTITUDE_QUATERNION",
})
# Messages whose time_usec is microseconds since boot in ArduPilot. (GPS_RAW_INT's
# time_usec may be UNIX time, SERVO_OUTPUT_RAW's is a uint32 that wraps after
# 71 minutes: neither is used for the clock.)
_BOOT_US_MESSAGES = frozenset({"RAW_IMU"})


def message_time_ms(msg) -> int | None:
    """Autopilot time (ms since boot) a message carries, or None if it has none we trust."""
    kind = msg.get_type()
    if kind in _BOOT_MS_MESSAGES:
        return int(msg.time_boot_ms)
    if kind in _BOOT_US_MESSAGES:
        return int(msg.time_usec) // 1000
    return None


class TelemetryState:
    """Latest position/velocity and attitude, each with its boat-clock stamp (ms)."""

    def __init__(self):
        self.position: tuple[float, float, float, float] | None = None   # n, e, vn, ve
        self.attitude: tuple[float, float] | None = None                 # yaw, yaw rate
        self.position_ms: int | None = None
        self.attitude_ms: int | None = None

    def reset(self) -> None:
        """Forget everything (autopilot reboot: its local origin may have moved)."""
        self.__init__()

    def update(self, msg, boat_ms: int | None) -> None:
        kind = msg.get_type()
        if boat_ms is None:
            return
        if kind == "LOCAL_POSITION_NED":
            if self.position_ms is None or boat_ms >= self.position_ms:
                self.position = (float(msg.x), float(msg.y), float(msg.vx), float(msg.vy))
                self.position_ms = boat_ms
        elif kind == "ATTITUDE":
            if self.attitude_ms is None or boat_ms >= self.attitude_ms:
                # ATTITUDE.yaw is in (-pi, pi], from north, clockwise (NED); yawspeed is the
                # body z rate (rad/s), i.e. the IMU's yaw rate after the autopilot's bias
                # correction - the rate feedback of the heading controller.
                self.attitude = (float(msg.yaw), float(msg.yawspeed))
                self.attitude_ms = boat_ms

    def attitude_state(self) -> AttitudeState | None:
        """Heading and yaw rate of the latest ATTITUDE: all a boat without GPS knows of
        itself (it never reads a position: there is none)."""
        if self.attitude is None:
            return None
        heading, rate = self.attitude
        return AttitudeState(heading_rad=heading, yaw_rate_radps=rate, time_s=self.attitude_ms / 1000.0)

    def own_state(self) -> OwnState | None:
        if self.position is None or self.attitude is None:
            return None
        n, e, vn, ve = self.position
        yaw, rate = self.attitude
        return OwnState(north_m=n, east_m=e, vel_north_mps=vn, vel_east_mps=ve,
                        heading_rad=yaw, yaw_rate_radps=rate,
                        position_time_s=self.position_ms / 1000.0,
                        attitude_time_s=self.attitude_ms / 1000.0)
