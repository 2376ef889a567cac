"""The dock mission: find the docking cube with the cameras, localise on its
AprilTags (and GPS, when there is one) in the EKF, go to a stand-off point given
in the cube's frame and hold it (onboard/mission/dock_guidance.py,
docs/docking.md).

Frames come over the perception stream and go through the boat's own camera
pipeline at the tick (onboard/localisation.py `Localiser`: cube fixes and the
IMU, and GNSS when there is a fix, into the EKF); the guidance steers on the
EKF's estimate with the autopilot's attitude."""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.boat_log import log_value as _r
from onboard.config_reader import Section, build, read_dataclass
from onboard.control.own_state import AttitudeState
from onboard.localisation import GpsFixReader, LocalisationEstimate, Localiser, VisionFrontEnd
from onboard.mission.base import Guidance, Mission, PoseEstimate, attitude_log_fields
from onboard.mission.dock_events import DockFixWatch
from onboard.mission.dock_guidance import (ApproachConfig, CubePose, DockConfig, DockGuidance, DockStatus,
                                           HoldConfig, SearchConfig)
from onboard.perception.config import seen_through
from onboard.perception.frame_queue import process_frames

_OTHER_MISSION_KEYS = ("waypoints_ned_m", "speed_mps", "start_from_current_position", "guidance",
                       "at_end", "hold_speed_mps", "formation")
# The localiser takes every GNSS fix (GPS_RAW_INT) once; 5 Hz is a u-blox M8's
# default navigation rate and the emulator's SIM_GPS_HZ.
_GPS_RATE_HZ = 5.0
# Five fixes missed in a row is a lost fix, not a late one.
_GPS_LOST_AFTER_S = 5.0 / _GPS_RATE_HZ


@dataclass(frozen=True, slots=True)
class DockMissionConfig:
    """`mission:` of a dock mission: the guidance's DockConfig, and how high the
    cube's bottom face is above the water (for the vision pipeline)."""
    dock: DockConfig
    cube_height_m: float


def read_dock_config(s: Section) -> DockMissionConfig:
    """The cube's pose is required (`scarab swarm` fills it from the scenario)."""
    s.forbid(_OTHER_MISSION_KEYS, "not a key of mission.type dock (a dock mission goes to "
             "mission.standoff_cube_m, in the cube's frame)")
    standoff = s.pair("standoff_cube_m", what="x_m out of tag 0's face, y_m to its right")
    c = s.section("cube")
    cube = CubePose(north_m=c.number("north_m"), east_m=c.number("east_m"),
                    heading_rad=math.radians(c.number("heading_deg", 0.0)))
    height = c.number("height_m", 0.0, ge=0.0)
    c.finish()
    values: dict[str, Any] = {}
    for key in ("hold_s", "localised_sigma_m", "lost_sigma_m", "max_turn_rate_radps"):
        if key in s.data:
            values[key] = s.number(key)
        else:
            s.used.add(key)
    if "use_current_estimate" in s.data:
        values["use_current_estimate"] = s.boolean("use_current_estimate")
    else:
        s.used.add("use_current_estimate")
    for key, cls in (("search", SearchConfig), ("approach", ApproachConfig), ("hold", HoldConfig)):
        if key in s.data:
            values[key] = read_dataclass(s.section(key), cls)
        else:
            s.used.add(key)
    s.finish()
    dock = build(s, DockConfig, dict(standoff_cube_m=standoff, cube=cube, **values))
    return DockMissionConfig(dock=dock, cube_height_m=height)


class DockMission(Mission):
    kind = "dock"
    Config = DockMissionConfig
    # No LOCAL_POSITION_NED without GPS: the tick waits for ATTITUDE alone.
    steering_telemetry = ("ATTITUDE",)
    extra_streams_hz = {mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: _GPS_RATE_HZ}
    perception_packets = ("frame",)
    speed_loop = "open"
    output_modes = ("steer_throttle",)
    needs_vision = True
    needs_estimation = True
    has_own_pose = True

    @classmethod
    def read_config(cls, section: Section, boat_id: int) -> DockMissionConfig:
        return read_dock_config(section)

    @classmethod
    def adjust_vision(cls, vision: Any, mission_cfg: DockMissionConfig, root: Section) -> Any:
        """The vision pipeline's cube pose is the mission's (giving it twice, possibly
        different, is an error)."""
        raw = root.data.get("vision") or {}
        cube_section = raw.get("cube") or {} if isinstance(raw, dict) else {}
        if isinstance(cube_section, dict):
            for key in ("north_m", "east_m", "down_m", "yaw_rad"):
                if key in cube_section:
                    raise root.error_at(f"vision.cube.{key}", "set by mission.cube for a dock mission; "
                                        "remove it here")
        d = mission_cfg.dock.cube
        return replace(vision, cube=replace(vision.cube, enabled=True, north_m=d.north_m, east_m=d.east_m,
                                            down_m=-mission_cfg.cube_height_m, yaw_rad=d.heading_rad))

    def __init__(self, host):
        super().__init__(host)
        boat = host.cfg
        est = boat.estimation
        self.guidance = DockGuidance(self.cfg.dock)
        self.localiser = Localiser(VisionFrontEnd(boat.vision, boat.boat_id), est.ekf, est.ewma,
                                   gps_only_baseline=est.gps_only_baseline)
        self.gps = GpsFixReader()
        self.fix_watch = DockFixWatch(_GPS_LOST_AFTER_S)
        self.estimate: LocalisationEstimate | None = None
        self.status: DockStatus | None = None
        self._tick_frames = 0
        self._tick_fixes: list = []
        self._tick_detect_ms = 0.0

    # ------------------------------------------------------------------ inputs
    def on_message(self, msg: Any, kind: str, boat_ms: int | None) -> None:
        if boat_ms is not None and kind == "ATTITUDE":
            self.localiser.add_attitude(boat_ms, float(msg.roll), float(msg.pitch), float(msg.yaw),
                                        float(msg.yawspeed))
        self._on_gps_message(msg, kind)

    def _on_gps_message(self, msg: Any, kind: str) -> None:
        """GNSS: the local-frame origin from a GLOBAL_POSITION_INT / LOCAL_POSITION_NED
        pair of one instant, then each new GPS_RAW_INT fix once."""
        gps = self.gps
        if kind == "GLOBAL_POSITION_INT":
            gps.global_position(int(msg.time_boot_ms), int(msg.lat), int(msg.lon))
        elif kind == "LOCAL_POSITION_NED":
            gps.local_position(int(msg.time_boot_ms), float(msg.x), float(msg.y))
        elif kind == "GPS_RAW_INT" and self.host.clock.latest_ms is not None:
            fix = gps.raw_fix(int(msg.fix_type), int(msg.lat), int(msg.lon), int(msg.time_usec),
                              int(msg.vel), int(msg.cog), self.host.latest_ap_ms, self.host.clock.offset_ms)
            if fix is not None:
                self.localiser.add_gps(fix.time_s, fix.north_m, fix.east_m,
                                       vel_north_mps=fix.vel_north_mps, vel_east_mps=fix.vel_east_mps)

    def _process_frames(self, frames: list) -> None:
        """Every frame received since the last tick: cube fixes into the EKF."""
        self._tick_frames = len(frames)
        offset_ms = self.host.clock.offset_ms
        results, self._tick_detect_ms = process_frames(
            frames, lambda item: self.localiser.process_input(item, offset_ms), self.host.error)
        self._tick_fixes = [out.cube_fix for out in results if out.cube_fix is not None]

    # ------------------------------------------------------------------ the tick
    def prepare(self, now_s: float, frames: list) -> None:
        self.status = None
        self.estimate = None
        self._process_frames(frames)
        self.estimate = self.localiser.estimate(now_s)

    def steering_state(self) -> AttitudeState | None:
        return self.host.telemetry.attitude_state()

    def step(self, attitude: AttitudeState, now_s: float, dt_s: float) -> Guidance:
        est = self.estimate
        ekf = est.ekf
        current = None if ekf is None or ekf.current_north_mps is None else (
            ekf.current_north_mps, ekf.current_east_mps)
        phase_before = self.guidance.phase
        self.status = status = self.guidance.step(now_s, attitude, est.own_state, est.position_sigma_m,
                                                  current, dt_s)
        last_fix = self.gps.last_fix
        was_coasting = self.fix_watch.coasting
        for event in self.fix_watch.step(now_s, None if last_fix is None else last_fix.time_s, phase_before,
                                         status.phase, est.position_sigma_m):
            self.host.emit(event.event, event.message, **event.fields)
        if self.fix_watch.coasting:
            # Without fixes the velocity is observed by nothing: the EKF predicts
            # with the speed the boat was told to make (stopped in reacquire).
            self.localiser.set_surge_command(now_s, status.speed_cmd_mps if status.active else 0.0)
        elif was_coasting:
            self.localiser.set_surge_command(now_s, None)
        return Guidance(status.active and status.heading_cmd_rad is not None, status.heading_cmd_rad,
                        status.speed_cmd_mps)

    def tick_fields(self, now_s: float, attitude: AttitudeState | None) -> dict[str, Any]:
        loc = self.localiser
        est = self.estimate
        ekf = None if est is None else est.ekf
        offset_s = self.host.clock.offset_ms / 1000.0
        rec: dict[str, Any] = dict(
            mission_type="dock",
            **attitude_log_fields(attitude, now_s),
            perception="connected" if self.host.perception_connected else "down",
            frames=self._tick_frames,
            detect_ms=_r(self._tick_detect_ms, 2),
            cube_fixes=[[_r(f.capture_time_boot_ms / 1000.0 + offset_s, 3), f.method, f.camera, _r(f.range_m, 2)]
                        for f in self._tick_fixes],
            cube_fix_total=loc.counters.pose_fixes + loc.counters.bearing_fixes,
            cube_outcomes=dict(loc.counters.cube_outcomes),
            last_cube_fix_s=loc.counters.last_cube_fix_s,
            gps_fixes=loc.counters.gps_fixes,
        )
        if ekf is not None:
            cov = ekf.position_cov_m2
            rec.update(est_north_m=_r(ekf.north_m), est_east_m=_r(ekf.east_m),
                       est_heading_rad=_r(ekf.heading_rad, 5), est_sigma_m=_r(ekf.position_sigma_m),
                       est_cov_m2=[_r(float(cov[0, 0]), 6), _r(float(cov[0, 1]), 6), _r(float(cov[1, 1]), 6)],
                       est_heading_sigma_rad=_r(ekf.heading_sigma_rad, 5),
                       est_vel_north_mps=_r(ekf.vel_north_mps), est_vel_east_mps=_r(ekf.vel_east_mps),
                       est_current_ne_mps=None if ekf.current_north_mps is None else
                       [_r(ekf.current_north_mps), _r(ekf.current_east_mps)])
        else:
            rec.update(est_north_m=None, est_east_m=None, est_heading_rad=None, est_sigma_m=None)
        ewma = None if est is None else est.ewma
        rec.update(ewma_north_m=None if ewma is None else _r(ewma.north_m),
                   ewma_east_m=None if ewma is None else _r(ewma.east_m),
                   ewma_samples=0 if ewma is None else ewma.samples)
        gps_only = None if est is None else est.gps_only
        rec.update(gps_only_north_m=None if gps_only is None else _r(gps_only.north_m),
                   gps_only_east_m=None if gps_only is None else _r(gps_only.east_m),
                   gps_only_sigma_m=None if gps_only is None else _r(gps_only.position_sigma_m))
        last = self.gps.last_fix
        rec.update(gps_north_m=None if last is None else _r(last.north_m),
                   gps_east_m=None if last is None else _r(last.east_m),
                   gps_time_s=None if last is None else _r(last.time_s, 3))
        status = self.status
        if status is not None:
            rec.update(phase=status.phase, mission_complete=status.complete,
                       dist_to_standoff_m=_r(status.distance_m), hold_time_s=_r(status.hold_time_s, 2),
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0,
                       vel_cmd_ne_mps=None if status.velocity_cmd_ne_mps is None else
                       [_r(v) for v in status.velocity_cmd_ne_mps],
                       hold_integral_ne_mps=[_r(v) for v in status.integral_ne_mps])
        else:
            rec.update(phase="waiting", mission_complete=self.guidance.complete, dist_to_standoff_m=None,
                       hold_time_s=None, heading_cmd_rad=None, speed_cmd_mps=None, vel_cmd_ne_mps=None,
                       hold_integral_ne_mps=None)
        return rec

    def after_tick(self, now_s: float) -> None:
        if self.status is not None and self.status.complete:
            self.announce_complete(f"dock mission complete at t={now_s:.1f} s: held the stand-off "
                                   f"point for {self.cfg.dock.hold_s:g} s; still holding", at_end="hold")

    def own_pose_estimate(self, now_s: float) -> PoseEstimate | None:
        """The EKF's position at the tick (None before its first fix)."""
        ekf = None if self.estimate is None else self.estimate.ekf
        if ekf is None:
            return None
        cov = ekf.position_cov_m2
        own_filter = self.localiser.ekf
        resets = own_filter.gap_resets + sum(kind.resets for kind in own_filter.stats.values())
        return PoseEstimate(ekf.time_s, ekf.north_m, ekf.east_m,
                            (float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1])), resets)

    # ------------------------------------------------------------------ lifecycle
    def start_fields(self) -> dict[str, Any]:
        d = self.cfg.dock
        boat = self.host.cfg
        return dict(waypoints_ned_m=None, speed_mps=None, standoff_cube_m=list(d.standoff_cube_m),
                    standoff_ned_m=[round(v, 4) for v in d.standoff_ned],
                    cube={"north_m": d.cube.north_m, "east_m": d.cube.east_m,
                          "heading_rad": round(d.cube.heading_rad, 6)},
                    hold_s=d.hold_s, perception_url=boat.perception.url, detector=boat.vision.detector.kind)

    def describe(self) -> str:
        d = self.cfg.dock
        return (f"dock at {d.standoff_cube_m[0]:g}, {d.standoff_cube_m[1]:g} m in the cube's frame "
                f"(NED {d.standoff_ned[0]:.1f}, {d.standoff_ned[1]:.1f}), {seen_through(self.host.cfg)}")

    def stats(self) -> dict[str, Any]:
        out = self.localiser.front_end.counters.summary()
        out.update(ekf_stats={k: {"accepted": v.accepted, "rejected": v.rejected, "resets": v.resets,
                                  "too_old": v.too_old}
                              for k, v in self.localiser.ekf.stats.items()})
        return out

    def reset(self) -> None:
        self.localiser.reset()
        self.gps.reset()
        self.fix_watch = DockFixWatch(_GPS_LOST_AFTER_S)

    def close(self) -> None:
        self.localiser.front_end.close()
