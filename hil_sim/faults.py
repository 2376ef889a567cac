"""Faults the simulator injects: what breaks, on which boat, over which window of
scenario time.

A fault comes from the scenario file (`faults:`, a list of mappings) or from the
command line (`--fault KIND:BOAT:START_S:END_S[:KEY=VALUE,...]`); both are read by
`fault_from_mapping`, so they take the same keys and give the same one-line
errors. The runner asks `FaultSchedule.at` what a boat's faults do at an instant
(a `FaultState`: what its link carries, its autopilot senses, its pods give, its
cameras see); the schedule logs each fault's start and end as events
(docs/faults.md).

Kinds:
  link_drop        every MAVLink byte between the boat and its autopilot is lost
  link_delay       every MAVLink message between them arrives `delay_ms` late, both
                   ways, in sim time (a whole number of control periods)
  gps_loss         the autopilot's GPS gives no fix (SITL's SIM_GPS_DISABLE)
  camera_blackout  the boat's cameras see nothing: no frames leave its rig (camera
                   fidelity), its neighbour records are empty (sensor fidelity)
  fog              the boat's cameras see through fog of `visibility_m` (the renderer's
                   Koschmieder fog; the sensor model's calibrated detection range)
  sensor_noise     the cameras' read noise has sd `sigma_dn` grey levels (shot noise on top)
  low_light        the scene gets `light_level` of daylight; the gain brings it back up,
                   and the noise with it
  glare            the sun at `sun_azimuth_deg` (and `sun_elevation_deg`) lays a veil of
                   `intensity` over the part of the image near it
  dirty_lens       smudges cover `coverage` of each camera's lens
  thruster         pod `pod` (1 = the first thruster of the boat model) is `dead`
                   (no thrust), `stuck` at command `value`, or `weak` (thrust times
                   `value`)
  disable          the bay is out of service for good: its process stops (the swarm
                   launcher kills it and does not start it again) and nothing reaches
                   its autopilot any more, whose failsafe stops the pods; the hull
                   drifts with wind and current. It has no end.
  gust             the wind on the boat's hull is the scenario's plus a gust of
                   `speed_mps` from `direction_deg` (default: the scenario's mean
                   wind direction)
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Callable, Iterable, Protocol, Sequence

from hil_sim.camera.conditions import CLEAR, CameraConditions
from hil_sim.sensing.degraded_sight import (GLARE_INTENSITY_MAX, draw, glare_blinds, light_sight, noise_sight,
                                            smudge_hides)
from hil_sim.sensing.fog import fog_detection_range_m

KINDS = ("link_drop", "link_delay", "gps_loss", "thruster", "camera_blackout", "fog", "sensor_noise", "low_light",
         "glare", "dirty_lens", "disable", "gust")
# Kinds that degrade what the cameras see (camera_blackout aside: it sees nothing).
CAMERA_KINDS = ("fog", "sensor_noise", "low_light", "glare", "dirty_lens")
# Kinds that cut every MAVLink byte between the boat process and its autopilot.
LINK_CUT_KINDS = ("link_drop", "disable")
THRUSTER_MODES = ("dead", "stuck", "weak")
# longer is a dropped link, which link_drop says better
MAX_LINK_DELAY_MS = 60_000.0
# hurricane force is 33 m/s: a faster gust is a typo, not weather
MAX_GUST_MPS = 40.0
# noise of sd 255 grey levels leaves nothing of the image
MAX_NOISE_SIGMA_DN = 255.0


class FaultError(ValueError):
    """A fault that cannot be used; the message names the key and what was expected."""


@dataclass(frozen=True)
class Fault:
    kind: str
    boat: int
    start_s: float
    end_s: float = math.inf
    pod: int = 1                 # thruster: 1-based index into the boat model's thrusters
    mode: str = "dead"           # thruster: dead | stuck | weak
    value: float = 0.0           # thruster: the stuck command in [-1, 1] or the weak factor in [0, 1]
    visibility_m: float = math.inf   # fog: meteorological visibility
    delay_ms: float = 0.0        # link_delay: each way
    speed_mps: float = 0.0       # gust: its air speed, added to the scenario's wind
    direction_deg: float | None = None   # gust: where it blows from (None: the scenario's wind direction)
    sigma_dn: float = 0.0        # sensor_noise: read noise sd, grey levels
    light_level: float = 1.0     # low_light: fraction of daylight
    intensity: float = 0.0       # glare: the veil at the sun, units of full scale
    sun_azimuth_deg: float = 0.0     # glare: where the sun stands, clockwise from north
    sun_elevation_deg: float = 10.0  # glare: the sun's height over the horizon
    coverage: float = 0.0        # dirty_lens: fraction of the lens under smudges

    def active(self, now_s: float) -> bool:
        return self.start_s <= now_s < self.end_s

    def describe(self) -> dict[str, Any]:
        """The fault's fields for a log event (only those its kind uses)."""
        fields: dict[str, Any] = {"kind": self.kind, "boat": self.boat, "start_s": self.start_s,
                                  "end_s": None if math.isinf(self.end_s) else self.end_s}
        if self.kind == "thruster":
            fields.update(pod=self.pod, mode=self.mode, value=self.value)
        elif self.kind == "fog":
            fields.update(visibility_m=self.visibility_m)
        elif self.kind == "link_delay":
            fields.update(delay_ms=self.delay_ms)
        elif self.kind == "sensor_noise":
            fields.update(sigma_dn=self.sigma_dn)
        elif self.kind == "low_light":
            fields.update(light_level=self.light_level)
        elif self.kind == "glare":
            fields.update(intensity=self.intensity, sun_azimuth_deg=self.sun_azimuth_deg,
                          sun_elevation_deg=self.sun_elevation_deg)
        elif self.kind == "dirty_lens":
            fields.update(coverage=self.coverage)
        elif self.kind == "gust":
            fields.update(speed_mps=self.speed_mps)
            if self.direction_deg is not None:
                fields.update(direction_deg=self.direction_deg)
        return fields


def _at(where: str, key: str) -> str:
    """A key's place: `faults[0].boat` in a scenario, `--fault '...': boat` on the command line."""
    return f"{where}: {key}" if where.startswith("--") else f"{where}.{key}"


def _number(data: dict[str, Any], key: str, where: str, default: float | None = None) -> float:
    if key not in data:
        if default is None:
            raise FaultError(f"{_at(where, key)}: missing (required)")
        return default
    value = data[key]
    if isinstance(value, str) and value.strip().lower() in ("inf", "end", "never", ""):
        value = math.inf
    if isinstance(value, bool) or not isinstance(value, (int, float)) or math.isnan(value):
        raise FaultError(f"{_at(where, key)}: expected a number, got {value!r}")
    return float(value)


def _choice(data: dict[str, Any], key: str, where: str, choices: tuple[str, ...], default: str) -> str:
    value = data.get(key, default)
    if value not in choices:
        raise FaultError(f"{_at(where, key)}: expected one of {', '.join(choices)}, got {value!r}")
    return value


def fault_from_mapping(data: Any, where: str = "fault") -> Fault:
    """One fault from a scenario entry or a parsed --fault; FaultError names the key."""
    if not isinstance(data, dict):
        raise FaultError(f"{where}: expected a mapping, got {type(data).__name__}")
    kind = _choice(data, "kind", where, KINDS, "")
    boat = data.get("boat")
    if isinstance(boat, bool) or not isinstance(boat, int) or boat < 1:
        raise FaultError(f"{_at(where, 'boat')}: expected a boat id (an integer >= 1), got {boat!r}")
    start_s = _number(data, "start_s", where)
    end_s = _number(data, "end_s", where, math.inf)
    if not math.isfinite(start_s) or start_s < 0:
        raise FaultError(f"{_at(where, 'start_s')}: expected a time >= 0, got {data['start_s']!r}")
    if kind == "disable" and not math.isinf(end_s):
        raise FaultError(f"{_at(where, 'end_s')}: a disabled bay stays disabled (leave end_s out), "
                         f"got {end_s:g}")
    if end_s <= start_s:
        raise FaultError(f"{_at(where, 'end_s')}: must be after start_s ({start_s:g}), got {end_s:g}")
    known = {"kind", "boat", "start_s", "end_s"}
    fault = Fault(kind, boat, start_s, end_s)
    if kind == "thruster":
        known |= {"pod", "mode", "value"}
        pod = data.get("pod", 1)
        if isinstance(pod, bool) or not isinstance(pod, int) or pod < 1:
            raise FaultError(f"{_at(where, 'pod')}: expected a thruster number >= 1, got {pod!r}")
        mode = _choice(data, "mode", where, THRUSTER_MODES, "dead")
        value = _number(data, "value", where, 0.0 if mode != "weak" else 0.5)
        low = 0.0 if mode == "weak" else -1.0
        if mode != "dead" and not low <= value <= 1.0:
            raise FaultError(f"{_at(where, 'value')}: expected a number in [{low:g}, 1] for a {mode} thruster, "
                             f"got {value:g}")
        fault = Fault(kind, boat, start_s, end_s, pod=pod, mode=mode, value=value)
    elif kind == "fog":
        known |= {"visibility_m"}
        visibility = _number(data, "visibility_m", where)
        if not 0.0 < visibility < math.inf:
            raise FaultError(f"{_at(where, 'visibility_m')}: expected a distance > 0, got {visibility:g}")
        fault = Fault(kind, boat, start_s, end_s, visibility_m=visibility)
    elif kind in ("sensor_noise", "low_light", "glare", "dirty_lens"):
        fault, keys = _camera_fault(fault, data, where)
        known |= keys
    elif kind == "link_delay":
        known |= {"delay_ms"}
        delay_ms = _number(data, "delay_ms", where)
        if not 0.0 < delay_ms <= MAX_LINK_DELAY_MS:
            raise FaultError(f"{_at(where, 'delay_ms')}: expected a delay in (0, {MAX_LINK_DELAY_MS:g}] ms, "
                             f"got {delay_ms:g}")
        fault = Fault(kind, boat, start_s, end_s, delay_ms=delay_ms)
    elif kind == "gust":
        known |= {"speed_mps", "direction_deg"}
        speed_mps = _number(data, "speed_mps", where)
        if not 0.0 < speed_mps <= MAX_GUST_MPS:
            raise FaultError(f"{_at(where, 'speed_mps')}: expected a speed in (0, {MAX_GUST_MPS:g}] m/s, "
                             f"got {speed_mps:g}")
        direction_deg = None
        if "direction_deg" in data:
            direction_deg = _number(data, "direction_deg", where)
            if not 0.0 <= direction_deg < 360.0:
                raise FaultError(f"{_at(where, 'direction_deg')}: expected the direction it blows from "
                                 f"in [0, 360) deg, got {direction_deg:g}")
        fault = Fault(kind, boat, start_s, end_s, speed_mps=speed_mps, direction_deg=direction_deg)
    unknown = sorted(set(data) - known)
    if unknown:
        raise FaultError(f"{_at(where, unknown[0])}: unknown key for a {kind} fault (typo?); "
                         f"known keys: {', '.join(sorted(known))}")
    return fault


def _in_range(data: dict[str, Any], key: str, where: str, low: float, high: float, what: str,
              default: float | None = None, low_open: bool = True, high_open: bool = False) -> float:
    """A number in (low, high] (or with the ends as asked); FaultError names the key."""
    value = _number(data, key, where, default)
    above = value > low if low_open else value >= low
    below = value < high if high_open else value <= high
    if not (above and below):
        raise FaultError(f"{_at(where, key)}: expected {what} in {'(' if low_open else '['}{low:g}, "
                         f"{high:g}{')' if high_open else ']'}, got {value:g}")
    return value


def _camera_fault(fault: Fault, data: dict[str, Any], where: str) -> tuple[Fault, set[str]]:
    """A sensor_noise, low_light, glare or dirty_lens fault's own keys."""
    kind = fault.kind
    if kind == "sensor_noise":
        return replace(fault, sigma_dn=_in_range(data, "sigma_dn", where, 0.0, MAX_NOISE_SIGMA_DN,
                                                 "a noise sd in grey levels")), {"sigma_dn"}
    if kind == "low_light":
        return replace(fault, light_level=_in_range(data, "light_level", where, 0.0, 1.0,
                                                    "a fraction of daylight")), {"light_level"}
    if kind == "glare":
        return replace(fault,
                       intensity=_in_range(data, "intensity", where, 0.0, GLARE_INTENSITY_MAX,
                                           "a veil at the sun in units of full scale"),
                       sun_azimuth_deg=_in_range(data, "sun_azimuth_deg", where, 0.0, 360.0,
                                                 "the sun's azimuth in deg", low_open=False, high_open=True),
                       sun_elevation_deg=_in_range(data, "sun_elevation_deg", where, 0.0, 90.0,
                                                   "the sun's elevation in deg", default=10.0, low_open=False,
                                                   high_open=True)), {"intensity", "sun_azimuth_deg",
                                                                      "sun_elevation_deg"}
    return replace(fault, coverage=_in_range(data, "coverage", where, 0.0, 1.0,
                                             "a fraction of the lens")), {"coverage"}


def _scalar(text: str) -> Any:
    for convert in (int, float):
        try:
            return convert(text)
        except ValueError:
            pass
    return text


def fault_from_text(text: str) -> Fault:
    """`KIND:BOAT:START_S:END_S[:KEY=VALUE,...]` (END_S empty or `end`: never ends);
    `KIND:BOAT:START_S` for a fault that never ends (`disable:3:40`)."""
    parts = text.split(":")
    if len(parts) not in (3, 4, 5):
        raise FaultError(f"--fault {text!r}: expected KIND:BOAT:START_S[:END_S[:KEY=VALUE,...]]")
    data: dict[str, Any] = {"kind": parts[0], "boat": _scalar(parts[1]), "start_s": _scalar(parts[2]),
                            "end_s": _scalar(parts[3]) if len(parts) > 3 and parts[3] else "end"}
    if len(parts) == 5 and parts[4]:
        for item in parts[4].split(","):
            key, sep, value = item.partition("=")
            if not sep or not key:
                raise FaultError(f"--fault {text!r}: expected KEY=VALUE, got {item!r}")
            data[key.strip()] = _scalar(value.strip())
    return fault_from_mapping(data, f"--fault {text!r}")


def fault_text(fault: Fault) -> str:
    """The --fault form of a fault (fault_from_text reads it back to the same fault)."""
    extra = {k: v for k, v in fault.describe().items() if k not in ("kind", "boat", "start_s", "end_s")}
    end = "end" if math.isinf(fault.end_s) else repr(fault.end_s)
    text = f"{fault.kind}:{fault.boat}:{fault.start_s!r}:{end}"
    return text + (":" + ",".join(f"{k}={v!r}" if not isinstance(v, str) else f"{k}={v}"
                                  for k, v in extra.items()) if extra else "")


def disabled_bays(faults: Iterable[Fault]) -> dict[int, float]:
    """Boat id -> when it is disabled (the earliest disable fault of each boat)."""
    out: dict[int, float] = {}
    for fault in faults:
        if fault.kind == "disable":
            out[fault.boat] = min(out.get(fault.boat, math.inf), fault.start_s)
    return out


def faults_from_list(data: Any, boat_ids: Iterable[int], where: str = "faults",
                     control_period_s: float | None = None) -> tuple[Fault, ...]:
    """The scenario's `faults:` list, checked against the scenario (check_boats)."""
    if data is None:
        return ()
    if not isinstance(data, list):
        raise FaultError(f"{where}: expected a list of faults, got {type(data).__name__}")
    faults = tuple(fault_from_mapping(entry, f"{where}[{i}]") for i, entry in enumerate(data))
    check_boats(faults, boat_ids, where, control_period_s)
    return faults


def check_boats(faults: Sequence[Fault], boat_ids: Iterable[int], where: str = "fault",
                control_period_s: float | None = None) -> None:
    """Every fault's boat is one of the scenario's; with the scenario's control
    period, every link delay is a whole number of them: the boat answers the
    telemetry of a control-step boundary, and a delay that lands it between
    boundaries would make a lockstep run depend on when the boat's answer came."""
    ids = set(boat_ids)
    for fault in faults:
        if fault.boat not in ids:
            raise FaultError(f"{where}: boat {fault.boat} is not in the scenario (boats "
                             f"{', '.join(map(str, sorted(ids)))})")
        if fault.kind == "link_delay" and control_period_s is not None:
            periods = fault.delay_ms / (1000.0 * control_period_s)
            if abs(periods - round(periods)) > 1e-6:
                raise FaultError(f"{where}: delay_ms: expected a whole number of control periods "
                                 f"({1000.0 * control_period_s:g} ms), got {fault.delay_ms:g}")


def thruster_commands_with_faults(commands: Sequence[float], faults: Sequence[Fault]) -> list[float]:
    """What the pods do when the autopilot commands `commands` in [-1, 1] and these
    thruster faults hold; a pod the boat does not have is ignored."""
    out = list(commands)
    for fault in faults:
        if fault.kind != "thruster":
            continue
        index = fault.pod - 1
        if not 0 <= index < len(out):
            continue
        if fault.mode == "dead":
            out[index] = 0.0
        elif fault.mode == "stuck":
            out[index] = fault.value
        else:
            out[index] = out[index] * fault.value
    return out


class Sighting(Protocol):
    """A neighbour record or a hazard, in the boat's body frame."""
    capture_ms: int
    x_fwd_m: float
    y_stbd_m: float


@dataclass(frozen=True)
class FaultState:
    """What one boat's faults do at one instant, as the runner needs it where each
    thing passes: what its link carries, what its autopilot senses, what its pods
    give, what its cameras see. A kind's effect is one property here."""

    faults: tuple[Fault, ...] = ()
    serial_gone: bool = False       # its autopilot's serial port is unplugged (--serial-outage)

    def _of(self, kind: str) -> list[Fault]:
        return [f for f in self.faults if f.kind == kind]

    @property
    def link_dropped(self) -> bool:
        """Every MAVLink byte between the boat and its autopilot is lost (a disabled
        bay's process has stopped: from the autopilot's side, a link cut for good)."""
        return any(f.kind in LINK_CUT_KINDS for f in self.faults)

    @property
    def disabled(self) -> bool:
        """The bay is disabled: its process has stopped and its hull drifts."""
        return bool(self._of("disable"))

    @property
    def link_delay_s(self) -> float:
        """How late every message between the boat and its autopilot arrives, each way
        (the longest of the delays laid on it; 0: on time)."""
        return max((f.delay_ms for f in self._of("link_delay")), default=0.0) / 1000.0

    @property
    def gps_lost(self) -> bool:
        return bool(self._of("gps_loss"))

    @property
    def blacked_out(self) -> bool:
        """Its cameras see nothing: no frames leave its rig, its records are empty."""
        return bool(self._of("camera_blackout"))

    @property
    def fog_visibility_m(self) -> float:
        """The visibility of the thickest fog its cameras are in (inf: clear air)."""
        return min((f.visibility_m for f in self._of("fog")), default=math.inf)

    @property
    def camera_conditions(self) -> CameraConditions:
        """What its cameras see through: of each degradation, the worst laid on it."""
        if not any(f.kind in CAMERA_KINDS for f in self.faults):
            return CLEAR
        glare = max(self._of("glare"), key=lambda f: f.intensity, default=None)
        return CameraConditions(
            fog_visibility_m=self.fog_visibility_m,
            noise_sigma_dn=max((f.sigma_dn for f in self._of("sensor_noise")), default=0.0),
            light_level=min((f.light_level for f in self._of("low_light")), default=1.0),
            glare_intensity=0.0 if glare is None else glare.intensity,
            sun_azimuth_deg=0.0 if glare is None else glare.sun_azimuth_deg,
            sun_elevation_deg=10.0 if glare is None else glare.sun_elevation_deg,
            dirt_coverage=max((f.coverage for f in self._of("dirty_lens")), default=0.0))

    @property
    def gusts(self) -> tuple[tuple[float, float | None], ...]:
        """(speed_mps, from_deg or None for the scenario's wind direction) of each gust
        on its hull, added to the scenario's wind by Environment.gust_ned."""
        return tuple((f.speed_mps, f.direction_deg) for f in self._of("gust"))

    def pod_commands(self, commands: Sequence[float]) -> list[float]:
        """What its pods do when the autopilot commands `commands`."""
        return thruster_commands_with_faults(commands, self.faults)

    def sees(self, sightings: Sequence[Sighting] | None, heading_rad: float = 0.0) -> Sequence[Sighting] | None:
        """Of what the `sensor` model sensed (neighbour records or hazards, body frame
        of a boat heading heading_rad), what its cameras still give: nothing in a
        blackout; through fog, noise or low light what lies within the range at which
        the camera path still finds a tag (heavy noise and low light also miss a share
        of those); in glare not what lies near the sun; with a dirty lens not what lies
        behind a smudge (hil_sim/sensing/degraded_sight.py)."""
        if self.blacked_out:
            return []
        conditions = self.camera_conditions
        if not sightings or conditions.clear:
            return sightings
        boat_id = self.faults[0].boat
        reach_m, found = noise_sight(conditions.noise_sigma_dn) if conditions.noise_sigma_dn else (math.inf, 1.0)
        if conditions.light_level < 1.0:
            light_reach_m, light_found = light_sight(conditions.light_level)
            reach_m, found = min(reach_m, light_reach_m), found * light_found
        if not math.isinf(conditions.fog_visibility_m):
            reach_m = min(reach_m, fog_detection_range_m(conditions.fog_visibility_m))
        sun_azimuth_rad = math.radians(conditions.sun_azimuth_deg)
        sun_elevation_rad = math.radians(conditions.sun_elevation_deg)
        seen = []
        for s in sightings:
            bearing_rad = math.atan2(s.y_stbd_m, s.x_fwd_m)
            if math.hypot(s.x_fwd_m, s.y_stbd_m) > reach_m:
                continue
            if found < 1.0 and draw("found", boat_id, s.capture_ms, _ident(s)) >= found:
                continue
            if conditions.glare_intensity and glare_blinds(
                    conditions.glare_intensity, heading_rad + bearing_rad - sun_azimuth_rad, sun_elevation_rad):
                continue
            if conditions.dirt_coverage and smudge_hides(conditions.dirt_coverage, boat_id, bearing_rad):
                continue
            seen.append(s)
        return seen


def _ident(sighting: Sighting) -> int:
    """What a sighting is of: a neighbour's id, or an obstacle's (negative)."""
    neighbour = getattr(sighting, "neighbour_id", None)
    return neighbour if neighbour is not None else -1 - int(getattr(sighting, "obstacle_id", 0))


NO_FAULTS = FaultState()


class FaultSchedule:
    """Which faults hold for a boat at an instant, and their start and end events.

    `serial_outages` (boat id -> windows of scenario time) unplug a boat's serial
    port; they have their own events, logged by the runner, so they are not faults."""

    def __init__(self, faults: Sequence[Fault], on_event: Callable[..., None] | None = None,
                 serial_outages: dict[int, list[tuple[float, float]]] | None = None):
        self.faults = tuple(faults)
        self._by_boat: dict[int, tuple[Fault, ...]] = {}
        for fault in self.faults:
            self._by_boat[fault.boat] = self._by_boat.get(fault.boat, ()) + (fault,)
        self._on = [False] * len(self.faults)
        self._index = {id(f): i for i, f in enumerate(self.faults)}
        self.on_event = on_event
        self.serial_outages = {boat: list(w) for boat, w in (serial_outages or {}).items() if w}

    def __bool__(self) -> bool:
        return bool(self.faults) or bool(self.serial_outages)

    def boat_has(self, boat_id: int, kind: str) -> bool:
        return any(f.kind == kind for f in self._by_boat.get(boat_id, ()))

    def active(self, boat_id: int, now_s: float, kind: str | None = None) -> list[Fault]:
        """The boat's faults active at now_s (of one kind, if given); logs each
        fault's start and end the first time they are seen."""
        found = []
        for fault in self._by_boat.get(boat_id, ()):
            on = fault.active(now_s)
            index = self._index[id(fault)]
            if on != self._on[index]:
                self._on[index] = on
                if self.on_event is not None:
                    self.on_event("fault_start" if on else "fault_end", now_s, **fault.describe())
            if on and (kind is None or fault.kind == kind):
                found.append(fault)
        return found

    def at(self, boat_id: int, now_s: float) -> FaultState:
        """What the boat's faults do at now_s (logging starts and ends as `active`)."""
        faults = self.active(boat_id, now_s)
        windows = self.serial_outages.get(boat_id, ())
        serial_gone = any(start <= now_s < end for start, end in windows)
        if not faults and not serial_gone:
            return NO_FAULTS
        return FaultState(tuple(faults), serial_gone)
