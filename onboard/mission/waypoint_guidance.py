"""Waypoint guidance: follow the polyline through the configured waypoints with
ILOS guidance, then hold at (or stop near) the last one. Pure; the mission
plug-in around it is onboard/mission/waypoints.py.

Like ArduPilot's AUTO, the first leg starts where the boat is when the mission
starts (unless `start_from_current_position: false`), so a boat put in the
water anywhere first drives onto the line. A boat that starts alongside one of
the legs (between its ends, within `resume_cross_track_m` of it) is taken to be
on its way already, a process restarted mid-mission say, and follows that leg on
from where it stands instead of going back to the first waypoint. A leg is done when the boat is
inside the acceptance radius of its end point or has passed the line through
that point square to the leg (so an overshoot wide of the radius does not make
it circle back).
"""
from __future__ import annotations

from dataclasses import dataclass

from onboard.control.own_state import OwnState
from onboard.mission.geometry import bearing_rad, distance_m, path_frame_errors
from onboard.config_reader import FieldError, setting
from onboard.estimation.dead_reckoning import CoastConfig
from onboard.mission.los import GuidanceConfig, IntegralLos

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class WaypointStatus:
    """What the mission wants this tick, and where the boat is on it.
    `active` False means: send the neutral command (stopped or inside the hold radius)."""
    phase: str                    # "follow" | "hold" | "stopped"
    active: bool
    heading_cmd_rad: float
    speed_cmd_mps: float
    leg_index: int                # 0-based index of the current leg
    leg_count: int
    along_track_m: float          # along the current leg, from its start
    cross_track_m: float          # + = starboard of the current leg's direction
    distance_to_waypoint_m: float  # to the end of the current leg
    los_correction_m: float       # sigma*y_int of ILOS
    complete: bool


def build_legs(start: Point | None, waypoints: tuple[Point, ...], acceptance_radius_m: float) -> list[tuple[Point, Point]]:
    """Legs of the polyline [start] + waypoints; zero-length legs are skipped and a
    start already inside the first waypoint's radius does not make a leg."""
    points: list[Point] = list(waypoints)
    if start is not None and distance_m(start, waypoints[0]) > acceptance_radius_m:
        points.insert(0, start)
    legs = []
    for a, b in zip(points, points[1:]):
        if distance_m(a, b) > 1e-6:
            legs.append((a, b))
    return legs


def resume_leg(position: Point, waypoints: tuple[Point, ...], within_m: float) -> int | None:
    """Index k of the waypoint a leg (waypoints[k] -> waypoints[k+1]) starts at that
    `position` stands alongside: between its ends and within `within_m` of its line;
    the nearest such leg (the earliest of equals), or None."""
    best: tuple[float, int] | None = None
    for k, (a, b) in enumerate(zip(waypoints, waypoints[1:])):
        length = distance_m(a, b)
        if length <= 1e-6:
            continue
        along, cross = path_frame_errors(a, bearing_rad(a, b), position)
        if 0.0 < along < length and abs(cross) <= within_m and (best is None or abs(cross) < best[0]):
            best = (abs(cross), k)
    return None if best is None else best[1]


@dataclass(frozen=True, slots=True)
class WaypointsConfig:
    """`mission:` of a waypoint mission (docs/boat-process.md has every key)."""
    waypoints_ned_m: tuple[tuple[float, float], ...] = setting(min_items=1, what="north_m, east_m")
    speed_mps: float = setting(1.5, gt=0, le=20)       # over ground along the path
    start_from_current_position: bool = setting(True)  # first leg from where the boat is to waypoint 0
    guidance: GuidanceConfig = GuidanceConfig()
    at_end: str = setting("hold", choices=("hold", "stop"))
    hold_speed_mps: float = setting(0.5, gt=0)          # to come back inside the radius when holding
    resume_cross_track_m: float = setting(10.0, ge=0)   # alongside a leg this close: resume it (0: never)
    coast: CoastConfig = CoastConfig()                 # through a lost fix (onboard/estimation/dead_reckoning.py)

    def __post_init__(self):
        if len(self.waypoints_ned_m) < 2 and not self.start_from_current_position:
            raise FieldError("waypoints_ned_m", "expected at least 2 waypoints when "
                             "start_from_current_position is false (one waypoint is no line)")


class WaypointGuidance:
    def __init__(self, cfg: WaypointsConfig):
        self.cfg = cfg
        self.los = IntegralLos(cfg.guidance)
        self.legs: list[tuple[Point, Point]] = []
        self.leg_index = 0
        self.started = False
        self.complete = False
        self._holding_in_radius = True
        self.resumed_leg: int | None = None   # the configured leg it joined where it stood

    @property
    def final_waypoint(self) -> Point:
        return self.cfg.waypoints_ned_m[-1]

    def start(self, position_ne: Point) -> None:
        waypoints = self.cfg.waypoints_ned_m
        radius = self.cfg.guidance.acceptance_radius_m
        self.resumed_leg = (resume_leg(position_ne, waypoints, self.cfg.resume_cross_track_m)
                            if self.cfg.resume_cross_track_m > 0 else None)
        if self.resumed_leg == 0 and distance_m(position_ne, waypoints[0]) <= radius:
            self.resumed_leg = None    # at the first waypoint: a fresh start takes the same path
        if self.resumed_leg is not None:
            self.legs = build_legs(None, waypoints[self.resumed_leg:], radius)
        else:
            start = position_ne if self.cfg.start_from_current_position else None
            self.legs = build_legs(start, waypoints, radius)
        self.leg_index = 0
        self.los.reset()
        self.started = True
        self.complete = not self.legs

    def _leg_geometry(self, position: Point) -> tuple[float, float, float, float]:
        a, b = self.legs[self.leg_index]
        angle = bearing_rad(a, b)
        along, cross = path_frame_errors(a, angle, position)
        return angle, along, cross, distance_m(a, b)

    def step(self, state: OwnState, dt_s: float) -> WaypointStatus:
        position = (state.north_m, state.east_m)
        if not self.started:
            self.start(position)
        radius = self.cfg.guidance.acceptance_radius_m
        while not self.complete:
            angle, along, cross, length = self._leg_geometry(position)
            if distance_m(position, self.legs[self.leg_index][1]) <= radius or along >= length:
                self.leg_index += 1
                # The crab angle learnt on one leg is relative to that leg's direction.
                self.los.reset()
                if self.leg_index >= len(self.legs):
                    self.leg_index = len(self.legs) - 1
                    self.complete = True
                    self._holding_in_radius = distance_m(position, self.final_waypoint) <= radius
                continue
            heading_cmd = self.los.step(cross, angle, dt_s)
            return WaypointStatus("follow", True, heading_cmd, self.cfg.speed_mps, self.leg_index,
                                 len(self.legs), along, cross,
                                 distance_m(position, self.legs[self.leg_index][1]),
                                 self.los.correction_m, False)
        return self._end_status(position)

    def _end_status(self, position: Point) -> WaypointStatus:
        target = self.final_waypoint
        dist = distance_m(position, target)
        if self.legs:
            _, along, cross, _ = self._leg_geometry(position)
        else:
            along, cross = 0.0, 0.0
        leg_count = len(self.legs)
        if self.cfg.at_end == "stop":
            return WaypointStatus("stopped", False, 0.0, 0.0, self.leg_index, leg_count, along, cross,
                                 dist, 0.0, True)
        # Hold: drift out past the radius -> drive back slowly; stop again well inside it
        # (half the radius) so the boat does not chatter on the edge.
        radius = self.cfg.guidance.acceptance_radius_m
        if self._holding_in_radius and dist > radius:
            self._holding_in_radius = False
        elif not self._holding_in_radius and dist <= 0.5 * radius:
            self._holding_in_radius = True
        if self._holding_in_radius:
            return WaypointStatus("hold", False, 0.0, 0.0, self.leg_index, leg_count, along, cross,
                                 dist, 0.0, True)
        heading = bearing_rad(position, target)
        speed = min(self.cfg.hold_speed_mps, self.cfg.speed_mps)
        return WaypointStatus("hold", True, heading, speed, self.leg_index, leg_count, along, cross,
                             dist, 0.0, True)
