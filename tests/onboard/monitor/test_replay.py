"""A field run's logs replayed: each boat's log from its last start, on the boats'
computers' wall clock, the states they would have sent, the swarm state and
shape changes followed; bad input is a one-line error."""
from __future__ import annotations

import json

import pytest

from onboard.monitor.replay import Replay, ReplayError
from onboard.monitor.shapes import ShapeBook
from onboard.monitor.sources import ReplaySource


def _log(path, boat, wall0, ticks, events=(), restarts=False):
    lines = []
    if restarts:
        lines.append({"type": "start", "boat_id": boat, "name": f"old{boat}", "shape": "x-5"})
        lines.append({"type": "tick", "t_s": 1.0, "wall_s": wall0 - 500, "mode": "MANUAL"})
    lines.append({"type": "start", "boat_id": boat, "name": f"boat{boat}", "shape": "raft-2x3", "wall_s": wall0})
    for k in range(ticks):
        # the autopilots booted at different times: t_s disagrees between boats, wall_s does not
        lines.append({"type": "tick", "t_s": 100.0 * boat + 0.1 * k, "wall_s": wall0 + 0.1 * k, "tick": k + 1,
                      "mode": "MANUAL", "armed": True, "in_control": True, "link": "up", "ready": True,
                      "mission_type": "formation", "phase": "formation", "heading_rad": 0.0,
                      "neighbours": [3 - boat], "neighbour_body_m": [[3.0, 0.0]], "throttle": 0.3,
                      "swarm": "held" if 20 <= k < 30 else "running"})
    lines += list(events)
    path.write_text("\n".join(json.dumps(r) for r in lines) + "\n{\"type\": \"tick\", \"t_s\"")   # a torn last line


def test_a_field_run_plays_on_the_wall_clock_from_each_logs_last_start(tmp_path):
    _log(tmp_path / "a.jsonl", 1, 5000.0, 50, restarts=True)
    _log(tmp_path / "b.jsonl", 2, 5000.05, 50,
         events=[{"type": "event", "event": "shape_changed", "wall_s": 5003.0, "shape": "x-5", "gains_file": None}])
    replay = Replay([tmp_path / "a.jsonl", tmp_path / "b.jsonl"], ShapeBook())
    assert not replay.simulated and replay.t0 == 0.0 and replay.t1 == pytest.approx(4.95)
    states = replay.states_at(2.5)
    assert {b: s["name"] for b, (s, _) in states.items()} == {1: "boat1", 2: "boat2"}
    assert states[1][0]["held"] and states[1][0]["throttle"] == 0.3
    assert states[1][0]["shape"] == "raft-2x3" and states[2][0]["shape"] == "raft-2x3"
    assert replay.states_at(3.5)[2][0]["shape"] == "x-5"            # after its shape_changed
    assert not replay.states_at(3.5)[1][0]["held"]
    assert 0.0 not in [s for s in replay.states_at(0.02)] and list(replay.states_at(0.02)) == [1]
    page = ReplaySource(replay).view(2.5)
    assert page["source"] == "replay" and [b["id"] for b in page["boats"]] == [1, 2]
    assert all(b["x_m"] is not None for b in page["boats"])          # placed from what they see of each other
    assert page["boats"][0]["level"] == "warn" and "held" in page["boats"][0]["trouble"]
    with pytest.raises(PermissionError):
        ReplaySource(replay).command({"command": "hold"})


@pytest.mark.parametrize("make,message", [
    (lambda d: None, "no boat logs"),
    (lambda d: (d / "boat-1.jsonl").write_text('{"type": "tick"}\n'), r"not a boat log \(no start record\)"),
    (lambda d: (d / "boat-1.jsonl").write_text('{"type": "start", "boat_id": 1}\n'), "no control ticks"),
])
def test_what_cannot_be_replayed_says_why(tmp_path, make, message):
    make(tmp_path)
    with pytest.raises(ReplayError, match=message):
        Replay([tmp_path], ShapeBook())
    with pytest.raises(ReplayError, match="no such file"):
        Replay([tmp_path / "missing"], ShapeBook())
