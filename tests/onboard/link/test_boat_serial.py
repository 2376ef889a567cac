"""The boat process on a serial autopilot, for real: `scarab sim --serial DIR`
serves each boat's emulated autopilot on a pseudo-terminal, and the boat names
DIR/boat1 in its config as it would name /dev/ttyACM0."""
from __future__ import annotations

import math

import pytest

from boat_harness import free_udp_port, read_log, run_in_lockstep, start_boat, start_sim, write_config

pytestmark = pytest.mark.timeout(120)
LINE = {"mission.waypoints_ned_m": [[0, 0], [200, 0]]}


def _ticks(log):
    return [r for r in log if r["type"] == "tick"]


def _steered(ticks):
    return [(r["t_s"], r.get("cross_track_m"), r.get("steering_pwm_us"), r.get("throttle_pwm_us"))
            for r in ticks]


def test_the_line_over_a_serial_link_drives_as_over_udp(tmp_path):
    port = free_udp_port()
    serial = tmp_path / "tty"
    config = write_config(tmp_path, port, **LINE, **{"autopilot.url": f"serial://{serial}/boat1:115200"})
    ticks = _ticks(run_in_lockstep(config, port, 45, tmp_path / "boat.jsonl", sim_args=("--serial", str(serial))))
    assert ticks[-1]["t_s"] >= 44.0
    follow = [r for r in ticks if r.get("phase") == "follow" and r["along_track_m"] > 20]
    rms = math.sqrt(sum(r["cross_track_m"] ** 2 for r in follow) / len(follow))
    assert len(follow) > 100 and rms < 0.5, f"cross-track RMS {rms:.2f} m"
    # The same run over UDP: the lockstep makes the two links indistinguishable.
    udp = tmp_path / "udp"
    udp.mkdir()
    port = free_udp_port()
    udp_ticks = _ticks(run_in_lockstep(write_config(udp, port, **LINE), port, 45, udp / "boat.jsonl"))
    assert _steered(ticks) == _steered(udp_ticks)


def test_the_serial_device_vanishing_for_5_s_is_survived(tmp_path):
    """The simulator unplugs boat 1's serial port for 5 s of sim time at twice real
    time: the boat reports the device gone and the link lost, reopens the device
    when it returns and is in control again."""
    port = free_udp_port()
    serial = tmp_path / "tty"
    config = write_config(tmp_path, port, **LINE, **{"autopilot.url": f"serial://{serial}/boat1:115200",
                                                    "autopilot.heartbeat_timeout_s": 1.0})
    sim = start_sim(port, "--speed", "2", "--duration", "34", "--serial", str(serial),
                    "--serial-outage", "1:10:15")
    sim.wait_for("autopilot on serial", 10)
    boat = start_boat(config)
    try:
        boat.wait_for("serial device", 20)
        mark = boat.mark()
        boat.wait_for("autopilot link lost", 5)
        boat.wait_for(f"serial device {serial}/boat1 back after", 10, since=mark)
        boat.wait_for("autopilot link regained", 5, since=mark)
        boat.wait_for("in control", 10, since=mark)
        sim.p.wait(timeout=40)
    finally:
        rc = boat.stop()
        sim.stop()
    assert rc == 0 and "Traceback" not in boat.stderr
    log = read_log(tmp_path / "boat.jsonl")
    lost = [r for r in log if r.get("event") == "serial_lost"]
    assert lost and "gone" in lost[0]["message"]
    ticks = _ticks(log)
    assert ticks[-1]["t_s"] > 30 and ticks[-1]["in_control"]
    assert any(r["t_s"] > 20 and r.get("phase") == "follow" for r in ticks)
