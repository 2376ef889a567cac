"""The bus's messages: JSON objects with a kind and a version, checked field by
field on the way in (docs/rf.md, "Messages"). Pure.

Every message has the envelope

    kind    "state" | "ack" | "notice" | "command"
    v       the schema's major version (SCHEMA_VERSION); another major is foreign
    fleet   the sender's fleet (must be the receiver's, or it is foreign)
    from    the sender: a boat id (1..255) or "shore"
    seq     the sender's message counter (>= 0)
    wall_s  the sender's wall clock at sending (advisory: boats' clocks need not agree)

and the fields of its kind (FIELDS below). Unknown fields are ignored, so a
newer minor version can add fields; a missing or mistyped field, a message that
is not a JSON object, too long, or with NaN in it is malformed. `decode` raises
MessageError (malformed) or ForeignMessage (well-formed but not ours); the
receiver counts and drops both, whatever the bytes were.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any, Callable

SCHEMA_VERSION = 1
MAX_MESSAGE_BYTES = 16384
KINDS = ("state", "ack", "notice", "command")
COMMANDS = ("hold", "resume", "change_shape", "return")
ACK_RESULTS = ("accepted", "refused")
NOTICES = ("unit_disabled",)


class MessageError(ValueError):
    """Malformed: not a message of this schema."""


class ForeignMessage(ValueError):
    """Well-formed, but for another fleet, another schema version or another key."""


# --------------------------------------------------------------------------- field checks
def _fail(what: str) -> MessageError:
    return MessageError(what)


def _number(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def number(value: Any) -> float:
    if not _number(value):
        raise _fail(f"expected a number, got {type(value).__name__}")
    return float(value)


def optional(check: Callable[[Any], Any]) -> Callable[[Any], Any]:
    def read(value: Any) -> Any:
        return None if value is None else check(value)
    return read


def integer(lo: int, hi: int) -> Callable[[Any], int]:
    def read(value: Any) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or not lo <= value <= hi:
            raise _fail(f"expected an integer in {lo}..{hi}")
        return value
    return read


def boolean(value: Any) -> bool:
    if not isinstance(value, bool):
        raise _fail("expected true or false")
    return value


def text(max_len: int = 200) -> Callable[[Any], str]:
    def read(value: Any) -> str:
        if not isinstance(value, str) or len(value) > max_len:
            raise _fail(f"expected a string of at most {max_len} characters")
        return value
    return read


def one_of(choices: tuple[str, ...]) -> Callable[[Any], str]:
    def read(value: Any) -> str:
        if value not in choices:
            raise _fail(f"expected one of {', '.join(choices)}")
        return value
    return read


def numbers(n: int) -> Callable[[Any], list[float]]:
    def read(value: Any) -> list[float]:
        if not isinstance(value, list) or len(value) != n:
            raise _fail(f"expected a list of {n} numbers")
        return [number(v) for v in value]
    return read


def list_of(check: Callable[[Any], Any], max_items: int) -> Callable[[Any], list]:
    def read(value: Any) -> list:
        if not isinstance(value, list) or len(value) > max_items:
            raise _fail(f"expected a list of at most {max_items} items")
        return [check(v) for v in value]
    return read


def record(fields: dict[str, Callable[[Any], Any]]) -> Callable[[Any], dict]:
    """A JSON object with these fields, each required (None allowed where the check
    is optional(...)); other fields are left out."""
    def read(value: Any) -> dict:
        if not isinstance(value, dict):
            raise _fail("expected an object")
        out = {}
        for name, check in fields.items():
            if name not in value:
                raise _fail(f"{name}: missing")
            try:
                out[name] = check(value[name])
            except MessageError as exc:
                raise _fail(f"{name}: {exc}") from None
        return out
    return read


def _neighbour(value: Any) -> list:
    """[id, x_fwd_m, y_stbd_m]: a neighbour in the sender's body frame."""
    if not isinstance(value, list) or len(value) != 3:
        raise _fail("expected [id, x_fwd_m, y_stbd_m]")
    return [integer(1, 255)(value[0]), number(value[1]), number(value[2])]


def _targets(value: Any) -> str | list[int]:
    if value == "all":
        return value
    return list_of(integer(1, 255), 255)(value)


BOAT_ID = integer(1, 255)
ESTIMATE = record({"north_m": number, "east_m": number, "heading_rad": optional(number),
                   "cov_m2": optional(numbers(3))})
BATTERY = record({"voltage_v": optional(number), "remaining_pct": optional(integer(0, 100))})
HEALTH = record({"ticks": integer(0, 2 ** 53), "skipped_ticks": integer(0, 2 ** 53),
                 "perception": optional(text(20)), "bus_dropped": integer(0, 2 ** 53),
                 "errors": integer(0, 2 ** 53)})

FIELDS: dict[str, dict[str, Callable[[Any], Any]]] = {
    "state": {
        "boat": BOAT_ID, "name": text(64), "t_s": optional(number),
        "mode": text(20), "armed": optional(boolean), "in_control": boolean, "link": text(20),
        "mission": text(32), "phase": optional(text(32)), "detail": optional(text(32)),
        "complete": optional(boolean), "held": boolean, "returning": boolean,
        "heading_rad": optional(number), "estimate": optional(ESTIMATE),
        "neighbours": list_of(_neighbour, 255), "shape": optional(text(64)),
        "formation_error_m": optional(number), "battery": BATTERY, "health": HEALTH,
        "steering": optional(number), "throttle": optional(number),
    },
    "command": {
        "id": text(64), "to": _targets, "command": one_of(COMMANDS),
        "shape": optional(text(64)), "gains_file": optional(text(256)),
    },
    "ack": {
        "boat": BOAT_ID, "id": text(64), "command": text(20), "result": one_of(ACK_RESULTS),
        "reason": optional(text(300)), "t_s": optional(number),
    },
    "notice": {
        "boat": BOAT_ID, "notice": one_of(NOTICES), "unit": BOAT_ID, "disabled": boolean,
        "reason": text(300), "t_s": optional(number),
    },
}


@dataclass(frozen=True, slots=True)
class Message:
    kind: str
    fleet: str
    sender: int | str          # boat id or "shore"
    seq: int
    wall_s: float
    body: dict[str, Any]       # the kind's fields, checked


def _no_constants(name: str) -> float:
    raise MessageError(f"{name} is not a number")


def encode(kind: str, fleet: str, sender: int | str, seq: int, wall_s: float, body: dict[str, Any]) -> bytes:
    """A message as bytes on the bus. The body is checked as a receiver would, so a
    boat never sends what its peers must drop."""
    message = {"kind": kind, "v": SCHEMA_VERSION, "fleet": fleet, "from": sender, "seq": seq,
               "wall_s": round(wall_s, 3), **body}
    payload = json.dumps(message, separators=(",", ":"), allow_nan=False).encode("utf-8")
    decode(payload, fleet)
    return payload


def _sender(value: Any) -> int | str:
    if value == "shore":
        return value
    return BOAT_ID(value)


def decode(payload: bytes, fleet: str) -> Message:
    """Bytes from the bus -> a checked Message of our fleet (module doc)."""
    if len(payload) > MAX_MESSAGE_BYTES:
        raise MessageError(f"{len(payload)} bytes, more than {MAX_MESSAGE_BYTES}")
    try:
        data = json.loads(payload.decode("utf-8"), parse_constant=_no_constants)
    except (UnicodeDecodeError, json.JSONDecodeError, RecursionError) as exc:
        raise MessageError(f"not JSON ({type(exc).__name__})") from None
    if not isinstance(data, dict):
        raise MessageError("not a JSON object")
    kind = data.get("kind")
    if kind not in KINDS:
        raise MessageError(f"unknown kind {str(kind)[:20]!r}")
    version = data.get("v")
    if isinstance(version, bool) or not isinstance(version, int):
        raise MessageError("v: expected an integer")
    if version != SCHEMA_VERSION:
        raise ForeignMessage(f"schema version {version}, not {SCHEMA_VERSION}")
    if not isinstance(data.get("fleet"), str):
        raise MessageError("fleet: expected a string")
    if data["fleet"] != fleet:
        raise ForeignMessage(f"fleet {data['fleet'][:32]!r}, not {fleet!r}")
    envelope = record({"from": _sender, "seq": integer(0, 2 ** 53), "wall_s": number})(data)
    body = record(FIELDS[kind])(data)
    if kind == "command" and envelope["from"] != "shore":
        raise MessageError("command: not from the shore")
    if kind != "command" and body["boat"] != envelope["from"]:
        raise MessageError("boat: not the sender")
    if kind == "command" and body["command"] == "change_shape" and not (body["shape"] and body["gains_file"]):
        raise MessageError("change_shape: needs shape and gains_file")
    return Message(kind, data["fleet"], envelope["from"], envelope["seq"], envelope["wall_s"], body)
