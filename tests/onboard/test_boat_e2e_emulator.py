"""End to end: the boat process against the real simulator (`scarab sim`, the
ArduPilot-Rover emulator and the hydrodynamics) as separate processes over UDP."""
from __future__ import annotations

import math

import pytest

from boat_harness import free_udp_port, read_log, run_in_lockstep, start_boat, start_sim, write_config

pytestmark = pytest.mark.timeout(120)


def _ticks(log):
    return [r for r in log if r["type"] == "tick"]


@pytest.mark.parametrize("output_mode", ["steer_throttle", "guided"])
def test_line_in_lockstep_against_the_emulator(tmp_path, output_mode):
    port = free_udp_port()
    config = write_config(tmp_path, port, output_mode=output_mode,
                          **{"mission.waypoints_ned_m": [[0, 0], [200, 0]]})
    ticks = _ticks(run_in_lockstep(config, port, 45, tmp_path / "boat.jsonl"))
    wanted = "MANUAL" if output_mode == "steer_throttle" else "GUIDED"
    assert any(r["in_control"] and r["mode"] == wanted and r["armed"] for r in ticks)
    times = [round(r["t_s"] * 1000) for r in ticks]
    assert times[-1] >= 44_000
    steps = [b - a for a, b in zip(times, times[1:])]
    assert steps.count(100) >= 0.99 * len(steps), "the tick must follow every 100 ms of autopilot time"
    follow = [r for r in ticks if r.get("phase") == "follow" and r["along_track_m"] > 20]
    assert len(follow) > 100
    rms = math.sqrt(sum(r["cross_track_m"] ** 2 for r in follow) / len(follow))
    # wind 5 m/s and current 0.3 m/s across the track (scenario `line`)
    assert rms < 0.5, f"cross-track RMS {rms:.2f} m"


@pytest.mark.slow
def test_link_outage_against_the_emulator_is_survived(tmp_path):
    """The simulator drops all of boat 1's MAVLink for 16 s of sim time at 4x real
    time (4 s wall, longer than heartbeat_timeout_s): the boat logs the loss, keeps
    running, and takes control again when the link returns."""
    port = free_udp_port()
    sim = start_sim(port, "--speed", "4", "--duration", "48", "--link-outage", "1:12:28")
    boat = start_boat(write_config(tmp_path, port, **{"autopilot.heartbeat_timeout_s": 2.0,
                                                     "mission.waypoints_ned_m": [[0, 0], [200, 0]]}))
    try:
        boat.wait_for("autopilot link lost, retrying", 20)
        assert boat.alive()
        mark = boat.mark()
        boat.wait_for("autopilot link regained", 20, since=mark)
        boat.wait_for("in control", 10, since=mark)
        sim.p.wait(timeout=30)
    finally:
        rc = boat.stop()
        sim.stop()
    assert rc == 0 and "Traceback" not in boat.stderr
    ticks = _ticks(read_log(tmp_path / "boat.jsonl"))
    assert ticks[-1]["t_s"] > 40 and ticks[-1]["in_control"]
    assert any(r["t_s"] > 30 and r.get("phase") == "follow" for r in ticks)
