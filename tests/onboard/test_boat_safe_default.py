"""Safe by default: the installed config, run against the emulator, changes no mode,
arms nothing and moves nothing, even when a person arms the boat; a mission's end
leaves the boat in HOLD and disarmed when the config says so."""
from __future__ import annotations

import time
from pathlib import Path

import pytest
import yaml
from pymavlink import mavutil

from boat_harness import (REPO, free_udp_port, read_log, run_in_lockstep, start_boat, start_emulator, truth_rows,
                          write_config)

pytestmark = pytest.mark.timeout(120)
INSTALLED = REPO / "onboard" / "defaults" / "boat.yaml"


def installed_config(tmp: Path, port: int) -> Path:
    """The installed file with the emulator's port: the one line a crew edits for a router."""
    data = yaml.safe_load(INSTALLED.read_text())
    data["autopilot"]["url"] = f"udpout:127.0.0.1:{port}"
    data["log"]["path"] = str(tmp / "boat.jsonl")
    path = tmp / "boat.yaml"
    path.write_text(yaml.safe_dump(data, sort_keys=False))
    return path


def person_arms_in_manual(port: int) -> None:
    """A ground station (its own system id) selects MANUAL and arms, as a person would."""
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250, source_component=190)
    try:
        gcs.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert gcs.wait_heartbeat(timeout=5) is not None
        gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                  mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 0, 0, 0, 0, 0, 0)
        gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None and hb.custom_mode == 0 and hb.base_mode & mavutil.mavlink.MAV_MODE_FLAG_SAFETY_ARMED:
                return
        raise AssertionError("the emulator did not arm in MANUAL for the ground station")
    finally:
        gcs.close()


def test_installed_config_changes_nothing_even_when_a_person_arms(tmp_path):
    port = free_udp_port()
    truth = tmp_path / "truth.jsonl"
    emulator = start_emulator(port, truth)
    boat = start_boat(installed_config(tmp_path, port))
    try:
        boat.wait_for("control: none", 10)
        boat.wait_for("autopilot found", 10)
        time.sleep(3.0)
        before = truth_rows(truth)
        person_arms_in_manual(port)
        time.sleep(3.0)
    finally:
        rc = boat.stop()
        emulator.stop()
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    # Until the person armed: the emulator's own start mode, disarmed, still.
    assert before and all(not r["armed"] and r["mode"] == before[0]["mode"] for r in before)
    # All along: no thrust, no motion (the companion hands the channels back every tick).
    rows = truth_rows(truth)
    assert rows[-1]["armed"] and rows[-1]["mode"] == "MANUAL"
    assert all(abs(r["surge_mps"]) < 1e-9 and r["north_m"] == 0.0 and r["east_m"] == 0.0 for r in rows)
    log = read_log(tmp_path / "boat.jsonl")
    events = {r["event"] for r in log if r["type"] == "event"}
    assert not events & {"set_mode", "arm", "in_control", "control_taken_over"}, events
    ticks = [r for r in log if r["type"] == "tick"]
    assert len(ticks) > 30 and all(r["rc_released"] and not r["in_control"] for r in ticks)
    start = log[0]
    assert start["mission_type"] == "idle" and start["takes_control"] is False
    assert (start["manage_mode"], start["auto_arm"]) == (False, False)


def test_mission_end_leaves_the_boat_in_hold_and_disarmed(tmp_path):
    port = free_udp_port()
    mission = {"type": "heading", "heading_deg": 0.0, "speed_mps": 0.5, "duration_s": 3.0}
    config = write_config(tmp_path, port, mission=mission, mission_end="hold_disarm")
    log = run_in_lockstep(config, port, 12, tmp_path / "boat.jsonl")
    events = [r["event"] for r in log if r["type"] == "event"]
    assert events.index("mission_complete") < events.index("standing_down") < events.index("stood_down")
    assert "control_taken_over" not in events        # our own HOLD is not a person taking over
    ticks = [r for r in log if r["type"] == "tick"]
    assert ticks[-1]["mode"] == "HOLD" and ticks[-1]["armed"] is False
    assert any(r["in_control"] for r in ticks)
    after = [r for r in ticks if r["t_s"] > ticks[-1]["t_s"] - 3]
    assert all(r["rc_released"] and not r["in_control"] for r in after)
