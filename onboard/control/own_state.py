"""What the controllers know about their own boat: on a boat with GPS it comes
straight from the autopilot's telemetry (onboard/link/telemetry.py); the dock's
EKF produces the same type (onboard/estimation/own_state_adapter.py), and the
controllers cannot tell the two apart."""
from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class OwnState:
    """Own pose and velocity. Frames: position and velocity in local NED (over
    ground); heading from north, clockwise, (-pi, pi]; yaw rate about body z
    (down), positive turning to starboard. Times are boat-clock seconds
    (onboard/clock.py) of the measurements they came from."""
    north_m: float
    east_m: float
    vel_north_mps: float
    vel_east_mps: float
    heading_rad: float
    yaw_rate_radps: float
    position_time_s: float
    attitude_time_s: float

    @property
    def speed_over_ground_mps(self) -> float:
        return math.hypot(self.vel_north_mps, self.vel_east_mps)

    @property
    def surge_over_ground_mps(self) -> float:
        """Velocity over ground projected on the bow direction: what the speed
        controller regulates (it can go negative when pushed backwards)."""
        return (self.vel_north_mps * math.cos(self.heading_rad)
                + self.vel_east_mps * math.sin(self.heading_rad))

    def age_s(self, now_s: float) -> float:
        """Age of the older of the two measurements."""
        return now_s - min(self.position_time_s, self.attitude_time_s)


@dataclass(frozen=True, slots=True)
class AttitudeState:
    """All a formation boat knows about itself: the autopilot's heading (from its
    compass/AHRS, any fixed offset from true north is harmless: the formation
    commands are relative) and the gyro yaw rate, stamped on the boat clock.
    Deliberately no position and no velocity: the formation mission runs without
    GPS, so the type it gets cannot carry them."""
    heading_rad: float
    yaw_rate_radps: float
    time_s: float

    def age_s(self, now_s: float) -> float:
        return now_s - self.time_s
