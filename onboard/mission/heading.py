"""The heading mission: steer one compass heading at one speed for a set time,
then stop. A field check of the heading loop and the speed map (a boat on a
straight run at a known throttle, without GPS), and the smallest complete
mission plug-in: docs/boat-process.md, "Writing a mission", walks through it.

Headings are the autopilot's (its compass frame, from north clockwise); the
speed goes to the throttle through the feed-forward map alone."""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from onboard.angles import wrap_pi
from onboard.boat_log import log_value as _r
from onboard.config_reader import setting
from onboard.control.own_state import AttitudeState
from onboard.mission.base import Guidance, Mission, attitude_log_fields


@dataclass(frozen=True, slots=True)
class HeadingConfig:
    heading_deg: float = setting(ge=-180, le=360)   # the compass heading to hold
    speed_mps: float = setting(0.5, ge=0, le=5)     # open loop, through control.speed.feedforward
    duration_s: float = setting(30.0, gt=0)         # from the first tick in control; then stop


class HeadingMission(Mission):
    kind = "heading"
    Config = HeadingConfig
    steering_telemetry = ("ATTITUDE",)     # no position needed: the tick waits for ATTITUDE alone
    speed_loop = "open"
    output_modes = ("steer_throttle",)

    def __init__(self, host):
        super().__init__(host)
        self.heading_cmd_rad = wrap_pi(math.radians(self.cfg.heading_deg))
        self.started_s: float | None = None
        self.complete = False

    def steering_state(self) -> AttitudeState | None:
        return self.host.telemetry.attitude_state()

    def step(self, attitude: AttitudeState, now_s: float, dt_s: float) -> Guidance:
        if self.started_s is None:
            self.started_s = now_s
        self.complete = now_s - self.started_s >= self.cfg.duration_s
        if self.complete:
            return Guidance(active=False)
        return Guidance(True, self.heading_cmd_rad, self.cfg.speed_mps)

    def tick_fields(self, now_s: float, attitude: AttitudeState | None) -> dict[str, Any]:
        error = None if attitude is None else wrap_pi(self.heading_cmd_rad - attitude.heading_rad)
        return dict(mission_type="heading", **attitude_log_fields(attitude, now_s),
                    heading_error_rad=_r(error, 5),
                    elapsed_s=None if self.started_s is None else _r(now_s - self.started_s, 3),
                    mission_complete=self.complete)

    def after_tick(self, now_s: float) -> None:
        if self.complete:
            self.announce_complete(f"heading run done at t={now_s:.1f} s; stopped")

    def start_fields(self) -> dict[str, Any]:
        return dict(heading_deg=self.cfg.heading_deg, speed_mps=self.cfg.speed_mps,
                    duration_s=self.cfg.duration_s)

    def describe(self) -> str:
        return f"heading {self.cfg.heading_deg:g} deg at {self.cfg.speed_mps:g} m/s for {self.cfg.duration_s:g} s"
