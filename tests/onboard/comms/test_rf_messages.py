"""The bus's key space and messages, pure: what is ours, what is foreign, what is
malformed, and that no bytes at all make decode fail any other way."""
from __future__ import annotations

import json
import random

import pytest

from onboard.comms.keys import boat_key, command_key, parse_key
from onboard.comms.schema import ForeignMessage, MessageError, decode, encode
from onboard.comms.state_message import state_body

FLEET = "lake-crew"


def _state(boat=3, **tick):
    record = {"t_s": 12.5, "mode": "MANUAL", "armed": True, "in_control": True, "link": "up",
              "mission_type": "formation", "phase": "formation", "formation_mode": "formation",
              "heading_rad": 0.5, "neighbours": [1, 2], "neighbour_body_m": [[3.0, 0.1], [-0.2, 2.9]], **tick}
    return state_body(record, boat_id=boat, name=f"boat{boat}", shape=None)


def test_keys_of_the_fleet_and_nothing_else():
    assert parse_key(FLEET, boat_key(FLEET, 7, "state")).sender == 7
    assert parse_key(FLEET, command_key(FLEET)).sender == "shore"
    for key in ("scarab/other/7/state", "scarab/lake-crew/07/state", "scarab/lake-crew/0/state",
                "scarab/lake-crew/7/telemetry", "scarab/lake-crew/shore/state", "scarab/lake-crew/7",
                "scarab/lake-crew/7/state/x", "other/lake-crew/7/state", "scarab/lake-crew/256/state"):
        assert parse_key(FLEET, key) is None, key


def test_a_message_round_trips_and_carries_its_envelope():
    payload = encode("state", FLEET, 3, 41, 1000.25, _state())
    message = decode(payload, FLEET)
    assert (message.kind, message.sender, message.seq, message.wall_s) == ("state", 3, 41, 1000.25)
    assert message.body["neighbours"] == [[1, 3.0, 0.1], [2, -0.2, 2.9]]
    # a newer minor version may add fields: ignored
    extended = json.loads(payload) | {"new_field": [1, 2, 3]}
    assert decode(json.dumps(extended).encode(), FLEET).body == message.body


@pytest.mark.parametrize("change,foreign", [
    ({"fleet": "other-crew"}, True),
    ({"v": 2}, True),
    ({"v": "1"}, False),
    ({"kind": "telemetry"}, False),
    ({"boat": 4}, False),                  # says it is from another boat than the sender
    ({"armed": "yes"}, False),
    ({"t_s": "soon"}, False),
    ({"neighbours": [[1, 2.0]]}, False),
    ({"neighbours": [[0, 2.0, 1.0]]}, False),
    ({"health": {"ticks": 1}}, False),
    ({"from": "shore"}, False),
])
def test_foreign_and_malformed_are_told_apart(change, foreign):
    message = json.loads(encode("state", FLEET, 3, 1, 0.0, _state())) | change
    with pytest.raises(ForeignMessage if foreign else MessageError):
        decode(json.dumps(message).encode(), FLEET)


def test_commands_come_from_the_shore_and_change_shape_names_its_file():
    body = {"id": "a-1", "to": "all", "command": "change_shape", "shape": "line", "gains_file": None}
    with pytest.raises(MessageError, match="change_shape"):
        encode("command", FLEET, "shore", 0, 0.0, body)
    body["gains_file"] = "line.gains.json"
    assert decode(encode("command", FLEET, "shore", 0, 0.0, body), FLEET).body["to"] == "all"
    with pytest.raises(MessageError, match="not from the shore"):
        encode("command", FLEET, 2, 0, 0.0, body)


@pytest.mark.parametrize("payload", [b"", b"\xff\xfe", b"[]", b"null", b"1e999", b'{"kind":"state","v":1,"x":NaN}',
                                     b"[" * 100000, b'{"kind": "state"', b"x" * 20000])
def test_garbage_is_malformed(payload):
    with pytest.raises(MessageError):
        decode(payload, FLEET)


def test_ten_thousand_mutated_messages_only_ever_fail_as_malformed_or_foreign():
    rng = random.Random(15)
    good = encode("state", FLEET, 3, 1, 0.0, _state())
    outcomes = {"ok": 0, "malformed": 0, "foreign": 0}
    for _ in range(10_000):
        data = bytearray(good)
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(data))
            op = rng.random()
            if op < 0.4:
                data[i] = rng.randrange(256)
            elif op < 0.7:
                del data[i:i + rng.randint(1, 20)]
            else:
                data[i:i] = bytes(rng.choice(b'{}[]",:0123456789.-eE truefalsn\\') for _ in range(rng.randint(1, 6)))
        try:
            decode(bytes(data), FLEET)
            outcomes["ok"] += 1
        except ForeignMessage:
            outcomes["foreign"] += 1
        except MessageError:
            outcomes["malformed"] += 1
    assert outcomes["malformed"] > 5000 and sum(outcomes.values()) == 10_000
