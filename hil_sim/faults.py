"""Faults the simulator injects: what breaks, on which boat, over which window of
scenario time.

A fault comes from the scenario file (`faults:`, a list of mappings) or from the
command line (`--fault KIND:BOAT:START_S:END_S[:KEY=VALUE,...]`); both are read by
`fault_from_mapping`, so they take the same keys and give the same one-line
errors. The runner asks `FaultSchedule` what is active for a boat at an instant
and logs each fault's start and end as events (docs/faults.md).

Kinds:
  link_drop        every MAVLink byte between the boat and its autopilot is lost
  gps_loss         the autopilot's GPS gives no fix (SITL's SIM_GPS_DISABLE)
  camera_blackout  the boat's cameras see nothing: no frames leave its rig (camera
                   fidelity), its neighbour records are empty (sensor fidelity)
  fog              the boat's cameras see through fog of `visibility_m` (the renderer's
                   Koschmieder fog; the sensor model's calibrated detection range)
  thruster         pod `pod` (1 = the first thruster of the boat model) is `dead`
                   (no thrust), `stuck` at command `value`, or `weak` (thrust times
                   `value`)
  disable          the bay is out of service for good: its process stops (the swarm
                   launcher kills it and does not start it again) and nothing reaches
                   its autopilot any more, whose failsafe stops the pods; the hull
                   drifts with wind and current. It has no end.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Sequence

KINDS = ("link_drop", "gps_loss", "thruster", "camera_blackout", "fog", "disable")
# Kinds that cut every MAVLink byte between the boat process and its autopilot.
LINK_CUT_KINDS = ("link_drop", "disable")
THRUSTER_MODES = ("dead", "stuck", "weak")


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
    unknown = sorted(set(data) - known)
    if unknown:
        raise FaultError(f"{_at(where, unknown[0])}: unknown key for a {kind} fault (typo?); "
                         f"known keys: {', '.join(sorted(known))}")
    return fault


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


def faults_from_list(data: Any, boat_ids: Iterable[int], where: str = "faults") -> tuple[Fault, ...]:
    """The scenario's `faults:` list, every boat id checked against the scenario's."""
    if data is None:
        return ()
    if not isinstance(data, list):
        raise FaultError(f"{where}: expected a list of faults, got {type(data).__name__}")
    faults = tuple(fault_from_mapping(entry, f"{where}[{i}]") for i, entry in enumerate(data))
    check_boats(faults, boat_ids, where)
    return faults


def check_boats(faults: Sequence[Fault], boat_ids: Iterable[int], where: str = "fault") -> None:
    ids = set(boat_ids)
    for fault in faults:
        if fault.boat not in ids:
            raise FaultError(f"{where}: boat {fault.boat} is not in the scenario (boats "
                             f"{', '.join(map(str, sorted(ids)))})")


def thruster_commands_with_faults(commands: Sequence[float], faults: Sequence[Fault]) -> list[float]:
    """What the pods do when the autopilot commands `commands` in [-1, 1] and these
    thruster faults hold; a pod the boat does not have is ignored."""
    out = list(commands)
    for fault in faults:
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


class FaultSchedule:
    """Which faults hold for a boat at an instant, and their start and end events."""

    def __init__(self, faults: Sequence[Fault], on_event: Callable[..., None] | None = None):
        self.faults = tuple(faults)
        self._by_boat: dict[int, tuple[Fault, ...]] = {}
        for fault in self.faults:
            self._by_boat[fault.boat] = self._by_boat.get(fault.boat, ()) + (fault,)
        self._on = [False] * len(self.faults)
        self._index = {id(f): i for i, f in enumerate(self.faults)}
        self.on_event = on_event

    def __bool__(self) -> bool:
        return bool(self.faults)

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
