"""Three simulated boats on the Zenoh bus (loopback, explicit endpoints, no
scouting) and a shore on it: they hear each other, obey the swarm commands of
their own fleet and only theirs, answer each with an ack, survive 10,000
malformed messages, and carry on when the shore goes quiet.

The triangle scenario has no GPS (so `return` is refused: RTL needs a position)
and runs at twice real time; the thrust is read from the simulator's truth."""
from __future__ import annotations

import random
import time

import pytest
import yaml

from boat_formation_helpers import TRIANGLE_SCENARIO
from onboard.comms.config import RfConfig, load_rf_file
from onboard.comms.keys import boat_key, command_key
from onboard.comms.schema import MessageError, decode, encode
from onboard.monitor.shore_link import ShoreLink
from rf_harness import REPO, boat_pids, free_port_block, read_jsonl, start_swarm, stop, wait_until

pytestmark = pytest.mark.timeout(240)
BOATS = (1, 2, 3)
WIDE_SHAPE = REPO / "tests" / "data" / "triangle-wide.yaml"


@pytest.fixture(scope="module")
def swarm(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("rf-boats")
    scenario = yaml.safe_load(TRIANGLE_SCENARIO.read_text())
    scenario.pop("end", None)                  # run for --duration, not to convergence
    scenario["fleet"]["shape"] = str(REPO / "tests" / "data" / "triangle.yaml")
    path = tmp / "triangle-rf.yaml"
    path.write_text(yaml.safe_dump(scenario))
    out = tmp / "run"
    out.mkdir()
    from onboard.formation.gain_design import design_gains
    from onboard.formation.gains_file import save_gains
    from onboard.formation.shapes import load_shape
    save_gains(out / "wide.gains.json", design_gains(load_shape(WIDE_SHAPE)))  # beside the run's gains.json
    base = free_port_block(len(BOATS))
    process = start_swarm(path, out, base, "--rf", "--speed", "2", "--duration", "400")
    shore = None
    try:
        wait_until(lambda: (out / "shore-rf.yaml").exists(), 30, "shore-rf.yaml")
        shore = ShoreLink(load_rf_file(out / "shore-rf.yaml"))
        shore.open()
        wait_until(lambda: all(b in shore.snapshot()[0] and shore.snapshot()[0][b][0]["in_control"]
                               for b in BOATS), 60, "every boat's state, in control")
        yield {"out": out, "shore": shore, "base": base, "process": process}
    finally:
        if shore is not None:
            shore.close()
        stop(process)


def _acks(shore: ShoreLink, sent, n=len(BOATS), timeout=5.0) -> dict[int, dict]:
    def got():
        commands = {c.id: c for c in shore.snapshot()[1]}
        acks = commands[sent.id].acks
        return acks if len(acks) >= n else None
    return wait_until(got, timeout, f"{n} acks of {sent.command}")


def _sim_steps(out, since_t: float) -> list[dict]:
    return [r for r in read_jsonl(out / "sim.jsonl") if "thrusters" in r and r["t"] >= since_t]


def _latest_ticks(out) -> dict[int, dict]:
    return {b: [r for r in read_jsonl(out / f"boat-{b}.jsonl") if r.get("type") == "tick"][-1] for b in BOATS}


def _controlled_ticks(out, boat) -> list[dict]:
    return [r for r in read_jsonl(out / f"boat-{boat}.jsonl") if r.get("type") == "tick" and r["in_control"]]


def test_boats_see_each_others_state_within_half_a_second(swarm):
    """From the first tick in control on, every tick's newest news of every peer
    is at most 0.5 s old (the state goes out at 4 Hz)."""
    out = swarm["out"]
    wait_until(lambda: all(len(_controlled_ticks(out, b)) >= 50 for b in BOATS), 30, "50 ticks in control")
    for boat in BOATS:
        for tick in _controlled_ticks(out, boat):
            ages = dict(tick["rf_peer_age_s"])
            assert set(ages) == set(BOATS) - {boat}, tick
            assert max(ages.values()) <= 0.5, tick
    states = swarm["shore"].snapshot()[0]
    assert {b: states[b][0]["mission"] for b in BOATS} == {b: "formation" for b in BOATS}
    assert all(states[b][0]["shape"] == "triangle" for b in BOATS)


def test_hold_stops_every_boat_and_resume_starts_them(swarm):
    shore, out = swarm["shore"], swarm["out"]
    sent = shore.send("hold")
    acks = _acks(shore, sent)
    assert {b: a["result"] for b, a in acks.items()} == {b: "accepted" for b in BOATS}
    held_at = max(a["t_s"] for a in acks.values())
    wait_until(lambda: _sim_steps(out, held_at + 2.0), 10, "two sim seconds after the hold")
    steps = _sim_steps(out, held_at + 1.0)
    assert steps and all(abs(c) < 1e-3 for s in steps for c in s["thrusters"]), steps[:6]
    assert all(t["swarm"] == "held" and t["ready"] is False for t in _latest_ticks(out).values())
    assert all(s[0]["held"] for s in shore.snapshot()[0].values())

    sent = shore.send("resume")
    acks = _acks(shore, sent)
    assert {a["result"] for a in acks.values()} == {"accepted"}
    resumed_at = max(a["t_s"] for a in acks.values())
    wait_until(lambda: _sim_steps(out, resumed_at + 2.0), 10, "two sim seconds after the resume")
    assert any(abs(c) > 0.01 for s in _sim_steps(out, resumed_at) for c in s["thrusters"])
    assert all(t["swarm"] == "running" for t in _latest_ticks(out).values())


def test_another_fleets_commands_are_never_obeyed(swarm):
    shore, out = swarm["shore"], swarm["out"]
    assert {a["result"] for a in _acks(shore, shore.send("hold")).values()} == {"accepted"}
    mine = load_rf_file(out / "shore-rf.yaml")
    neighbours = ShoreLink(RfConfig(allowed=True, fleet="next-crew", connect=mine.connect,
                                    multicast_scouting=False))
    neighbours.open()
    try:
        sent = neighbours.send("resume")             # on the neighbouring crew's own keys: never arrives
        body = {"id": "x-1", "to": "all", "command": "resume", "shape": None, "gains_file": None}
        # on our key, but saying it is from the other fleet: foreign, dropped
        shore.bus.put_raw(command_key(mine.fleet), encode("command", "next-crew", "shore", 0, time.time(), body))
        time.sleep(1.5)
        assert neighbours.snapshot()[1][0].acks == {} and sent.acks == {}
        assert all(t["swarm"] == "held" for t in _latest_ticks(out).values())
    finally:
        neighbours.close()
    assert {a["result"] for a in _acks(shore, shore.send("resume")).values()} == {"accepted"}


def test_return_without_gps_and_bad_shape_changes_are_refused_with_a_reason(swarm):
    shore = swarm["shore"]
    acks = _acks(shore, shore.send("return"))
    assert {a["result"] for a in acks.values()} == {"refused"}
    assert all("no position estimate" in a["reason"] for a in acks.values())
    acks = _acks(shore, shore.send("change_shape", shape="triangle-wide", gains_file="../wide.gains.json"))
    assert all(a["result"] == "refused" and "file name beside" in a["reason"] for a in acks.values())
    acks = _acks(shore, shore.send("change_shape", shape="line", gains_file="wide.gains.json"))
    assert all(a["result"] == "refused" and "not 'line'" in a["reason"] for a in acks.values())
    acks = _acks(shore, shore.send("change_shape", to=[2], shape="triangle-wide", gains_file="wide.gains.json"), n=1)
    assert set(acks) == {2} and acks[2]["result"] == "accepted"
    wait_until(lambda: shore.snapshot()[0][2][0]["shape"] == "triangle-wide", 5, "boat 2 on the new shape")
    assert shore.snapshot()[0][1][0]["shape"] == "triangle"
    acks = _acks(shore, shore.send("change_shape", shape="triangle-wide", gains_file="wide.gains.json"))
    assert {a["result"] for a in acks.values()} == {"accepted"}


def _malformed_messages(fleet: str, n: int, rng: random.Random) -> list[tuple[str, bytes]]:
    """n messages on the fleet's keys that no receiver may accept."""
    good_command = encode("command", fleet, "shore", 1, 0.0, {"id": "fz", "to": "all", "command": "hold",
                                                            "shape": None, "gains_file": None})
    keys = [command_key(fleet), boat_key(fleet, 9, "state"), boat_key(fleet, 8, "notice"),
            f"scarab/{fleet}/shore/state", f"scarab/{fleet}/7/telemetry"]
    out: list[tuple[str, bytes]] = []
    while len(out) < n:
        choice = rng.random()
        if choice < 0.3:
            payload = bytes(rng.randrange(256) for _ in range(rng.randint(0, 80)))
        else:
            data = bytearray(good_command)
            for _ in range(rng.randint(1, 6)):
                i = rng.randrange(len(data))
                data[i:i + rng.randint(0, 3)] = bytes(rng.choice(b'{}[]",:0123456789-.etrufalsn') for _ in
                                                      range(rng.randint(0, 3)))
            payload = bytes(data)
        key = rng.choice(keys)
        try:
            decode(payload, fleet)
            if key == command_key(fleet):
                continue                          # a valid command after all: not malformed
        except (MessageError, ValueError):
            pass
        out.append((key, payload))
    return out


def test_ten_thousand_malformed_messages_crash_no_boat(swarm):
    shore, out = swarm["shore"], swarm["out"]
    messages = _malformed_messages(shore.fleet, 10_000, random.Random(15))
    ticks_before = {b: t["tick"] for b, t in _latest_ticks(out).items()}
    for i, (key, payload) in enumerate(messages):
        shore.bus.put_raw(key, payload)
        if i % 500 == 499:
            time.sleep(0.05)          # bounded: 10,000 messages in about a second or two
    time.sleep(1.0)
    assert len(boat_pids(swarm["process"].pid)) == len(BOATS)
    after = _latest_ticks(out)
    assert all(after[b]["tick"] > ticks_before[b] and after[b]["in_control"] for b in BOATS)
    # still listening to its shore
    assert {a["result"] for a in _acks(shore, shore.send("hold")).values()} == {"accepted"}
    assert {a["result"] for a in _acks(shore, shore.send("resume")).values()} == {"accepted"}


def test_a_boat_that_stops_hearing_the_shore_carries_on(swarm):
    shore, out = swarm["shore"], swarm["out"]
    shore.close()
    time.sleep(3.0)
    ticks = _latest_ticks(out)
    assert all(t["in_control"] and t["ready"] and t["swarm"] == "running" for t in ticks.values()), ticks
    stop(swarm["process"])
    for boat in BOATS:
        shutdown = [r for r in read_jsonl(out / f"boat-{boat}.jsonl") if r.get("event") == "shutdown"][-1]
        dropped = shutdown["rf_malformed"] + shutdown["rf_foreign"] + shutdown["rf_overflowed"]
        assert dropped >= 10_000, shutdown
        assert shutdown["rf_commands"] >= 10
        assert not [r for r in read_jsonl(out / f"boat-{boat}.jsonl") if r.get("event") in ("error", "crash")]
