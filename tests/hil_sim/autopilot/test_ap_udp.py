"""The emulator over real UDP, in another process, with pymavlink as the client."""
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from udp_harness import Harness, wait_for


@pytest.fixture
def harness():
    h = Harness()
    yield h
    h.close()


def hello(conn):
    conn.mav.heartbeat_send(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)


def command(conn, cmd, *params, timeout=2.0):
    p = list(params) + [0.0] * (7 - len(params))
    conn.mav.command_long_send(1, 1, cmd, 0, *p)
    ack = wait_for(conn, "COMMAND_ACK", timeout, cond=lambda m: m.command == cmd)
    assert ack is not None, f"no ack for {cmd}"
    return ack.result


def test_heartbeat_and_ready_line(harness):
    assert harness.ready_line == f"boat 1 autopilot listening on udp 127.0.0.1:{harness.port}"
    c = harness.client()
    hello(c)
    hb = wait_for(c, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1)
    assert hb is not None
    assert hb.type == mav.MAV_TYPE_SURFACE_BOAT and hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.get_srcSystem() == 1 and hb.custom_mode == 0
    assert c.mavlink20()


def test_params_list_read_set_round_trip(harness):
    c = harness.client()
    hello(c)
    c.mav.param_request_read_send(1, 1, b"CRUISE_SPEED", -1)
    pv = wait_for(c, "PARAM_VALUE", cond=lambda m: m.param_id == "CRUISE_SPEED")
    assert pv is not None and pv.param_value == pytest.approx(1.5)
    assert pv.param_type == mav.MAV_PARAM_TYPE_REAL32
    count = pv.param_count
    c.mav.param_set_send(1, 1, b"CRUISE_SPEED", 1.75, mav.MAV_PARAM_TYPE_REAL32)
    pv = wait_for(c, "PARAM_VALUE", cond=lambda m: m.param_id == "CRUISE_SPEED")
    assert pv is not None and pv.param_value == pytest.approx(1.75)
    c.mav.param_request_list_send(1, 1)
    seen = set()
    deadline = time.monotonic() + 5
    while len(seen) < count and time.monotonic() < deadline:
        m = c.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if m is not None:
            seen.add(m.param_index)
            if m.param_id == "CRUISE_SPEED":
                assert m.param_value == pytest.approx(1.75)
    assert seen == set(range(count))


def test_mode_change_ack_and_arming(harness):
    c = harness.client()
    hello(c)
    assert command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4) == 0
    hb = wait_for(c, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1 and m.custom_mode == 4)
    assert hb is not None and hb.system_status == mav.MAV_STATE_STANDBY
    assert command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == mav.MAV_RESULT_ACCEPTED
    hb = wait_for(c, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1
                  and m.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED)
    assert hb is not None
    assert command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 2) == \
        mav.MAV_RESULT_FAILED
    st = wait_for(c, "STATUSTEXT", cond=lambda m: "No such mode" in m.text)
    assert st is not None


def test_streams_at_requested_interval(harness):
    c = harness.client()
    hello(c)
    assert command(c, mav.MAV_CMD_SET_MESSAGE_INTERVAL, 30, 50000) == 0      # ATTITUDE 20 Hz
    wait_for(c, "ATTITUDE")
    t0 = time.monotonic()
    stamps = []
    while time.monotonic() - t0 < 1.5:
        m = c.recv_match(type="ATTITUDE", blocking=True, timeout=0.2)
        if m is not None:
            stamps.append(m.time_boot_ms)
    assert len(stamps) >= 25
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    # 50 ms in autopilot time on a 20 ms loop: 40/60 ms gaps averaging 50
    assert set(gaps) <= {40, 60} and sum(gaps) / len(gaps) == pytest.approx(50, abs=3)
    c.mav.request_data_stream_send(1, 1, mav.MAV_DATA_STREAM_POSITION, 2, 1)
    wait_for(c, "GLOBAL_POSITION_INT")
    stamps = []
    t0 = time.monotonic()
    while time.monotonic() - t0 < 2.2:
        m = c.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=0.2)
        if m is not None:
            stamps.append(m.time_boot_ms)
    gaps = [b - a for a, b in zip(stamps, stamps[1:])]
    assert gaps and all(g == 500 for g in gaps)


def test_rc_override_from_wrong_sysid_ignored(harness):
    good = harness.client()
    bad = harness.client(source_system=255, source_component=190)
    hello(good)
    hello(bad)
    assert command(good, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0
    chans = [1900, 65535, 1900, 65535, 65535, 65535, 65535, 65535] + [0] * 10
    for _ in range(10):
        bad.mav.rc_channels_override_send(1, 1, *chans)
        time.sleep(0.03)
    out = wait_for(good, "SERVO_OUTPUT_RAW", cond=lambda m: m.time_usec > 0)
    time.sleep(0.3)
    out = wait_for(good, "SERVO_OUTPUT_RAW")
    assert (out.servo1_raw, out.servo3_raw) == (1500, 1500)
    for _ in range(10):
        good.mav.rc_channels_override_send(1, 1, *chans)
        time.sleep(0.03)
    out = wait_for(good, "SERVO_OUTPUT_RAW", cond=lambda m: m.servo1_raw != 1500)
    # full right + full throttle: the mixer halves both -> left 100 %, right 0 %
    assert out is not None and (out.servo1_raw, out.servo3_raw) == (1900, 1500)


def test_guided_velocity_only_when_armed_and_guided(harness):
    c = harness.client()
    hello(c)

    def push(n=8):
        for _ in range(n):
            c.mav.set_position_target_local_ned_send(0, 1, 1, mav.MAV_FRAME_LOCAL_NED, 0x0DE7,
                                                     0, 0, 0, 1.5, 0.0, 0, 0, 0, 0, 0, 0)
            time.sleep(0.05)
        time.sleep(0.2)
        return wait_for(c, "SERVO_OUTPUT_RAW")

    assert command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0      # armed, MANUAL
    out = push()
    assert (out.servo1_raw, out.servo3_raw) == (1500, 1500)
    assert command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == 0
    assert command(c, mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 15) == 0
    out = push()                                                     # GUIDED, disarmed
    assert (out.servo1_raw, out.servo3_raw) == (1500, 1500)
    assert command(c, mav.MAV_CMD_COMPONENT_ARM_DISARM, 1) == 0      # GUIDED + armed
    out = push()
    assert out.servo1_raw > 1600 and out.servo3_raw > 1600


def test_two_clients_both_get_telemetry(harness):
    a = harness.client()
    b = harness.client(source_system=200, source_component=1)
    hello(a)
    hello(b)
    assert wait_for(a, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1) is not None
    assert wait_for(b, "HEARTBEAT", cond=lambda m: m.get_srcComponent() == 1) is not None
