"""Hostile input at the emulated autopilot: NaN and infinite command parameters,
NaN and absurd message intervals, non-finite guided targets, and one-shot source
ports that must not become permanent telemetry peers."""
import math
import socket

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import Runner, make_core, spt_velocity
from hil_sim.autopilot.emulator import AutopilotEmulator
from udp_harness import free_udp_port

NAN, INF = math.nan, math.inf
BAD = (NAN, INF, -INF)


@pytest.mark.parametrize("bad", BAD)
@pytest.mark.parametrize("command, params", [
    (mav.MAV_CMD_DO_SET_MODE, lambda b: (b, 0)),
    (mav.MAV_CMD_DO_SET_MODE, lambda b: (mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, b)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, lambda b: (b, 100000)),
    (mav.MAV_CMD_SET_MESSAGE_INTERVAL, lambda b: (mav.MAVLINK_MSG_ID_ATTITUDE, b)),
    (mav.MAV_CMD_GET_MESSAGE_INTERVAL, lambda b: (b,)),
    (mav.MAV_CMD_REQUEST_MESSAGE, lambda b: (b,)),
    (mav.MAV_CMD_REQUEST_MESSAGE, lambda b: (22, b)),
])
def test_non_finite_command_parameters_are_denied_and_the_autopilot_runs_on(command, params, bad):
    r = Runner(make_core())
    r.run(0.2)
    assert r.command(command, *params(bad)) == mav.MAV_RESULT_DENIED
    before = len(r.of_type("ATTITUDE"))
    r.run(1.0)          # streams still scheduled and sent: no crash at the next send
    assert len(r.of_type("ATTITUDE")) > before
    assert r.core.vehicle.mode_name == "MANUAL"


def test_absurd_message_intervals_neither_crash_nor_flood():
    r = Runner(make_core())
    att = mav.MAVLINK_MSG_ID_ATTITUDE
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 1e-3) == mav.MAV_RESULT_ACCEPTED
    assert r.core.streams.interval_s[att] == pytest.approx(0.001)   # ArduPilot's 1 ms floor
    assert r.command(mav.MAV_CMD_SET_MESSAGE_INTERVAL, att, 3e38) == mav.MAV_RESULT_DENIED
    r.run(0.5)
    assert r.command(mav.MAV_CMD_GET_MESSAGE_INTERVAL, att) == mav.MAV_RESULT_ACCEPTED


def test_stream_scheduler_refuses_a_non_finite_interval():
    core = make_core()
    for bad in (NAN, INF, 0.0, -1.0):
        with pytest.raises(ValueError, match="stream interval"):
            core.streams.set_interval(mav.MAVLINK_MSG_ID_ATTITUDE, bad, 0.0)


@pytest.mark.parametrize("bad", BAD)
def test_non_finite_guided_targets_never_reach_the_motors(bad):
    r = Runner(make_core())
    r.run(0.5)
    assert r.set_mode(mav.ROVER_MODE_GUIDED) == mav.MAV_RESULT_ACCEPTED
    assert r.arm() == mav.MAV_RESULT_ACCEPTED
    r.run(0.2)
    idle = list(r.pwm)
    for _ in range(50):
        r.send(spt_velocity(bad, 0.0))
        r.send(mav.MAVLink_set_attitude_target_message(0, 1, 1, 0x07 & ~0x04, [1, 0, 0, 0], 0, 0, bad, bad))
        r.run(0.02)
    assert r.pwm == idle
    assert all(math.isfinite(x) for x in (r.core.vehicle.motors.throttle, r.core.vehicle.motors.steering))


def _send_from_new_port(port: int, data: bytes) -> None:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.sendto(data, ("127.0.0.1", port))
    finally:
        s.close()


def _heartbeat_bytes(sysid: int = 200) -> bytes:
    enc = mav.MAVLink(None, srcSystem=sysid, srcComponent=1)
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3).pack(enc)


def _drain(emu: AutopilotEmulator, now_s: float) -> None:
    for _ in range(50):
        if emu.handle_incoming(now_s) == 0:
            return


def test_one_shot_source_ports_are_bounded_and_expire():
    port = free_udp_port()
    with AutopilotEmulator(listen_port=port) as emu:
        boat = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        boat.sendto(_heartbeat_bytes(1), ("127.0.0.1", port))
        _drain(emu, 0.0)
        boat_addr = ("127.0.0.1", boat.getsockname()[1])
        assert emu.peers == [boat_addr]
        for i in range(300):
            _send_from_new_port(port, b"\xfd junk that is no MAVLink" + bytes([i % 256]))
            if i % 50 == 49:
                _drain(emu, 0.0)
        _drain(emu, 0.0)
        assert emu.peers == [boat_addr], "bytes that are not MAVLink made a peer"
        for i in range(300):
            _send_from_new_port(port, _heartbeat_bytes())
            if i % 20 == 19:
                boat.sendto(_heartbeat_bytes(1), ("127.0.0.1", port))
                _drain(emu, i * 0.01)
        _drain(emu, 3.0)
        assert len(emu.peers) <= emu.MAX_PEERS
        assert boat_addr in emu.peers, "a flood of one-shot ports pushed out the boat that keeps talking"
        boat.sendto(_heartbeat_bytes(1), ("127.0.0.1", port))
        _drain(emu, 3.0 + emu.PEER_TIMEOUT_S)
        assert emu.peers == [boat_addr]
        boat.close()
