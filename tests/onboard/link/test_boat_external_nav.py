"""ExternalNav end to end: the dock boat (GPS off) sends its own pose to the emulated
autopilot (firmware_params/bay-field.extnav.parm, autopilot.external_nav); the
autopilot's LOCAL_POSITION_NED follows the simulator's truth and it accepts GUIDED.
Without ExternalNav the same autopilot refuses GUIDED, as Rover does. Real
processes: `scarab sim` in lockstep, `scarab boat`, and a ground station here
(pymavlink over UDP on the autopilot's port)."""
from __future__ import annotations

import json
import math
import statistics
import threading
import time
from pathlib import Path

import pytest
import yaml
from pymavlink import mavutil

from boat_harness import free_udp_port, read_log, start_boat, start_sim
from hil_sim.scenario import load_scenario
from hil_sim.swarm import boat_config_for

pytestmark = pytest.mark.timeout(240)
DATA = Path(__file__).resolve().parents[2] / "data"
GUIDED = 15


class GroundStation(threading.Thread):
    """System 255 on the autopilot's UDP port: records the autopilot's position and
    texts, and asks for GUIDED once the autopilot's clock passes `guided_at_s`."""

    def __init__(self, port: int, guided_at_s: float):
        super().__init__(daemon=True)
        self.conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=255,
                                               source_component=190, dialect="ardupilotmega")
        self.guided_at_s = guided_at_s
        self.positions: list[tuple[int, float, float]] = []
        self.texts: list[str] = []
        self.origins: list[tuple[int, int]] = []
        self.guided_ack: int | None = None
        self.stop = threading.Event()

    def run(self) -> None:
        last_hb = 0.0
        asked = False
        while not self.stop.is_set():
            if time.monotonic() - last_hb > 0.5:
                last_hb = time.monotonic()
                self.conn.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_GCS, mavutil.mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0)
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None or msg.get_srcSystem() != 1:
                continue
            kind = msg.get_type()
            if kind == "LOCAL_POSITION_NED":
                self.positions.append((msg.time_boot_ms, msg.x, msg.y))
            elif kind == "STATUSTEXT":
                self.texts.append(msg.text)
            elif kind == "GPS_GLOBAL_ORIGIN":
                self.origins.append((msg.latitude, msg.longitude))
            elif kind == "ATTITUDE" and not asked and msg.time_boot_ms >= self.guided_at_s * 1000:
                asked = True
                self.conn.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                                mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED,
                                                0, 0, 0, 0, 0)
            elif kind == "COMMAND_ACK" and msg.command == mavutil.mavlink.MAV_CMD_DO_SET_MODE:
                self.guided_ack = msg.result


def _run(tmp: Path, scenario_file: Path, duration_s: float, guided_at_s: float):
    port = free_udp_port()
    scenario = load_scenario(str(scenario_file))
    config = boat_config_for(scenario, 0, tmp, port, None)
    (tmp / "boat.yaml").write_text(yaml.safe_dump(config))
    sim = start_sim(port, "--speed", "max", "--duration", f"{duration_s:g}", "--out", str(tmp / "sim"),
                    scenario=str(scenario_file))
    gcs = GroundStation(port, guided_at_s)
    gcs.start()
    boat = start_boat(tmp / "boat.yaml")
    try:
        sim.p.wait(timeout=200)
    finally:
        rc = boat.stop()
        sim.stop()
        gcs.stop.set()
        gcs.join(timeout=2)
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    assert sim.p.returncode == 0, sim.stderr
    truth = [json.loads(line) for line in (tmp / "sim" / "sim.jsonl").read_text().splitlines()]
    truth = {round(r["t"] * 1000): r for r in truth if r.get("boat") == 1}
    return gcs, truth, read_log(tmp / "boat-1.jsonl"), boat


def test_the_autopilot_positions_itself_from_the_boat_and_accepts_guided(tmp_path):
    # the first cube fix comes at once (the aft camera sees the cube): ten seconds of
    # approach give the position a hundred poses to follow before GUIDED is asked for
    gcs, truth, log, boat = _run(tmp_path, DATA / "dock-short-extnav.yaml", 12, 10)
    assert log[0].get("external_nav") is True
    ticks = [r for r in log if r["type"] == "tick"]
    first_fix_s = min(t["t_s"] for t in ticks if t["est_north_m"] is not None)
    # No position before the boat's first cube fix, then the autopilot's own estimate follows it.
    assert all(ms / 1000 > first_fix_s for ms, _, _ in gcs.positions)
    errors = [math.hypot(x - truth[ms]["north_m"], y - truth[ms]["east_m"])
              for ms, x, y in gcs.positions if ms in truth]
    assert len(errors) > 20, gcs.positions
    assert statistics.median(errors) < 0.3 and max(errors) < 0.8, errors
    assert "EKF3 IMU0 is using external nav data" in gcs.texts
    assert gcs.guided_ack == mavutil.mavlink.MAV_RESULT_ACCEPTED, gcs.texts
    assert gcs.origins[0] == (327060000, -971895000)      # autopilot.ekf_origin_deg became its origin
    shutdown = [r for r in log if r.get("event") == "shutdown"][-1]
    assert shutdown["external_nav_sent"] > 100


def test_without_external_nav_guided_is_refused_as_rover_does(tmp_path):
    gcs, _, log, boat = _run(tmp_path, DATA / "dock-short.yaml", 4, 2)     # armed at 1 s
    assert "external_nav" not in log[0]
    assert any(t["armed"] for t in log if t["type"] == "tick")      # armed in MANUAL, searching
    assert gcs.positions == []                                      # no position estimate at all
    assert gcs.guided_ack == mavutil.mavlink.MAV_RESULT_FAILED
    assert "Flight mode change failed" in gcs.texts
