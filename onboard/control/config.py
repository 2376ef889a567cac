"""The `control:` section: the control tick, the heading and speed loops, the RC
output and the thrusters (onboard/control/*). Read by onboard/config_reader.py."""
from __future__ import annotations

from dataclasses import dataclass

from onboard.config_reader import FieldError, setting
from onboard.control.thruster_health import ThrusterHealthConfig


@dataclass(frozen=True, slots=True)
class HeadingControlConfig:
    kp: float = setting(1.2, gt=0)                 # steering per rad of heading error
    ki: float = setting(0.05, ge=0)                # steering per rad*s
    kd: float = setting(0.6, ge=0)                 # steering per rad/s of measured yaw rate
    integral_limit: float = setting(0.3, ge=0)     # |ki * integral| cap, in steering units
    integral_zone_rad: float = setting(0.35, gt=0)   # integrate only while |error| is below this
    output_limit: float = setting(1.0, gt=0, le=1)   # |steering| cap


@dataclass(frozen=True, slots=True)
class SpeedControlConfig:
    kp: float = setting(0.4, ge=0)                 # throttle per m/s of speed error
    ki: float = setting(0.1, ge=0)                 # throttle per m
    integral_limit: float = setting(0.3, ge=0)     # |ki * integral| cap, in throttle units
    # (speed_mps, throttle) points, speed increasing: the throttle that holds each speed
    feedforward: tuple[tuple[float, float], ...] = setting(((0.0, 0.0), (2.0, 0.6)), min_items=2,
                                                           what="speed_mps, throttle")
    throttle_min: float = setting(0.0, ge=-1, le=1)
    throttle_max: float = setting(1.0, ge=-1, le=1)

    def __post_init__(self):
        ff = self.feedforward
        for i in range(1, len(ff)):
            if not ff[i][0] > ff[i - 1][0]:
                raise FieldError(f"feedforward[{i}]", f"expected speeds strictly increasing, "
                                 f"got {ff[i][0]:g} after {ff[i - 1][0]:g}")
        for i, (_, throttle) in enumerate(ff):
            if not -1.0 <= throttle <= 1.0:
                raise FieldError(f"feedforward[{i}]", f"expected a throttle in [-1, 1], got {throttle:g}")
        if not self.throttle_max > self.throttle_min:
            raise FieldError("throttle_max", f"expected a number > throttle_min ({self.throttle_min:g}), "
                             f"got {self.throttle_max:g}")

    @property
    def reverse_thrust(self) -> bool:
        """Whether the map can make reverse thrust (a negative minimum and a reverse point)."""
        return self.throttle_min < 0.0 and self.feedforward[0][1] < 0.0


@dataclass(frozen=True, slots=True)
class RcOutputConfig:
    steering_channel: int = setting(1, ge=1, le=8)   # ArduPilot RCMAP_ROLL default 1
    throttle_channel: int = setting(3, ge=1, le=8)   # ArduPilot RCMAP_THROTTLE default 3
    pwm_center_us: int = setting(1500, ge=800, le=2200)
    pwm_half_range_us: int = setting(400, ge=1, le=1000)   # PWM change for a full command (+-1)
    steering_reversed: bool = setting(False)
    # the autopilot mirrors steering while throttle < 0 (PILOT_STEER_TYPE 0/2)
    steering_flips_in_reverse: bool = setting(True)

    def __post_init__(self):
        if self.steering_channel == self.throttle_channel:
            raise FieldError("throttle_channel", f"expected a channel different from steering_channel, "
                             f"got {self.throttle_channel}")


@dataclass(frozen=True, slots=True)
class ThrusterConfig:
    """How the thrusters turn commands into thrust; used by the open-loop speed
    (onboard/control/thrust.py) to keep the net thrust of a turn what the speed map wants."""
    skid_steer: bool = setting(True)               # two thrusters mixed as throttle +- steering
    thrust_exponent: float = setting(2.0, ge=1.0, le=3.0)   # thrust ~ |command|^exponent
    reverse_thrust_ratio: float = setting(0.76, gt=0, le=1.5)   # full reverse / full forward thrust


@dataclass(frozen=True, slots=True)
class ControlConfig:
    period_s: float = setting(0.1, ge=0.01, le=1.0)
    stale_after_s: float = setting(1.0, gt=0)      # own state older than this (autopilot time) -> neutral
    heading: HeadingControlConfig = HeadingControlConfig()
    speed: SpeedControlConfig = SpeedControlConfig()
    rc: RcOutputConfig = RcOutputConfig()
    thrusters: ThrusterConfig = ThrusterConfig()
    thruster_health: ThrusterHealthConfig = ThrusterHealthConfig()

    def __post_init__(self):
        if abs(round(self.period_s * 1000) - self.period_s * 1000) > 1e-6:
            raise FieldError("period_s", f"expected a whole number of milliseconds, got {self.period_s:g}")

    @property
    def period_ms(self) -> int:
        return int(round(self.period_s * 1000))
