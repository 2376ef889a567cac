"""Boat configuration: one YAML file -> typed, frozen, validated objects.

Everything the boat process needs is decided here, before anything starts: a
wrong or misspelt key stops the process with one line that names the file, the
key path (e.g. ``control.heading.kp``) and what was expected. The reference of
every key is docs/boat-process.md; a commented example is
onboard/defaults/boat.yaml.

Units are SI in the file as well as inside (metres, seconds, m/s, radians for
gains per radian); the key names carry the unit where it is not obvious.
"""
from __future__ import annotations

import difflib
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

OUTPUT_MODES = ("steer_throttle", "guided")
MISSION_TYPES = ("waypoints", "formation", "dock")
END_ACTIONS = ("hold", "stop")
EXIT_ACTIONS = ("neutral", "hold_mode")

# Default autopilot port of boat i: 14550 + 10*(i-1) (team convention, DESIGN.md "Default ports").
AUTOPILOT_PORT_BASE = 14550
AUTOPILOT_PORT_STRIDE = 10
# The perception stream (camera frames, neighbour records) is served one port above the
# autopilot's (onboard/perception/wire.py).
PERCEPTION_PORT_OFFSET = 1


class ConfigError(Exception):
    """A configuration problem; str(error) is the one-line message for the user."""


# --------------------------------------------------------------------------- objects


@dataclass(frozen=True, slots=True)
class AutopilotConfig:
    url: str                      # udpout:HOST:PORT (we send first) or udpin:HOST:PORT (we listen)
    system_id: int                # the autopilot's MAVLink system id (= boat id by convention)
    component_id: int             # the autopilot's component id (1 = MAV_COMP_ID_AUTOPILOT1)
    heartbeat_timeout_s: float    # wall seconds without HEARTBEAT -> link lost
    stream_rate_hz: float         # rate asked for the telemetry the mission reads (ATTITUDE, ...)
    monitor_rate_hz: float        # rate asked for the other streams (logged, not used to steer)
    manage_mode: bool             # set MANUAL/GUIDED ourselves
    auto_arm: bool                # arm ourselves once in the wanted mode
    retry_initial_s: float        # first retry delay for mode/arm/stream requests
    retry_max_s: float            # backoff cap


@dataclass(frozen=True, slots=True)
class HeadingControlConfig:
    kp: float                     # steering per rad of heading error
    ki: float                     # steering per rad*s
    kd: float                     # steering per rad/s of measured yaw rate (rate feedback)
    integral_limit: float         # |ki * integral| cap, in steering units
    integral_zone_rad: float      # integrate only while |error| is below this
    output_limit: float           # |steering| cap, in (0, 1]


@dataclass(frozen=True, slots=True)
class SpeedControlConfig:
    kp: float                     # throttle per m/s of speed error
    ki: float                     # throttle per m
    integral_limit: float         # |ki * integral| cap, in throttle units
    feedforward: tuple[tuple[float, float], ...]   # (speed_mps, throttle) points, speed increasing
    throttle_min: float           # in [-1, 1]
    throttle_max: float           # in [-1, 1], > throttle_min


@dataclass(frozen=True, slots=True)
class RcOutputConfig:
    steering_channel: int         # RC channel carrying steering (ArduPilot RCMAP_ROLL default 1)
    throttle_channel: int         # RC channel carrying throttle (ArduPilot RCMAP_THROTTLE default 3)
    pwm_center_us: int            # neutral PWM
    pwm_half_range_us: int        # PWM change for a full command (+-1)
    steering_reversed: bool       # flip the sign of steering before it goes to PWM
    steering_flips_in_reverse: bool   # the autopilot mirrors steering while throttle < 0 (PILOT_STEER_TYPE 0/2)


@dataclass(frozen=True, slots=True)
class ThrusterConfig:
    """How the thrusters turn commands into thrust; used by the open-loop speed of
    the formation mission (onboard/control/thrust.py) to keep the net thrust of a
    turn what the speed map wants."""
    skid_steer: bool              # two thrusters mixed as throttle +- steering (ArduPilot skid steering)
    thrust_exponent: float        # thrust ~ |command|^exponent (2: propeller, thrust ~ n^2)
    reverse_thrust_ratio: float   # full reverse thrust / full forward thrust


@dataclass(frozen=True, slots=True)
class ControlConfig:
    period_s: float
    stale_after_s: float          # own state older than this (autopilot time) -> neutral command
    heading: HeadingControlConfig
    speed: SpeedControlConfig
    rc: RcOutputConfig
    thrusters: ThrusterConfig


@dataclass(frozen=True, slots=True)
class GuidanceConfig:
    lookahead_m: float            # LOS lookahead distance Delta
    acceptance_radius_m: float    # waypoint reached inside this radius
    integral_gain: float          # ILOS sigma (0 = plain LOS)
    integral_limit_m: float       # cap of sigma*y_int (bounds the crab correction)


@dataclass(frozen=True, slots=True)
class MissionConfig:
    type: str
    waypoints_ned_m: tuple[tuple[float, float], ...]
    speed_mps: float
    start_from_current_position: bool   # first leg from where the boat is to waypoint 0
    guidance: GuidanceConfig
    at_end: str                   # hold | stop
    hold_speed_mps: float         # speed used to come back inside the radius when holding


@dataclass(frozen=True, slots=True)
class FormationMissionConfig:
    """mission.type formation: hold a formation from body-frame neighbour observations
    (onboard/mission/formation.py). Validated against the gains file at load time."""
    type: str                     # "formation"
    gains_file: str               # `scarab formation design` output; relative to the working dir
    control_overrides: tuple[tuple[str, float], ...]   # ControlParams fields (onboard/formation)
    shape_name: str               # from the gains file, for the log and status lines
    neighbour_ids: tuple[int, ...]   # the boats this one senses in the design


@dataclass(frozen=True, slots=True)
class DockMissionConfig:
    """mission.type dock: find the docking cube, go to a stand-off point in its frame
    and hold it (onboard/mission/dock.py). `dock` is the mission's own DockConfig;
    `cube_height_m` raises the cube's bottom face above the water (vision)."""
    type: str                     # "dock"
    dock: Any                     # onboard.mission.dock.DockConfig
    cube_height_m: float


@dataclass(frozen=True, slots=True)
class EstimationConfig:
    """`estimation:` - the own-state EKF and the paper's EWMA baseline
    (onboard/estimation, onboard/localisation.py). Used by the dock mission."""
    ekf: Any                      # onboard.estimation.EkfConfig
    ewma: Any                     # onboard.estimation.EwmaConfig
    gps_only_baseline: bool       # run a second EKF on IMU + GPS alone, for comparison (logged)


@dataclass(frozen=True, slots=True)
class PerceptionConfig:
    url: str                      # tcp:HOST:PORT of the perception stream (simulator / camera service)
    max_age_s: float              # neighbour records older than this (boat clock) are not used
    startup_wait_s: float         # wall seconds to wait for the stream before announcing ourselves


@dataclass(frozen=True, slots=True)
class LogConfig:
    path: str
    flush_interval_s: float


@dataclass(frozen=True, slots=True)
class BoatConfig:
    source_file: str
    boat_id: int
    name: str
    autopilot: AutopilotConfig
    output_mode: str
    control: ControlConfig
    mission: MissionConfig | FormationMissionConfig | DockMissionConfig
    perception: PerceptionConfig
    log: LogConfig
    on_exit: str                  # neutral | hold_mode
    # `vision:` (onboard/perception/vision.py VisionConfig): the camera pipeline, for the
    # dock mission (cube fixes; its cube pose is mission.cube's) and for a formation
    # fed camera frames (neighbours from pixels)
    vision: Any = None
    estimation: EstimationConfig | None = None

    @property
    def is_formation(self) -> bool:
        return self.mission.type == "formation"

    @property
    def is_dock(self) -> bool:
        return self.mission.type == "dock"


# --------------------------------------------------------------------------- reader helpers


class _Section:
    """A mapping at a key path; takes keys off it and complains precisely."""

    def __init__(self, file: str, path: str, data: Any, parent: "_Section | None" = None,
                 name: str = ""):
        self.file = file
        self.path = path
        self.parent = parent
        self.name = name
        self.absent = data is None     # the section was not in the file at all
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise self.error_at(path, f"expected a mapping (key: value lines), got {_show(data)}")
        self.data = dict(data)
        self.used: set[str] = set()

    def key_path(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error_at(self, key_path: str, what: str) -> ConfigError:
        where = f" {key_path}:" if key_path else ""
        return ConfigError(f"{self.file}:{where} {what}")

    def error(self, key: str, what: str) -> ConfigError:
        return self.error_at(self.key_path(key), what)

    def raw(self, key: str, default: Any = ..., required: bool = False) -> Any:
        self.used.add(key)
        if key in self.data and self.data[key] is not None:
            return self.data[key]
        if required or default is ...:
            raise self.error(key, "missing (required)" + self._typo_hint(key))
        return default

    def _typo_hint(self, key: str) -> str:
        """A required key is missing: is it there under a misspelt name (here, or
        a misspelt name of this whole section in the parent)?"""
        close = difflib.get_close_matches(key, [str(k) for k in self.data if k not in self.used], n=1)
        if close:
            return f"; is '{close[0]}' a typo for '{key}'?"
        if self.absent and self.parent is not None:
            unused = [str(k) for k in self.parent.data if k not in self.parent.used and k != self.name]
            close = difflib.get_close_matches(self.name, unused, n=1)
            if close:
                return f"; is '{self.parent.key_path(close[0])}' a typo for '{self.path}'?"
        return ""

    def number(self, key: str, default: Any = ..., *, gt: float | None = None,
               ge: float | None = None, le: float | None = None, lt: float | None = None) -> float:
        value = self.raw(key, default)
        return _check_number(value, lambda what: self.error(key, what), gt=gt, ge=ge, le=le, lt=lt)

    def integer(self, key: str, default: Any = ..., *, ge: int | None = None, le: int | None = None) -> int:
        value = self.raw(key, default)
        bounds = _bounds_text(ge=ge, le=le)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer{bounds}, got {_show(value)}")
        if (ge is not None and value < ge) or (le is not None and value > le):
            raise self.error(key, f"expected an integer{bounds}, got {_show(value)}")
        return value

    def boolean(self, key: str, default: Any = ...) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {_show(value)}")
        return value

    def text(self, key: str, default: Any = ...) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str) or not value.strip():
            raise self.error(key, f"expected a non-empty string, got {_show(value)}")
        return value

    def choice(self, key: str, choices: tuple[str, ...], default: Any = ...) -> str:
        value = self.raw(key, default)
        if value not in choices:
            raise self.error(key, f"expected one of {', '.join(choices)}, got {_show(value)}")
        return value

    def section(self, key: str) -> "_Section":
        self.used.add(key)
        return _Section(self.file, self.key_path(key), self.data.get(key), parent=self, name=key)

    def finish(self) -> None:
        """Unknown keys are errors: a typo must not silently fall back to a default."""
        unknown = [k for k in self.data if k not in self.used]
        if unknown:
            key = unknown[0]
            hint = difflib.get_close_matches(str(key), sorted(self.used), n=1)
            known = f"did you mean '{hint[0]}'?" if hint else f"known keys: {', '.join(sorted(self.used))}"
            raise self.error(str(key), f"unknown key ({known})")


def _show(value: Any) -> str:
    if isinstance(value, str):
        return repr(value)
    if isinstance(value, (dict, list)):
        text = repr(value)
        return text if len(text) <= 40 else text[:37] + "..."
    return repr(value)


def _bounds_text(*, gt=None, ge=None, le=None, lt=None) -> str:
    parts = []
    if gt is not None:
        parts.append(f"> {gt:g}")
    if ge is not None:
        parts.append(f">= {ge:g}")
    if lt is not None:
        parts.append(f"< {lt:g}")
    if le is not None:
        parts.append(f"<= {le:g}")
    return (" " + " and ".join(parts)) if parts else ""


def _check_number(value: Any, error, *, gt=None, ge=None, le=None, lt=None) -> float:
    bounds = _bounds_text(gt=gt, ge=ge, le=le, lt=lt)
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise error(f"expected a number{bounds}, got {_show(value)}")
    value = float(value)
    if ((gt is not None and not value > gt) or (ge is not None and not value >= ge)
            or (lt is not None and not value < lt) or (le is not None and not value <= le)):
        raise error(f"expected a number{bounds}, got {value:g}")
    return value


def _point_list(section: _Section, key: str, *, min_points: int, what: str) -> tuple[tuple[float, float], ...]:
    value = section.raw(key)
    if not isinstance(value, list) or len(value) < min_points:
        raise section.error(key, f"expected a list of at least {min_points} [{what}] pairs, got {_show(value)}")
    points = []
    for i, item in enumerate(value):
        if not isinstance(item, list) or len(item) != 2:
            raise section.error_at(f"{section.key_path(key)}[{i}]",
                                   f"expected a pair [{what}], got {_show(item)}")
        pair = tuple(_check_number(v, lambda w, i=i: section.error_at(f"{section.key_path(key)}[{i}]", w))
                     for v in item)
        points.append(pair)
    return tuple(points)


def default_autopilot_url(boat_id: int) -> str:
    return f"udpout:127.0.0.1:{AUTOPILOT_PORT_BASE + AUTOPILOT_PORT_STRIDE * (boat_id - 1)}"


def default_perception_url(autopilot_url: str) -> str:
    """tcp:127.0.0.1:<autopilot port + 1>; with the default autopilot url that is
    14551 + 10*(boat_id-1), where the simulator serves boat i's stream."""
    _, _, port = parse_udp_url(autopilot_url)
    return f"tcp:127.0.0.1:{port + PERCEPTION_PORT_OFFSET}"


def parse_tcp_url(url: str) -> tuple[str, int]:
    """'tcp:127.0.0.1:14551' -> ('127.0.0.1', 14551). Raises ValueError with the reason."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] != "tcp":
        raise ValueError("expected tcp:HOST:PORT")
    _, host, port_text = parts
    if not host:
        raise ValueError("expected a host in tcp:HOST:PORT")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"expected a port number, got {port_text!r}") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"expected a port in 1..65535, got {port}")
    return host, port


def parse_udp_url(url: str) -> tuple[str, str, int]:
    """'udpout:127.0.0.1:14550' -> ('udpout', '127.0.0.1', 14550). Raises ValueError with the reason."""
    parts = url.split(":")
    if len(parts) != 3 or parts[0] not in ("udpout", "udpin", "udp"):
        raise ValueError("expected udpout:HOST:PORT or udpin:HOST:PORT "
                         "(for a serial autopilot run mavlink-router and point this at its UDP endpoint)")
    scheme, host, port_text = parts
    if not host:
        raise ValueError("expected a host in udpout:HOST:PORT / udpin:HOST:PORT")
    try:
        port = int(port_text)
    except ValueError:
        raise ValueError(f"expected a port number, got {port_text!r}") from None
    if not 1 <= port <= 65535:
        raise ValueError(f"expected a port in 1..65535, got {port}")
    return ("udpin" if scheme == "udp" else scheme), host, port


# --------------------------------------------------------------------------- sections


def _autopilot(root: _Section, boat_id: int) -> AutopilotConfig:
    s = root.section("autopilot")
    url = s.text("url", default_autopilot_url(boat_id))
    try:
        parse_udp_url(url)
    except ValueError as exc:
        raise s.error("url", f"{exc}, got {url!r}") from None
    retry_initial = s.number("retry_initial_s", 1.0, gt=0)
    cfg = AutopilotConfig(
        url=url,
        system_id=s.integer("system_id", boat_id, ge=1, le=255),
        component_id=s.integer("component_id", 1, ge=0, le=255),
        heartbeat_timeout_s=s.number("heartbeat_timeout_s", 3.0, gt=0),
        stream_rate_hz=s.number("stream_rate_hz", 20.0, gt=0, le=200),
        monitor_rate_hz=s.number("monitor_rate_hz", 2.0, gt=0, le=200),
        manage_mode=s.boolean("manage_mode", True),
        auto_arm=s.boolean("auto_arm", True),
        retry_initial_s=retry_initial,
        retry_max_s=s.number("retry_max_s", 8.0, ge=retry_initial),
    )
    s.finish()
    return cfg


def _heading(parent: _Section) -> HeadingControlConfig:
    s = parent.section("heading")
    cfg = HeadingControlConfig(
        kp=s.number("kp", 1.2, gt=0),
        ki=s.number("ki", 0.05, ge=0),
        kd=s.number("kd", 0.6, ge=0),
        integral_limit=s.number("integral_limit", 0.3, ge=0),
        integral_zone_rad=s.number("integral_zone_rad", 0.35, gt=0),
        output_limit=s.number("output_limit", 1.0, gt=0, le=1),
    )
    s.finish()
    return cfg


def _speed(parent: _Section) -> SpeedControlConfig:
    s = parent.section("speed")
    kp = s.number("kp", 0.4, ge=0)
    ki = s.number("ki", 0.1, ge=0)
    integral_limit = s.number("integral_limit", 0.3, ge=0)
    if "feedforward" in s.data:
        ff = _point_list(s, "feedforward", min_points=2, what="speed_mps, throttle")
    else:
        s.used.add("feedforward")
        ff = ((0.0, 0.0), (2.0, 0.6))
    for i in range(1, len(ff)):
        if not ff[i][0] > ff[i - 1][0]:
            raise s.error_at(f"{s.key_path('feedforward')}[{i}]",
                             f"expected speeds strictly increasing, got {ff[i][0]:g} after {ff[i - 1][0]:g}")
    for i, (_, throttle) in enumerate(ff):
        if not -1.0 <= throttle <= 1.0:
            raise s.error_at(f"{s.key_path('feedforward')}[{i}]",
                             f"expected a throttle in [-1, 1], got {throttle:g}")
    tmin = s.number("throttle_min", 0.0, ge=-1, le=1)
    tmax = s.number("throttle_max", 1.0, ge=-1, le=1)
    if not tmax > tmin:
        raise s.error("throttle_max", f"expected a number > throttle_min ({tmin:g}), got {tmax:g}")
    s.finish()
    return SpeedControlConfig(kp=kp, ki=ki, integral_limit=integral_limit, feedforward=ff,
                              throttle_min=tmin, throttle_max=tmax)


def _rc(parent: _Section) -> RcOutputConfig:
    s = parent.section("rc")
    steering = s.integer("steering_channel", 1, ge=1, le=8)
    throttle = s.integer("throttle_channel", 3, ge=1, le=8)
    if steering == throttle:
        raise s.error("throttle_channel", f"expected a channel different from steering_channel, got {throttle}")
    center = s.integer("pwm_center_us", 1500, ge=800, le=2200)
    half = s.integer("pwm_half_range_us", 400, ge=1, le=1000)
    cfg = RcOutputConfig(steering_channel=steering, throttle_channel=throttle, pwm_center_us=center,
                         pwm_half_range_us=half, steering_reversed=s.boolean("steering_reversed", False),
                         steering_flips_in_reverse=s.boolean("steering_flips_in_reverse", True))
    s.finish()
    return cfg


def _thrusters(parent: _Section) -> ThrusterConfig:
    s = parent.section("thrusters")
    cfg = ThrusterConfig(skid_steer=s.boolean("skid_steer", True),
                         thrust_exponent=s.number("thrust_exponent", 2.0, ge=1.0, le=3.0),
                         reverse_thrust_ratio=s.number("reverse_thrust_ratio", 0.76, gt=0, le=1.5))
    s.finish()
    return cfg


def _control(root: _Section) -> ControlConfig:
    s = root.section("control")
    period = s.number("period_s", 0.1, ge=0.01, le=1.0)
    if abs(round(period * 1000) - period * 1000) > 1e-6:
        raise s.error("period_s", f"expected a whole number of milliseconds, got {period:g}")
    cfg = ControlConfig(
        period_s=period,
        stale_after_s=s.number("stale_after_s", 1.0, gt=0),
        heading=_heading(s),
        speed=_speed(s),
        rc=_rc(s),
        thrusters=_thrusters(s),
    )
    s.finish()
    return cfg


def _guidance(parent: _Section) -> GuidanceConfig:
    s = parent.section("guidance")
    cfg = GuidanceConfig(
        lookahead_m=s.number("lookahead_m", 6.0, gt=0),
        acceptance_radius_m=s.number("acceptance_radius_m", 3.0, gt=0),
        integral_gain=s.number("integral_gain", 0.4, ge=0),
        integral_limit_m=s.number("integral_limit_m", 4.0, ge=0),
    )
    s.finish()
    return cfg


_WAYPOINT_KEYS = ("waypoints_ned_m", "speed_mps", "start_from_current_position", "guidance",
                  "at_end", "hold_speed_mps")


def _mission(root: _Section, boat_id: int) -> MissionConfig | FormationMissionConfig:
    s = root.section("mission")
    mtype = s.choice("type", MISSION_TYPES, "waypoints")
    if mtype == "formation":
        return _formation_mission(s, boat_id)
    if mtype == "dock":
        return _dock_mission(s)
    if "formation" in s.data:
        raise s.error("formation", "only for mission.type formation (this mission is waypoints; "
                      "set mission.type: formation)")
    waypoints = _point_list(s, "waypoints_ned_m", min_points=1, what="north_m, east_m")
    cfg = MissionConfig(
        type=mtype,
        waypoints_ned_m=waypoints,
        speed_mps=s.number("speed_mps", 1.5, gt=0, le=20),
        start_from_current_position=s.boolean("start_from_current_position", True),
        guidance=_guidance(s),
        at_end=s.choice("at_end", END_ACTIONS, "hold"),
        hold_speed_mps=s.number("hold_speed_mps", 0.5, gt=0),
    )
    if len(waypoints) < 2 and not cfg.start_from_current_position:
        raise s.error("waypoints_ned_m", "expected at least 2 waypoints when "
                      "start_from_current_position is false (one waypoint is no line)")
    s.finish()
    return cfg


def _formation_mission(s: _Section, boat_id: int) -> FormationMissionConfig:
    """mission.formation: the gains file must load, hold this boat with at least one
    neighbour, and the control overrides must make valid ControlParams for its shape.
    All checked here, so a bad formation setup stops the process before it starts."""
    # Imported here: a waypoint boat never loads the formation code (nor numpy through it).
    from dataclasses import fields

    from onboard.formation.gain_design import GainDesignError, load_gains
    from onboard.formation.params import ControlParams, params_for_shape
    from onboard.formation.shapes import ShapeError

    for key in _WAYPOINT_KEYS:
        if key in s.data:
            raise s.error(key, "only for mission.type waypoints (a formation mission has no "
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
    f.finish()
    s.finish()
    return FormationMissionConfig(type="formation", gains_file=gains_file,
                                  control_overrides=tuple(sorted(overrides.items())),
                                  shape_name=shape.name, neighbour_ids=tuple(sorted(row)))


def _dataclass_from_section(s: _Section, cls, skip: tuple[str, ...] = ()) -> Any:
    """A frozen config dataclass from a section: every field optional (its default),
    numbers, booleans and integers checked here, ranges by the class itself (its
    ValueError becomes a ConfigError at this section). Nested dataclass fields are
    sub-sections; dict fields (gate tables) are mappings of numbers."""
    import dataclasses

    default = cls()
    values: dict[str, Any] = {}
    for fl in dataclasses.fields(cls):
        if fl.name in skip:
            continue
        current = getattr(default, fl.name)
        if dataclasses.is_dataclass(current):
            if fl.name in s.data:
                values[fl.name] = _dataclass_from_section(s.section(fl.name), type(current))
            else:
                s.used.add(fl.name)
            continue
        if fl.name not in s.data:
            s.used.add(fl.name)
            continue
        if isinstance(current, bool):
            values[fl.name] = s.boolean(fl.name)
        elif isinstance(current, int):
            values[fl.name] = s.integer(fl.name)
        elif isinstance(current, float):
            values[fl.name] = s.number(fl.name)
        elif isinstance(current, dict):
            table = s.section(fl.name)
            values[fl.name] = {str(k): table.raw(k) for k in list(table.data)}
        else:
            values[fl.name] = s.raw(fl.name)
    s.finish()
    try:
        return cls(**values)
    except (ValueError, TypeError) as exc:
        raise s.error_at(s.path, str(exc)) from None


def _pair(s: _Section, key: str, what: str) -> tuple[float, float]:
    value = s.raw(key)
    if not isinstance(value, list) or len(value) != 2:
        raise s.error(key, f"expected a pair [{what}], got {_show(value)}")
    return tuple(_check_number(v, lambda w: s.error(key, w)) for v in value)


def _dock_mission(s: _Section) -> DockMissionConfig:
    """mission.type dock (onboard/mission/dock.py); the cube's pose is required (the
    launcher fills it from the scenario)."""
    from onboard.mission.dock import ApproachConfig, CubePose, DockConfig, HoldConfig, SearchConfig

    for key in _WAYPOINT_KEYS + ("formation",):
        if key in s.data:
            raise s.error(key, "not a key of mission.type dock (a dock mission goes to "
                          "mission.standoff_cube_m, in the cube's frame)")
    standoff = _pair(s, "standoff_cube_m", "x_m out of tag 0's face, y_m to its right")
    c = s.section("cube")
    cube = CubePose(north_m=c.number("north_m"), east_m=c.number("east_m"),
                    heading_rad=math.radians(c.number("heading_deg", 0.0)))
    height = c.number("height_m", 0.0, ge=0.0)
    c.finish()
    kwargs: dict[str, Any] = {}
    for key in ("hold_s", "localised_sigma_m", "lost_sigma_m", "max_turn_rate_radps"):
        if key in s.data:
            kwargs[key] = s.number(key)
        else:
            s.used.add(key)
    if "use_current_estimate" in s.data:
        kwargs["use_current_estimate"] = s.boolean("use_current_estimate")
    else:
        s.used.add("use_current_estimate")
    for key, cls in (("search", SearchConfig), ("approach", ApproachConfig), ("hold", HoldConfig)):
        if key in s.data:
            kwargs[key] = _dataclass_from_section(s.section(key), cls)
        else:
            s.used.add(key)
    try:
        dock = DockConfig(standoff_cube_m=standoff, cube=cube, **kwargs)
    except ValueError as exc:
        name, _, what = str(exc).partition(": ")
        raise s.error(name, what) from None
    s.finish()
    return DockMissionConfig(type="dock", dock=dock, cube_height_m=height)


def _vision(root: _Section, mission) -> Any:
    """`vision:` -> VisionConfig. For a dock mission the cube's pose is mission.cube's
    (giving it twice, possibly different, is an error)."""
    from dataclasses import replace

    from onboard.perception.vision import VisionConfigError, vision_config_from_dict

    root.used.add("vision")
    data = root.data.get("vision")
    if data is None and mission.type != "dock":
        return None                 # no camera pipeline configured (a default one is made if frames come)
    if data is not None and not isinstance(data, dict):
        raise root.error("vision", f"expected a mapping, got {_show(data)}")
    data = dict(data or {})
    if mission.type == "dock":
        cube_section = data.get("cube") or {}
        if isinstance(cube_section, dict):
            for key in ("north_m", "east_m", "down_m", "yaw_rad"):
                if key in cube_section:
                    raise root.error_at(f"vision.cube.{key}", "set by mission.cube for a dock mission; "
                                        "remove it here")
    try:
        cfg = vision_config_from_dict(data)
    except VisionConfigError as exc:
        raise ConfigError(f"{root.file}: {exc}") from None
    if mission.type == "dock":
        d = mission.dock.cube
        cfg = replace(cfg, cube=replace(cfg.cube, enabled=True, north_m=d.north_m, east_m=d.east_m,
                                        down_m=-mission.cube_height_m, yaw_rad=d.heading_rad))
    return cfg


def _estimation(root: _Section, mission) -> EstimationConfig | None:
    if mission.type != "dock" and root.data.get("estimation") is None:
        root.used.add("estimation")
        return None                 # only the dock mission runs the estimator
    from onboard.estimation import EkfConfig, EwmaConfig

    s = root.section("estimation")
    ekf = _dataclass_from_section(s.section("ekf"), EkfConfig)
    ewma = _dataclass_from_section(s.section("ewma"), EwmaConfig)
    cfg = EstimationConfig(ekf=ekf, ewma=ewma, gps_only_baseline=s.boolean("gps_only_baseline", True))
    s.finish()
    return cfg


def _perception(root: _Section, autopilot: AutopilotConfig) -> PerceptionConfig:
    s = root.section("perception")
    url = s.text("url", default_perception_url(autopilot.url))
    try:
        parse_tcp_url(url)
    except ValueError as exc:
        raise s.error("url", f"{exc}, got {url!r}") from None
    cfg = PerceptionConfig(url=url, max_age_s=s.number("max_age_s", 0.5, gt=0, le=10),
                           startup_wait_s=s.number("startup_wait_s", 5.0, ge=0, le=120))
    s.finish()
    return cfg


def _log(root: _Section, boat_id: int) -> LogConfig:
    s = root.section("log")
    path = s.text("path", f"scarab-boat{boat_id}.jsonl")
    try:
        path.format(boat_id=boat_id, start="x")
    except (KeyError, IndexError, ValueError):
        raise s.error("path", f"expected only the placeholders {{boat_id}} and {{start}}, got {path!r}") from None
    cfg = LogConfig(path=path,
                    flush_interval_s=s.number("flush_interval_s", 1.0, gt=0, le=1.0))
    s.finish()
    return cfg


def config_from_mapping(data: Any, source: str = "<config>") -> BoatConfig:
    """Validate an already-parsed YAML document (used by tests and by the launcher)."""
    root = _Section(source, "", data)
    boat_id = root.integer("boat_id", ge=1, le=255)
    autopilot = _autopilot(root, boat_id)
    cfg = BoatConfig(
        source_file=source,
        boat_id=boat_id,
        name=root.text("name", f"boat{boat_id}"),
        autopilot=autopilot,
        output_mode=root.choice("output_mode", OUTPUT_MODES, "steer_throttle"),
        control=_control(root),
        mission=(mission := _mission(root, boat_id)),
        perception=_perception(root, autopilot),
        log=_log(root, boat_id),
        on_exit=root.choice("on_exit", EXIT_ACTIONS, "neutral"),
        vision=_vision(root, mission),
        estimation=_estimation(root, mission),
    )
    if cfg.is_dock and cfg.output_mode != "steer_throttle":
        raise root.error("output_mode", f"mission.type dock needs output_mode steer_throttle "
                         f"(GUIDED needs the autopilot's position estimate; the dock localises "
                         f"itself on the cube, without GPS), got {cfg.output_mode!r}")
    if cfg.is_formation and cfg.output_mode != "steer_throttle":
        # GUIDED velocity targets need the autopilot's position estimate (GPS); the
        # formation runs without one, on our own heading loop and open-loop speed.
        raise root.error("output_mode", f"mission.type formation needs output_mode steer_throttle "
                         f"(GUIDED needs a position estimate, which a boat without GPS does not "
                         f"have), got {cfg.output_mode!r}")
    root.finish()
    return cfg


def load_config(path: str | Path) -> BoatConfig:
    """Read and validate a boat config file. Raises ConfigError (one line) on any problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}, column {mark.column + 1}:" if mark else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise ConfigError(f"{path}:{where} not valid YAML ({problem})") from None
    if data is None:
        raise ConfigError(f"{path}: file is empty (expected at least boat_id and mission)")
    return config_from_mapping(data, str(path))
