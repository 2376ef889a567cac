"""The waypoint mission: follow a polyline of local-NED waypoints with ILOS
guidance (onboard/mission/waypoint_guidance.py) on the autopilot's own
position estimate (LOCAL_POSITION_NED, GPS), then hold at or stop near the
last one. Through a lost fix it coasts on its last velocity over ground with a
growing 1-sigma (onboard/estimation/dead_reckoning.py), slowing and then holding
its heading without driving as the sigma grows, until a fix returns."""
from __future__ import annotations

from typing import Any

from onboard.boat_log import log_value as _r
from onboard.config_reader import Section, read_dataclass
from onboard.control.own_state import OwnState
from onboard.estimation.dead_reckoning import coast_sigma_m, coasted_state, speed_factor
from onboard.mission.base import Guidance, Mission
from onboard.mission.waypoint_guidance import WaypointGuidance, WaypointsConfig, WaypointStatus


class WaypointsMission(Mission):
    kind = "waypoints"
    Config = WaypointsConfig
    # position and heading of the same instant (onboard/clock.py tick rule)
    steering_telemetry = ("ATTITUDE", "LOCAL_POSITION_NED")

    @classmethod
    def read_config(cls, section: Section, boat_id: int) -> WaypointsConfig:
        section.forbid(("formation",), "only for mission.type formation (this mission is waypoints; "
                       "set mission.type: formation)")
        return read_dataclass(section, WaypointsConfig)

    def __init__(self, host):
        super().__init__(host)
        self.guidance = WaypointGuidance(self.cfg)
        self.status: WaypointStatus | None = None
        self._now_s = 0.0
        self.coast_sigma_m: float | None = None     # None: on a fix
        self._coast_phase = "fix"                   # fix | coasting | holding
        self._coast_from_s = 0.0

    @property
    def speed_loop(self) -> str:
        # coasting, the velocity over ground is the last fix's, not a measurement:
        # the throttle comes from the feed-forward map
        return "closed" if self.coast_sigma_m is None else "open"

    def prepare(self, now_s: float, frames: list) -> None:
        self.status = None
        self._now_s = now_s

    def steering_state(self) -> OwnState | None:
        state = self.host.telemetry.own_state()
        coast = self.cfg.coast
        since_fix_s = None if state is None else self._now_s - state.position_time_s
        if state is None or not coast.enabled or since_fix_s <= coast.after_s:
            self._coast_to("fix", None, since_fix_s)
            return state
        attitude = self.host.telemetry.attitude_state()
        if attitude is None or attitude.age_s(self._now_s) > self.host.cfg.control.stale_after_s:
            return state                            # no heading either: nothing to steer by
        sigma_m = coast_sigma_m(coast, since_fix_s)
        self._coast_to("holding" if speed_factor(coast, sigma_m) == 0.0 else "coasting", sigma_m, since_fix_s)
        return coasted_state(state, attitude, self._now_s)

    def _coast_to(self, phase: str, sigma_m: float | None, since_fix_s: float | None) -> None:
        self.coast_sigma_m = sigma_m
        if phase == self._coast_phase:
            return
        was, self._coast_phase = self._coast_phase, phase
        if phase == "fix":
            lost_s = self._now_s - self._coast_from_s
            self.host.emit("position_regained", f"position fix back after {lost_s:.1f} s without",
                           lost_s=lost_s)
            return
        if was == "fix":
            self._coast_from_s = self._now_s - since_fix_s
        if phase == "coasting" and was == "fix":
            self.host.emit("position_coasting", f"no position fix for {since_fix_s:.1f} s: coasting on the "
                           "last velocity, slowing as the estimate's 1-sigma grows", sigma_m=sigma_m)
        elif phase == "holding":
            self.host.emit("position_uncertain_hold", f"position 1-sigma {sigma_m:.1f} m: holding heading, "
                           "not driving, until a fix returns", sigma_m=sigma_m)

    def step(self, state: OwnState, now_s: float, dt_s: float) -> Guidance:
        started = self.guidance.started
        self.status = status = self.guidance.step(state, dt_s)
        leg = self.guidance.resumed_leg
        if not started and leg is not None:
            self.host.emit("mission_resumed", f"alongside the leg from waypoint {leg} to {leg + 1}: "
                           "following it on from here (not going back to the first waypoint)",
                           from_waypoint=leg, north_m=state.north_m, east_m=state.east_m)
        speed = status.speed_cmd_mps
        if self.coast_sigma_m is not None:
            speed *= speed_factor(self.cfg.coast, self.coast_sigma_m)
        return Guidance(status.active, status.heading_cmd_rad, speed)

    def tick_fields(self, now_s: float, state: OwnState | None) -> dict[str, Any]:
        rec: dict[str, Any] = {}
        if state is not None:
            rec.update(north_m=_r(state.north_m), east_m=_r(state.east_m),
                       heading_rad=_r(state.heading_rad, 5), yaw_rate_radps=_r(state.yaw_rate_radps, 5),
                       vel_north_mps=_r(state.vel_north_mps), vel_east_mps=_r(state.vel_east_mps),
                       speed_mps=_r(state.surge_over_ground_mps), state_age_s=_r(state.age_s(now_s), 3))
            if self.coast_sigma_m is not None:
                rec.update(coast_sigma_m=_r(self.coast_sigma_m, 3))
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
