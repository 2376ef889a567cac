"""The waypoint mission: follow a polyline of local-NED waypoints with ILOS
guidance (onboard/mission/waypoint_guidance.py) on the autopilot's own
position estimate (LOCAL_POSITION_NED, GPS), then hold at or stop near the
last one."""
from __future__ import annotations

from typing import Any

from onboard.boat_log import log_value as _r
from onboard.config_reader import Section, read_dataclass
from onboard.control.own_state import OwnState
from onboard.mission.base import Guidance, Mission
from onboard.mission.waypoint_guidance import WaypointGuidance, WaypointsConfig, WaypointStatus


class WaypointsMission(Mission):
    kind = "waypoints"
    Config = WaypointsConfig
    # position and heading of the same instant (onboard/clock.py tick rule)
    steering_telemetry = ("ATTITUDE", "LOCAL_POSITION_NED")
    speed_loop = "closed"

    @classmethod
    def read_config(cls, section: Section, boat_id: int) -> WaypointsConfig:
        section.forbid(("formation",), "only for mission.type formation (this mission is waypoints; "
                       "set mission.type: formation)")
        return read_dataclass(section, WaypointsConfig)

    def __init__(self, host):
        super().__init__(host)
        self.guidance = WaypointGuidance(self.cfg)
        self.status: WaypointStatus | None = None

    def prepare(self, now_s: float, frames: list) -> None:
        self.status = None

    def steering_state(self) -> OwnState | None:
        return self.host.telemetry.own_state()

    def step(self, state: OwnState, now_s: float, dt_s: float) -> Guidance:
        started = self.guidance.started
        self.status = status = self.guidance.step(state, dt_s)
        leg = self.guidance.resumed_leg
        if not started and leg is not None:
            self.host.emit("mission_resumed", f"alongside the leg from waypoint {leg} to {leg + 1}: "
                           "following it on from here (not going back to the first waypoint)",
                           from_waypoint=leg, north_m=state.north_m, east_m=state.east_m)
        return Guidance(status.active, status.heading_cmd_rad, status.speed_cmd_mps)

    def tick_fields(self, now_s: float, state: OwnState | None) -> dict[str, Any]:
        rec: dict[str, Any] = {}
        if state is not None:
            rec.update(north_m=_r(state.north_m), east_m=_r(state.east_m),
                       heading_rad=_r(state.heading_rad, 5), yaw_rate_radps=_r(state.yaw_rate_radps, 5),
                       vel_north_mps=_r(state.vel_north_mps), vel_east_mps=_r(state.vel_east_mps),
                       speed_mps=_r(state.surge_over_ground_mps), state_age_s=_r(state.age_s(now_s), 3))
        else:
            rec.update(north_m=None, east_m=None, heading_rad=None, yaw_rate_radps=None,
                       vel_north_mps=None, vel_east_mps=None, speed_mps=None, state_age_s=None)
        status = self.status
        if status is not None:
            rec.update(phase=status.phase, leg=status.leg_index, legs=status.leg_count,
                       along_track_m=_r(status.along_track_m), cross_track_m=_r(status.cross_track_m),
                       dist_to_wp_m=_r(status.distance_to_waypoint_m),
                       los_correction_m=_r(status.los_correction_m),
                       mission_complete=status.complete,
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0)
        else:
            rec.update(phase="waiting", leg=None, legs=None, along_track_m=None, cross_track_m=None,
                       dist_to_wp_m=None, los_correction_m=None,
                       mission_complete=self.guidance.complete, heading_cmd_rad=None, speed_cmd_mps=None)
        return rec

    def after_tick(self, now_s: float) -> None:
        if self.status is not None and self.status.complete:
            self.announce_complete(f"mission complete at t={now_s:.1f} s; "
                                   + ("holding at the last waypoint" if self.cfg.at_end == "hold" else "stopped"),
                                   at_end=self.cfg.at_end)

    def start_fields(self) -> dict[str, Any]:
        return dict(waypoints_ned_m=[list(p) for p in self.cfg.waypoints_ned_m], speed_mps=self.cfg.speed_mps)

    def describe(self) -> str:
        return f"{len(self.cfg.waypoints_ned_m)} waypoint(s) at {self.cfg.speed_mps:g} m/s"
