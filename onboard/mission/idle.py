"""The idle mission: the boat process runs, listens and logs, and does nothing to
the boat. What an installed boat runs until its crew chooses a mission.

It never asks the autopilot for a mode, never arms it, and never holds the
sticks: every tick's command hands the RC channels back to the radio (PWM 0),
so a person driving the boat by hand in MANUAL is not overridden. The tick
still runs on the autopilot's clock, so the log, the watchdog and the status
lines show a live link."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from onboard.control.own_state import AttitudeState
from onboard.mission.base import Guidance, Mission, attitude_log_fields


@dataclass(frozen=True, slots=True)
class IdleConfig:
    """No keys: `mission: {type: idle}`."""


class IdleMission(Mission):
    kind = "idle"
    Config = IdleConfig
    steering_telemetry = ("ATTITUDE",)     # the tick needs the autopilot's time; no position
    speed_loop = "open"
    takes_control = False

    def steering_state(self) -> AttitudeState | None:
        return self.host.telemetry.attitude_state()

    def step(self, state: Any, now_s: float, dt_s: float) -> Guidance:
        return Guidance(active=False)

    def tick_fields(self, now_s: float, attitude: AttitudeState | None) -> dict[str, Any]:
        return dict(mission_type="idle", **attitude_log_fields(attitude, now_s))

    def describe(self) -> str:
        return "idle (no mission chosen: no mode change, no arming, RC channels left to the radio)"
