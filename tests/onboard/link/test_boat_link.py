"""The boat process against a real MAVLink peer in another process, over UDP.

Each test starts `python -m onboard.app` and tests/harness/mavlink_peer.py as
separate OS processes on a free port, and reads the boat's stdout and JSON log.
"""
from __future__ import annotations

import signal
import time

import pytest

from boat_harness import (free_udp_port, peer_summary, read_log, start_boat, start_peer,
                          write_config)

pytestmark = pytest.mark.timeout(60)


def _events(log, name):
    return [r for r in log if r.get("type") == "event" and r.get("event") == name]


def test_unreachable_autopilot_then_it_appears(tmp_path):
    port = free_udp_port()
    boat = start_boat(write_config(tmp_path, port))
    peer = None
    try:
        line = boat.wait_for("no heartbeat from autopilot", 8)
        assert f"no heartbeat from autopilot at udpout:127.0.0.1:{port} yet" in line
        assert "still trying" in line
        assert boat.alive()
        # The autopilot comes up later: the boat finds it and takes control.
        peer = start_peer(port)
        boat.wait_for("autopilot found", 8)
        boat.wait_for("in control: MANUAL, armed", 10)
    finally:
        rc = boat.stop(signal.SIGINT)
        if peer:
            peer.stop()
    assert rc == 0
    assert "Traceback" not in boat.stderr
    log = read_log(tmp_path / "boat.jsonl")
    assert log[0]["type"] == "start"
    assert _events(log, "no_heartbeat") and _events(log, "link_up") and _events(log, "shutdown")
    companion = peer_summary(peer)["companion"]
    # Our heartbeat: MAV_TYPE_ONBOARD_CONTROLLER (18), MAV_AUTOPILOT_INVALID (8), (1, 191), MAVLink 2
    assert companion == {"type": 18, "autopilot": 8, "sysid": 1, "compid": 191, "mavlink2": True}


def test_link_drop_is_reported_and_the_process_resumes(tmp_path):
    port = free_udp_port()
    peer = start_peer(port)
    boat = start_boat(write_config(tmp_path, port))
    try:
        boat.wait_for("in control", 10)
        peer.p.send_signal(signal.SIGUSR1)      # the peer goes silent: sends nothing, hears nothing
        peer.wait_for('"muted"', 5)
        boat.wait_for("autopilot link lost, retrying", 6)
        time.sleep(2.0)
        assert boat.alive()
        mark = boat.mark()
        peer.p.send_signal(signal.SIGUSR1)
        boat.wait_for("autopilot link regained", 8, since=mark)
        boat.wait_for("in control", 5, since=mark)
        time.sleep(1.0)                  # some ticks after the return
    finally:
        rc = boat.stop()
        peer.stop()
    assert rc == 0 and "Traceback" not in boat.stderr
    log = read_log(tmp_path / "boat.jsonl")
    lost, back = _events(log, "link_lost"), _events(log, "link_regained")
    assert len(lost) == 1 and len(back) == 1
    ticks = [r for r in log if r["type"] == "tick"]
    after = [r for r in ticks if r["wall_s"] > back[0]["wall_s"] + 0.2]
    assert after and after[-1]["in_control"] and after[-1]["link"] == "up"
    # streams were asked for again after the return: 7 SET_MESSAGE_INTERVAL each time
    summary = peer_summary(peer)
    assert summary["counts"]["COMMAND_LONG"] >= 2 * 7
    # time kept moving forward through the drop
    times = [r["t_s"] for r in ticks]
    assert times == sorted(times) and len(set(times)) == len(times)


def test_arming_refusal_is_explained_and_retried(tmp_path):
    port = free_udp_port()
    peer = start_peer(port, "--refuse-arm", "2")
    boat = start_boat(write_config(tmp_path, port))
    try:
        line = boat.wait_for("autopilot refused arm", 8)
        assert "DENIED" in line and "PreArm: Hardware safety switch" in line
        boat.wait_for("in control: MANUAL, armed", 15)
    finally:
        boat.stop()
        peer.stop()
    assert "Traceback" not in boat.stderr


@pytest.mark.parametrize("output_mode", ["steer_throttle", "guided"])
def test_lockstep_ticks_follow_autopilot_time_and_finish_the_mission(tmp_path, output_mode):
    """The peer advances its time only when the boat answers (like the simulator's
    lockstep): the boat's ticks must land on every 100 ms of *autopilot* time, one
    command per tick, much faster than wall time, and the mission must end."""
    port = free_udp_port()
    peer = start_peer(port, "--lockstep", "--current-east", "0.2", "--duration", "80")
    boat = start_boat(write_config(tmp_path, port, output_mode=output_mode))
    wall0 = time.monotonic()
    try:
        boat.wait_for("mission complete", 40)
        wall = time.monotonic() - wall0
    finally:
        boat.stop()
        peer.stop()
    assert "Traceback" not in boat.stderr
    log = read_log(tmp_path / "boat.jsonl")
    ticks = [r for r in log if r["type"] == "tick"]
    times = [round(r["t_s"] * 1000) for r in ticks]
    assert all(t % 100 == 0 for t in times)
    steps = [b - a for a, b in zip(times, times[1:])]
    assert steps.count(100) >= 0.99 * len(steps)          # no skipped boundaries
    complete_t = _events(log, "mission_complete")[0]["t_s"]
    assert complete_t > 20 and complete_t / wall > 2       # autopilot time ran faster than the wall
    summary = peer_summary(peer)
    assert summary["commands"] >= len(ticks) - 1           # one command per tick
    following = [r for r in ticks if r.get("phase") == "follow" and r["t_s"] > 15]
    assert max(abs(r["cross_track_m"]) for r in following) < 0.5


def test_autopilot_reboot_keeps_time_monotonic_and_retakes_control(tmp_path):
    port = free_udp_port()
    peer = start_peer(port, "--lockstep", "--reboot-at", "8", "--duration", "20")
    boat = start_boat(write_config(tmp_path, port))
    try:
        line = boat.wait_for("autopilot rebooted", 30)
        boat.wait_for("in control", 10, since=boat.lines.index(line))
    finally:
        boat.stop()
        peer.stop()
    log = read_log(tmp_path / "boat.jsonl")
    times = [r["t_s"] for r in log if r["type"] == "tick"]
    assert times == sorted(times) and len(set(times)) == len(times)
    assert max(times) > 9


def test_streams_the_tick_reads_come_fast_and_the_rest_at_the_monitor_rate(tmp_path):
    """A waypoint boat steers on ATTITUDE and LOCAL_POSITION_NED: those at
    stream_rate_hz (20), the logged-only streams at monitor_rate_hz (2), SYSTEM_TIME
    and SYS_STATUS at 1 Hz."""
    port = free_udp_port()
    peer = start_peer(port)
    boat = start_boat(write_config(tmp_path, port))
    try:
        boat.wait_for("in control", 10)
    finally:
        boat.stop()
        peer.stop()
    asked = {int(k): v for k, v in peer_summary(peer)["intervals_us"].items()}
    assert asked == {30: 50_000, 32: 50_000,                    # ATTITUDE, LOCAL_POSITION_NED
                     33: 500_000, 27: 500_000, 36: 500_000,     # GLOBAL_POSITION_INT, RAW_IMU, SERVO_OUTPUT_RAW
                     2: 1_000_000, 1: 1_000_000}                # SYSTEM_TIME, SYS_STATUS


def test_a_heartbeat_from_another_autopilot_is_reported_once_with_where_it_came_from(tmp_path):
    port = free_udp_port()
    peer = start_peer(port, "--sysid", "3")
    boat = start_boat(write_config(tmp_path, port))
    try:
        line = boat.wait_for("heard system 3", 8)
        boat.wait_for("no heartbeat from autopilot", 8)       # system 1 is still not there
    finally:
        rc = boat.stop(signal.SIGINT)
        peer.stop()
    assert rc == 0
    assert f"heard system 3 at 127.0.0.1:{port}; this boat's autopilot is system 1" in line
    assert sum("heard system 3" in text for text in boat.lines) == 1
    assert _events(read_log(tmp_path / "boat.jsonl"), "other_autopilot")[0]["system_id"] == 3
