"""Coasting through a lost position fix: where the boat is, from its last fix and
velocity over ground, and how sure that is.

A boat that loses its GPS still knows its heading and yaw rate (compass, gyro) and
its last velocity over ground, which already holds the current and the leeway of
its wind. Carrying that velocity on is the best guess of where it is; the guess's
1-sigma grows from the last fix's as the velocity's own uncertainty, integrated:
sigma(dt)^2 = sigma_fix^2 + (velocity_sigma * dt)^2 (a constant unknown velocity
error; the current, the wind and the boat's own speed change while it coasts).
The mission slows in proportion as sigma passes `slow_sigma_m` and stops driving
at `hold_sigma_m` (docs/faults.md). Pure: no clocks, no I/O.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

from onboard.config_reader import FieldError, setting
from onboard.control.own_state import AttitudeState, OwnState


@dataclass(frozen=True, slots=True)
class CoastConfig:
    enabled: bool = setting(True)
    after_s: float = setting(0.5, gt=0)               # a fix older than this (boat clock): coast
    fix_sigma_m: float = setting(0.5, gt=0)           # 1-sigma of the last fix
    velocity_sigma_mps: float = setting(0.3, gt=0)    # of the velocity carried on
    slow_sigma_m: float = setting(1.5, gt=0)          # beyond this, slow in proportion ...
    hold_sigma_m: float = setting(5.0, gt=0)          # ... to zero speed here (heading still held)

    def __post_init__(self):
        if not self.hold_sigma_m > self.slow_sigma_m:
            raise FieldError("hold_sigma_m", f"expected a number > slow_sigma_m ({self.slow_sigma_m:g}), "
                             f"got {self.hold_sigma_m:g}")


def coasted_state(last: OwnState, attitude: AttitudeState, now_s: float) -> OwnState:
    """The last fix carried on at its velocity over ground to now_s, with the current
    heading and yaw rate; stamped now (it is this instant's best estimate)."""
    dt_s = max(0.0, now_s - last.position_time_s)
    return replace(last, north_m=last.north_m + last.vel_north_mps * dt_s,
                   east_m=last.east_m + last.vel_east_mps * dt_s,
                   heading_rad=attitude.heading_rad, yaw_rate_radps=attitude.yaw_rate_radps,
                   position_time_s=now_s, attitude_time_s=attitude.time_s)


def coast_sigma_m(cfg: CoastConfig, since_fix_s: float) -> float:
    return math.hypot(cfg.fix_sigma_m, cfg.velocity_sigma_mps * max(0.0, since_fix_s))


def speed_factor(cfg: CoastConfig, sigma_m: float) -> float:
    """1 below slow_sigma_m, falling linearly to 0 at hold_sigma_m."""
    return min(1.0, max(0.0, (cfg.hold_sigma_m - sigma_m) / (cfg.hold_sigma_m - cfg.slow_sigma_m)))
