"""The formation mission: hold a place in a formation from the neighbours this
boat sees, in its own body frame, with no GPS, no common heading and no
messages (onboard/mission/formation_guidance.py, docs/formation.md).

Neighbours come over the perception stream: `observations` packets (records
made by the simulator's sensor model, or by a camera service) or `frame`
packets run through this boat's own camera pipeline at the tick. Each tick the
freshest record per neighbour, rotated by the boat's own turn since its capture,
goes to the law with the autopilot's attitude; the law's heading change and
speed go to the heading loop and the open-loop throttle."""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

from onboard.boat_log import log_value as _r
from onboard.config_reader import Section, read_dataclass
from onboard.control.own_state import AttitudeState
from onboard.formation.params import ControlParams, params_for_shape
from onboard.formation.gain_design import GainDesign, GainDesignError
from onboard.formation.gains_file import load_gains
from onboard.formation.shapes import ShapeError
from onboard.mission.base import Guidance, Mission, MissionCommandError, attitude_log_fields
from onboard.formation.disabled import DisabledConfig
from onboard.mission.formation_guidance import FormationGuidance, FormationStatus
from onboard.mission.formation_spares import SpareSwitch
from onboard.mission.sight import BlindConfig, SightWatch
from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.config import seen_through
from onboard.perception.frame_queue import process_frames
from onboard.perception.hazard import HazardTable
from onboard.perception.neighbours import NeighbourTable

# Attitude history kept for the camera frames and the rotation compensation of
# neighbour records: well past any perception.max_age_s that makes sense (records
# older than that are dropped) and any frame latency.
_ATTITUDE_HISTORY_MIN_MS = 3000


@dataclass(frozen=True)
class FormationConfig:
    """`mission.formation:`, checked against its gains file when read: the design is
    loaded once, here, and the mission uses it as it is."""
    gains_file: str                   # `scarab formation design` output; relative to the working dir
    control_overrides: tuple[tuple[str, float], ...]   # ControlParams fields (onboard/formation)
    shape_name: str                   # from the gains file, for the log and status lines
    neighbour_ids: tuple[int, ...]    # the boats this one senses in the design
    design: GainDesign = field(repr=False, compare=False, default=None)
    blind: BlindConfig = BlindConfig()   # what it does when it sees nobody (onboard/mission/sight.py)
    spares: DisabledConfig = DisabledConfig()   # telling disabled bays (a shape with spares only)


_WAYPOINT_KEYS = ("waypoints_ned_m", "speed_mps", "start_from_current_position", "guidance",
                  "at_end", "hold_speed_mps")


def read_formation_config(s: Section, boat_id: int) -> FormationConfig:
    """The gains file must load, hold this boat with at least one neighbour, and the
    control overrides must make valid ControlParams for its shape: a bad formation
    setup stops the process before it starts."""
    s.forbid(_WAYPOINT_KEYS, "only for mission.type waypoints (a formation mission has no "
             "waypoints: it steers from the neighbours it sees)")
    f = s.section("formation")
    gains_file = f.text("gains_file")
    try:
        design = load_gains(gains_file)
    except GainDesignError as exc:
        raise f.error("gains_file", str(exc)) from None
    shape = design.shape
    if boat_id not in shape.ids:
        raise f.error("gains_file", f"{gains_file} (shape {shape.name!r}) has no boat {boat_id} "
                      f"(its boats: {', '.join(map(str, shape.ids))}); design gains for a shape "
                      "that includes this boat")
    try:
        row = design.row(boat_id)
    except ShapeError as exc:
        raise f.error("gains_file", str(exc)) from None
    if not row:
        raise f.error("gains_file", f"{gains_file}: boat {boat_id} senses no neighbour in shape "
                      f"{shape.name!r}; it could never move")
    c = f.section("control")
    known = [fl.name for fl in fields(ControlParams)]
    overrides: dict[str, float] = {}
    for key in list(c.data):
        if key not in known:
            hint = difflib.get_close_matches(str(key), known, n=1)
            raise c.error(str(key), "unknown key (" + (f"did you mean '{hint[0]}'?" if hint else
                                                       f"known keys: {', '.join(known)}") + ")")
        overrides[key] = c.number(key)
    c.finish()
    try:
        params_for_shape(shape, **overrides)
    except ValueError as exc:
        raise f.error("control", str(exc)) from None
    blind = read_dataclass(f.section("blind"), BlindConfig)
    spares = read_dataclass(f.section("spares"), DisabledConfig)
    f.finish()
    s.finish()
    return FormationConfig(gains_file=gains_file, control_overrides=tuple(sorted(overrides.items())),
                           shape_name=shape.name, neighbour_ids=tuple(sorted(row)), design=design,
                           blind=blind, spares=spares)


class FormationMission(Mission):
    kind = "formation"
    Config = FormationConfig
    # LOCAL_POSITION_NED never comes without GPS: the tick waits for ATTITUDE alone.
    steering_telemetry = ("ATTITUDE",)
    perception_packets = ("observations", "frame")
    speed_loop = "open"
    output_modes = ("steer_throttle",)

    @classmethod
    def read_config(cls, section: Section, boat_id: int) -> FormationConfig:
        return read_formation_config(section, boat_id)

    def __init__(self, host):
        super().__init__(host)
        boat = host.cfg
        self.design = self.cfg.design
        self.guidance = self._guidance(self.design)
        self.neighbours = NeighbourTable(own_id=boat.boat_id)
        self.hazard_table = HazardTable()
        self.hazards: tuple = ()        # this tick's obstacles' edge points
        self.sight = SightWatch(self.cfg.blind)
        self.spares: SpareSwitch | None = None
        if self.design.shape.spares and self.cfg.spares.enabled:
            self.spares = SpareSwitch(self.design, boat.boat_id, self.cfg.spares, self.guidance.params,
                                      host.emit, lambda: getattr(host, "comms", None))
        keep_ms = max(_ATTITUDE_HISTORY_MIN_MS, int(round(4000 * boat.perception.max_age_s)))
        self.attitudes = AttitudeHistory(keep_ms)     # for the table and the camera pipeline
        self.front_end = None           # made at the first camera frame
        self.seen: dict = {}            # this tick's fresh neighbours
        self.status: FormationStatus | None = None
        self._tick_frames = 0
        self._tick_detect_ms = 0.0

    def _guidance(self, design: GainDesign) -> FormationGuidance:
        boat = self.host.cfg
        return FormationGuidance(design, boat.boat_id, dict(self.cfg.control_overrides),
                                 reverse_thrust=boat.control.speed.reverse_thrust)

    # ------------------------------------------------------------------ inputs
    def on_message(self, msg: Any, kind: str, boat_ms: int | None) -> None:
        if boat_ms is not None and kind == "ATTITUDE":
            self.attitudes.add(boat_ms, float(msg.roll), float(msg.pitch), float(msg.yaw))

    def on_neighbour_records(self, records: list) -> None:
        self.neighbours.update(records)

    def on_hazard_records(self, hazards: list) -> None:
        self.hazard_table.update(hazards)

    def _process_frames(self, frames: list) -> None:
        """Every frame received since the last tick through the camera pipeline: its
        neighbour records (on the boat clock) into the table, as they are."""
        self._tick_frames = len(frames)
        self._tick_detect_ms = 0.0
        if not frames:
            return
        if self.front_end is None:
            from onboard.localisation import VisionFrontEnd
            from onboard.perception.vision import VisionConfig
            self.front_end = VisionFrontEnd(self.host.cfg.vision or VisionConfig(), self.host.cfg.boat_id,
                                            attitudes=self.attitudes)
        offset_ms = self.host.clock.offset_ms
        results, self._tick_detect_ms = process_frames(
            frames, lambda item: self.front_end.process_input(item, offset_ms), self.host.error)
        for out in results:
            self.neighbours.update(out.neighbours)

    # ------------------------------------------------------------------ the tick
    def prepare(self, now_s: float, frames: list) -> None:
        self.status = None
        self.seen = {}
        self._process_frames(frames)
        attitude = self.steering_state()
        self.seen = self.neighbours.fresh(now_s, self.host.cfg.perception.max_age_s,
                                          None if attitude is None else attitude.heading_rad, self.attitudes)
        if self.hazard_table.ever_seen:
            self.hazards = self.hazard_table.fresh(now_s, self.host.cfg.perception.max_age_s,
                                                   None if attitude is None else attitude.heading_rad,
                                                   self.attitudes)

    def steering_state(self) -> AttitudeState | None:
        return self.host.telemetry.attitude_state()

    def step(self, attitude: AttitudeState, now_s: float, dt_s: float) -> Guidance:
        hazards = self.hazards
        if self.spares is not None:
            design = self.spares.update(now_s, self.seen, attitude.heading_rad,
                                        self.guidance.speed_through_water_mps,
                                        self.guidance.controller.scale(now_s))
            if design is not None:
                self.guidance.use_design(design)
            hazards = hazards + self.spares.hull_edges(self.seen, self.guidance.params.hazard_clearance_m)
        self.status = status = self.guidance.step(attitude, self.seen, now_s, hazards)
        heading, speed = status.heading_cmd_rad, status.speed_cmd_mps
        if self.cfg.blind.enabled:
            ranges = [math.hypot(r.x_fwd_m, r.y_stbd_m) for r in self.seen.values()]
            for event, message, fields_ in self.sight.update(now_s, ranges):
                self.host.emit(event, message, **fields_)
            if self.sight.phase != "seeing":
                factor = self.sight.speed_factor(now_s)
                heading, speed = attitude.heading_rad, speed * factor
                return Guidance(status.active, heading, speed)
        return Guidance(status.active and heading is not None, heading, speed)

    def tick_fields(self, now_s: float, attitude: AttitudeState | None) -> dict[str, Any]:
        seen = self.seen
        newest = self.neighbours.newest_capture_ms()
        rec: dict[str, Any] = dict(
            mission_type="formation",
            **attitude_log_fields(attitude, now_s),
            perception="connected" if self.host.perception_connected else "down",
            obs_age_s=None if newest is None else _r(now_s - newest / 1000.0, 3),
            neighbours=sorted(seen),
            neighbour_body_m=[[_r(seen[j].x_fwd_m, 3), _r(seen[j].y_stbd_m, 3)] for j in sorted(seen)],
        )
        if self.front_end is not None:
            rec.update(frames=self._tick_frames, detect_ms=_r(self._tick_detect_ms, 2))
        if self.spares is not None:
            rec.update(bays_out=sorted(self.spares.out))
        if self.hazard_table.ever_seen:
            rec.update(hazard_body_m=[[h.obstacle_id, _r(h.x_fwd_m, 3), _r(h.y_stbd_m, 3)]
                                      for h in self.hazards])
        status = self.status
        if status is not None:
            rec.update(phase="formation", formation_mode=status.mode,
                       heading_rel_rad=_r(status.heading_rel_rad, 5),
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0,
                       vel_body_cmd_mps=[_r(v) for v in status.velocity_body_mps])
        else:
            rec.update(phase="waiting", formation_mode=None, heading_rel_rad=None, heading_cmd_rad=None,
                       speed_cmd_mps=None, vel_body_cmd_mps=None)
        return rec

    # ------------------------------------------------------------------ lifecycle
    def start_fields(self) -> dict[str, Any]:
        m, p = self.cfg, self.host.cfg.perception
        return dict(waypoints_ned_m=None, speed_mps=None, shape=m.shape_name, gains_file=m.gains_file,
                    neighbour_ids=list(m.neighbour_ids), control_overrides=dict(m.control_overrides),
                    perception_url=p.url, max_age_s=p.max_age_s)

    def describe(self) -> str:
        m = self.cfg
        return (f"formation {m.shape_name} (senses {', '.join(map(str, m.neighbour_ids))}), "
                f"{seen_through(self.host.cfg)}")

    def stats(self) -> dict[str, Any]:
        return {} if self.front_end is None else self.front_end.counters.summary()

    def reset(self) -> None:
        self.neighbours.clear()
        self.hazard_table.clear()
        self.attitudes.clear()

    def close(self) -> None:
        if self.front_end is not None:
            self.front_end.close()

    # ------------------------------------------------------------------ swarm commands
    def formation_shape(self):
        return self.design.shape

    def change_shape(self, shape: str, gains_file: str) -> str:
        """Swap to another gains file beside the configured one (a command off the
        radio names a file, never a path elsewhere), checked as at start: it must
        hold `shape`, this boat and a neighbour of it, and suit the control overrides."""
        if Path(gains_file).name != gains_file or gains_file in (".", ".."):
            raise MissionCommandError(f"gains_file must be a file name beside {self.cfg.gains_file}, "
                                      f"got {gains_file!r}")
        path = Path(self.cfg.gains_file).parent / gains_file
        boat_id = self.host.cfg.boat_id
        try:
            design = load_gains(path)
            if design.shape.name != shape:
                raise MissionCommandError(f"{gains_file} holds shape {design.shape.name!r}, not {shape!r}")
            if not design.row(boat_id):
                raise MissionCommandError(f"boat {boat_id} senses no neighbour in shape {shape!r}")
            guidance = self._guidance(design)
        except (GainDesignError, ShapeError, ValueError) as exc:
            raise MissionCommandError(f"{gains_file}: {exc}") from None
        self.design, self.guidance = design, guidance
        self.host.emit("shape_changed", f"formation now {shape} ({path})", shape=shape, gains_file=str(path))
        return f"formation now {shape} from {path}"
