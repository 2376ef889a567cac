"""Dock guidance: find the docking cube, go to a stand-off point given in the
cube's frame, and hold it against the current. Pure: no I/O; the dock mission
plug-in (onboard/mission/dock.py) feeds it the autopilot attitude and the
localiser's estimate (onboard/localisation.py) every control tick.

Phases (docs/docking.md):

- `search`: the boat does not know where it is (no cube fix yet, GPS off). It
  turns in place, slowly, so the cameras sweep the horizon: the heading command
  is a ramp at `search.yaw_rate_radps` from the heading it started at, tracked by
  the heading loop (a ramp through a loop with an integrator in it comes out at
  exactly the commanded rate), with zero speed.
- `approach`: localised (EKF position 1-sigma at most `localised_sigma_m`): go to
  the stand-off point. Line-of-sight guidance to the point: the wanted velocity
  over ground points at it, at `approach.speed_mps`, slowing in proportion to
  the distance inside `approach.slow_radius_m` (speed = approach speed * d /
  slow radius). The wanted velocity through the water is that minus the
  estimated current (the EKF's current states), and the bow is pointed along it,
  so the boat crabs across a current instead of being set down-stream.
- `hold`: within `hold.enter_radius_m`: station keeping, a position PI. The wanted
  velocity over ground is kp * e + ki * integral(e) (e = stand-off point minus
  position, world NED), capped at `hold.max_speed_mps`; through the water it is
  that minus the current estimate. The boat points along it - with a current,
  that is into the current, as a weathervaning boat on a mooring - and drives at
  its component along the bow (never astern: a skid-steered bay backs badly; the
  current does the braking). When the wanted water velocity is tiny (slack
  water, on the point) the heading is kept, so the boat does not spin on the
  spot. The integral learns what the current estimate and the open-loop throttle
  map get wrong. Leaves for `approach` beyond `hold.exit_radius_m`.
- `reacquire`: the estimate went stale (1-sigma above `lost_sigma_m`, e.g. the
  cube out of every camera's view for long): stop and point the bow at where the
  cube should be until a fix brings the sigma back under `localised_sigma_m`.

`complete` once the boat has been in `hold` for `hold_s` without a break; it
keeps holding after that.

Frames: positions local NED (the autopilot's local frame, where the cube's pose
is given), headings from north clockwise in (-pi, pi]. The heading command goes
out in the autopilot's own heading frame: the autopilot heading plus the turn
the mission wants from the estimated heading, so a compass offset the EKF has
corrected (cube pose headings) does not leak into the heading loop.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from onboard.control.own_state import AttitudeState, OwnState
from onboard.angles import wrap_pi

PHASES = ("search", "approach", "hold", "reacquire")


@dataclass(frozen=True, slots=True)
class CubePose:
    """The docking cube's known pose: its centre in local NED and the direction
    tag 0's face looks (the cube frame's x axis), from north clockwise."""
    north_m: float
    east_m: float
    heading_rad: float


@dataclass(frozen=True, slots=True)
class SearchConfig:
    yaw_rate_radps: float = 0.25        # sweep rate; sign: + turns to starboard
    # ~14 deg/s: a 60 deg camera keeps the cube in view for 4 s (40 frames at 10 Hz);
    # the blur at 0.25 rad/s over a 4 ms exposure is 1.1 px at fx 1108 px.


@dataclass(frozen=True, slots=True)
class ApproachConfig:
    speed_mps: float = 1.0              # over ground, far from the point
    # inside it, speed = speed_mps * distance / slow_radius_m; speed_mps / slow_radius_m
    # = hold.kp_per_s, so the hand-over to the hold controller is seamless
    slow_radius_m: float = 2.5


@dataclass(frozen=True, slots=True)
class HoldConfig:
    enter_radius_m: float = 2.5         # approach -> hold
    exit_radius_m: float = 6.0          # hold -> approach (the integral is dropped)
    # A PI on position with the boat as an integrator (wanted ground velocity ->
    # position): s^2 + kp s + ki, critically damped at ki = kp^2 / 4, time constant
    # 2 / kp = 5 s, slow against the surge lag of the bay (~3 s) and the heading loop.
    kp_per_s: float = 0.4               # wanted ground speed per m of position error
    ki_per_s2: float = 0.04             # its integral
    integral_limit_mps: float = 1.0     # cap of the integral term's speed
    max_speed_mps: float = 0.6          # cap of the wanted ground speed
    integral_radius_m: float = 1.5      # integrate only this close to the point
    min_water_speed_mps: float = 0.04   # below this wanted water speed, keep the heading
    max_deviation_rad: float = 1.05     # 60 deg: furthest the bow turns from the current-stemming heading


@dataclass(frozen=True, slots=True)
class DockConfig:
    standoff_cube_m: tuple[float, float]   # (x out of tag 0's face, y to its right), cube frame
    cube: CubePose
    hold_s: float = 60.0
    localised_sigma_m: float = 1.0      # EKF position 1-sigma to count as localised
    lost_sigma_m: float = 2.0           # ... and to count as lost again (hysteresis)
    # Subtract the EKF's current estimate from the wanted velocity. Off by default:
    # without a speed-through-water sensor the split of the measured ground
    # velocity into water velocity and current is observable only while the boat
    # turns, and the hold integral learns the current (and the throttle map's
    # error) anyway.
    use_current_estimate: bool = False
    # Heading commands are slewed at this rate (approach and hold; the search has its own).
    max_turn_rate_radps: float = 0.4
    search: SearchConfig = SearchConfig()
    approach: ApproachConfig = ApproachConfig()
    hold: HoldConfig = HoldConfig()

    def __post_init__(self):
        s, a, h = self.search, self.approach, self.hold
        checks = (
            ("hold_s", self.hold_s, self.hold_s >= 0, ">= 0"),
            ("localised_sigma_m", self.localised_sigma_m, self.localised_sigma_m > 0, "> 0"),
            ("lost_sigma_m", self.lost_sigma_m, self.lost_sigma_m >= self.localised_sigma_m,
             ">= localised_sigma_m"),
            ("max_turn_rate_radps", self.max_turn_rate_radps, self.max_turn_rate_radps > 0, "> 0"),
            ("search.yaw_rate_radps", s.yaw_rate_radps, s.yaw_rate_radps != 0, "non-zero"),
            ("approach.speed_mps", a.speed_mps, a.speed_mps > 0, "> 0"),
            ("approach.slow_radius_m", a.slow_radius_m, a.slow_radius_m > 0, "> 0"),
            ("hold.enter_radius_m", h.enter_radius_m, h.enter_radius_m > 0, "> 0"),
            ("hold.exit_radius_m", h.exit_radius_m, h.exit_radius_m > h.enter_radius_m, "> hold.enter_radius_m"),
            ("hold.kp_per_s", h.kp_per_s, h.kp_per_s > 0, "> 0"),
            ("hold.ki_per_s2", h.ki_per_s2, h.ki_per_s2 >= 0, ">= 0"),
            ("hold.integral_limit_mps", h.integral_limit_mps, h.integral_limit_mps >= 0, ">= 0"),
            ("hold.max_speed_mps", h.max_speed_mps, h.max_speed_mps > 0, "> 0"),
            ("hold.integral_radius_m", h.integral_radius_m, h.integral_radius_m >= 0, ">= 0"),
            ("hold.min_water_speed_mps", h.min_water_speed_mps, h.min_water_speed_mps >= 0, ">= 0"),
            ("hold.max_deviation_rad", h.max_deviation_rad, 0 <= h.max_deviation_rad <= 0.5 * math.pi,
             "in [0, pi/2]"))
        for name, value, ok, expected in checks:
            if (isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value)
                    or not ok):
                raise ValueError(f"{name}: expected a number {expected}, got {value!r}")
        if not isinstance(self.use_current_estimate, bool):
            raise ValueError(f"use_current_estimate: expected true or false, got {self.use_current_estimate!r}")

    @property
    def standoff_ned(self) -> tuple[float, float]:
        return standoff_point_ned(self.cube, self.standoff_cube_m)


def standoff_point_ned(cube: CubePose, standoff_cube_m: tuple[float, float]) -> tuple[float, float]:
    """A point in the cube's frame (x along tag 0's face normal, y to its right,
    horizontal) -> local NED: p = p_cube + R(cube heading) (x, y)."""
    x, y = standoff_cube_m
    c, s = math.cos(cube.heading_rad), math.sin(cube.heading_rad)
    return cube.north_m + c * x - s * y, cube.east_m + s * x + c * y


@dataclass(frozen=True, slots=True)
class DockStatus:
    """What the mission wants this tick. `active` False: send the neutral command."""
    phase: str
    active: bool
    heading_cmd_rad: float | None       # autopilot heading frame, (-pi, pi]
    speed_cmd_mps: float                # through the water along the bow, >= 0 (open-loop throttle)
    complete: bool
    distance_m: float | None            # estimated distance to the stand-off point
    hold_time_s: float                  # time in hold without a break
    velocity_cmd_ne_mps: tuple[float, float] | None   # wanted velocity over ground (approach, hold)
    water_velocity_ne_mps: tuple[float, float] | None  # ... through the water
    integral_ne_mps: tuple[float, float]               # hold integral term


class DockGuidance:
    def __init__(self, cfg: DockConfig):
        self.cfg = cfg
        self.target_ne = cfg.standoff_ned
        self.phase = "search"
        self.complete = False
        self._search_heading: float | None = None     # ramp target, estimated-heading frame
        self._hold_since_s: float | None = None
        self._integral = [0.0, 0.0]
        self._cmd_heading: float | None = None        # slewed heading command, estimate frame
        self._last_now: float | None = None

    def _reset_integral(self) -> None:
        self._integral = [0.0, 0.0]

    def step(self, now_s: float, attitude: AttitudeState, state: OwnState | None,
             position_sigma_m: float | None, current_ne_mps: tuple[float, float] | None,
             dt_s: float) -> DockStatus:
        """One tick. `state` is the localiser's own state (None: not localised yet),
        `position_sigma_m` its worst-axis 1-sigma, `current_ne_mps` its current
        estimate (None: not estimated)."""
        cfg = self.cfg
        self._last_now = now_s
        if state is None or position_sigma_m is None:
            if self.phase != "search":
                self._search_heading = None
            self.phase = "search"
        elif position_sigma_m <= cfg.localised_sigma_m:
            if self.phase in ("search", "reacquire"):
                self.phase = "approach"
        elif self.phase == "search" or position_sigma_m > cfg.lost_sigma_m:
            # a first, still rough fix stops the sweep (the cube is in view now), as
            # does an estimate gone stale: look where the cube should be
            self.phase = "reacquire"
        if self.phase != "hold":
            self._hold_since_s = None
        if self.phase in ("search", "reacquire"):
            self._cmd_heading = None          # approach starts its slew from the heading then
        if self.phase == "search":
            return self._search(attitude, dt_s)
        if self.phase == "reacquire":
            return self._reacquire(attitude, state)
        return self._drive(now_s, attitude, state, current_ne_mps, dt_s)

    def _status(self, phase, heading_cmd, speed, distance, v_ne=None, w_ne=None, active=True) -> DockStatus:
        hold_time = 0.0
        if self._hold_since_s is not None and self._last_now is not None:
            hold_time = self._last_now - self._hold_since_s
        return DockStatus(phase, active, None if heading_cmd is None else wrap_pi(heading_cmd), speed,
                          self.complete, distance, hold_time, v_ne, w_ne,
                          (self._integral[0], self._integral[1]))

    def _search(self, attitude: AttitudeState, dt_s: float) -> DockStatus:
        if self._search_heading is None:
            self._search_heading = attitude.heading_rad
        self._search_heading = wrap_pi(self._search_heading + self.cfg.search.yaw_rate_radps * dt_s)
        return self._status("search", self._search_heading, 0.0, None)

    def _reacquire(self, attitude: AttitudeState, state: OwnState) -> DockStatus:
        cube = self.cfg.cube
        bearing = math.atan2(cube.east_m - state.east_m, cube.north_m - state.north_m)
        heading_cmd = attitude.heading_rad + wrap_pi(bearing - state.heading_rad)
        distance = math.hypot(self.target_ne[0] - state.north_m, self.target_ne[1] - state.east_m)
        return self._status("reacquire", heading_cmd, 0.0, distance)

    def _drive(self, now_s: float, attitude: AttitudeState, state: OwnState,
               current_ne_mps: tuple[float, float] | None, dt_s: float) -> DockStatus:
        cfg, h = self.cfg, self.cfg.hold
        en = self.target_ne[0] - state.north_m
        ee = self.target_ne[1] - state.east_m
        distance = math.hypot(en, ee)
        if self.phase == "approach" and distance <= h.enter_radius_m:
            self.phase = "hold"
            self._reset_integral()
        elif self.phase == "hold" and distance > h.exit_radius_m:
            self.phase = "approach"
            self._reset_integral()
        cn, ce = (current_ne_mps if current_ne_mps is not None and cfg.use_current_estimate
                  else (0.0, 0.0))
        reference = None          # the direction that stems the current, when known
        if self.phase == "hold":
            if self._hold_since_s is None:
                self._hold_since_s = now_s
            vn, ve = self._hold_velocity(en, ee, distance, dt_s)
            sn, se = self._integral[0] - cn, self._integral[1] - ce
            if math.hypot(sn, se) >= h.min_water_speed_mps:
                reference = math.atan2(se, sn)
            if now_s - self._hold_since_s >= cfg.hold_s:
                self.complete = True
        else:
            a = cfg.approach
            speed = a.speed_mps * min(1.0, distance / a.slow_radius_m)
            vn, ve = (speed * en / distance, speed * ee / distance) if distance > 1e-9 else (0.0, 0.0)
        wn, we = vn - cn, ve - ce
        water_speed = math.hypot(wn, we)
        drive = True
        if water_speed < h.min_water_speed_mps:
            wanted = self._cmd_heading if self._cmd_heading is not None else state.heading_rad
        elif reference is None:
            wanted = math.atan2(we, wn)
        else:
            # Weathervane: stay within max_deviation of the current-stemming heading;
            # a wanted velocity behind that (the boat is up-stream of the point) is
            # met by letting the current carry the boat back, bow up-stream, not by
            # turning round.
            deviation = wrap_pi(math.atan2(we, wn) - reference)
            if abs(deviation) > 0.5 * math.pi:
                wanted, drive = reference, False
            else:
                limit = h.max_deviation_rad
                wanted = reference + max(-limit, min(limit, deviation))
        self._turn_towards(wanted, state.heading_rad, dt_s)
        along_bow = wn * math.cos(state.heading_rad) + we * math.sin(state.heading_rad)
        speed_cmd = max(0.0, along_bow) if drive else 0.0
        heading_cmd = attitude.heading_rad + wrap_pi(self._cmd_heading - state.heading_rad)
        return self._status(self.phase, heading_cmd, speed_cmd, distance, (vn, ve), (wn, we))

    def _hold_velocity(self, en: float, ee: float, distance: float, dt_s: float) -> tuple[float, float]:
        """Position PI -> wanted velocity over ground. The integral runs only inside
        integral_radius_m (arriving is a transient, not a disturbance to learn), is
        capped at integral_limit_mps and frozen while the output saturates."""
        h = self.cfg.hold
        vn = h.kp_per_s * en + self._integral[0]
        ve = h.kp_per_s * ee + self._integral[1]
        speed = math.hypot(vn, ve)
        if speed > h.max_speed_mps:
            return vn * h.max_speed_mps / speed, ve * h.max_speed_mps / speed
        if distance <= h.integral_radius_m:
            self._integral[0] += h.ki_per_s2 * en * dt_s
            self._integral[1] += h.ki_per_s2 * ee * dt_s
            norm = math.hypot(*self._integral)
            if norm > h.integral_limit_mps:
                self._integral = [v * h.integral_limit_mps / norm for v in self._integral]
        return vn, ve

    def _turn_towards(self, wanted_rad: float, heading_rad: float, dt_s: float) -> None:
        """Move the heading command (estimate frame) towards `wanted_rad` at no more
        than max_turn_rate_radps: a slewed command keeps the helm off hard over, so
        the turn stays within what the camera (blur) and the EKF's yaw model follow."""
        if self._cmd_heading is None:
            self._cmd_heading = heading_rad
        step = wrap_pi(wanted_rad - self._cmd_heading)
        limit = self.cfg.max_turn_rate_radps * dt_s
        self._cmd_heading = wrap_pi(self._cmd_heading + max(-limit, min(limit, step)))
