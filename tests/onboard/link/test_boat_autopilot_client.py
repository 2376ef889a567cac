"""AutopilotClient decisions (claiming control, operator takeover, failsafe during a
silence, refusals), driven with real encoded MAVLink messages and a hand-moved wall
clock; the connection is real but unopened, so what it would send is captured."""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.config import config_from_mapping
from onboard.link.autopilot_client import AutopilotClient
from onboard.link.mavlink_connection import MavlinkConnection

MANUAL, HOLD, GUIDED = 0, 4, 15


class Wall:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


class Recorder(MavlinkConnection):
    """The real connection class; write() keeps the bytes instead of a socket."""

    def __init__(self):
        super().__init__("udpout:127.0.0.1:9", 1, 191, on_message=lambda m: None)
        self.parser = mavlink2.MAVLink(None)
        self.sent = []

    def write(self, buf):
        self.sent.extend(self.parser.parse_buffer(buf) or [])

    def types(self):
        out = [m.get_type() for m in self.sent]
        self.sent.clear()
        return out


def _from_autopilot(msg):
    enc = mavlink2.MAVLink(None, srcSystem=1, srcComponent=1)
    return mavlink2.MAVLink(None).parse_buffer(msg.pack(enc))[0]


def heartbeat(mode, armed):
    base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if armed else 0)
    return _from_autopilot(mavlink2.MAVLink_heartbeat_message(
        mavlink2.MAV_TYPE_SURFACE_BOAT, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode, 4, 3))


def make(output_mode="steer_throttle"):
    cfg = config_from_mapping({"boat_id": 1, "output_mode": output_mode,
                               "mission": {"waypoints_ned_m": [[0, 0], [10, 0]]}}, "t")
    events = []
    conn = Recorder()
    wall = Wall()
    client = AutopilotClient(cfg.autopilot, cfg.output_mode, conn, lambda e, m=None, **f: events.append((e, m, f)), wall_clock=wall)
    return client, conn, wall, events


def names(events):
    return [e for e, _, _ in events]


def test_claims_mode_then_arms_then_is_in_control():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(HOLD, False))
    assert client.link == "up" and "link_up" in names(events)
    assert conn.types().count("COMMAND_LONG") == 7          # 7 stream intervals
    client.after_tick(1.0)
    sent = conn.sent[:]
    assert any(m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_DO_SET_MODE
               and m.param2 == MANUAL for m in sent)
    conn.sent.clear()
    client.after_tick(1.1)                                   # backoff: not again at once
    assert "COMMAND_LONG" not in conn.types()
    client.handle_message(heartbeat(MANUAL, False))
    client.after_tick(1.2)
    assert any(m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM
               for m in conn.sent)
    client.handle_message(heartbeat(MANUAL, True))
    assert client.in_control and not client.claiming and "in_control" in names(events)


def test_operator_mode_change_while_link_is_healthy_is_respected():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True))
    assert client.in_control
    wall.t += 0.5
    client.handle_message(heartbeat(HOLD, True))             # RC mode switch: said at once...
    assert client.in_control and "control_taken_over" not in names(events)
    wall.t += 0.5
    client.handle_message(heartbeat(HOLD, True))             # ...and again a second later
    assert not client.in_control and client.released
    assert "control_taken_over" in names(events)
    said = [m for e, m, _ in events if e == "control_taken_over"][0]
    assert "not asking for control back" in said and "until the autopilot is MANUAL and armed again" in said
    conn.sent.clear()
    for k in range(50):
        client.after_tick(2.0 + k * 0.1)
    assert not any(m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_DO_SET_MODE
                   for m in conn.sent)                       # no fight for the mode
    wall.t += 0.5
    client.handle_message(heartbeat(MANUAL, True))           # operator hands back
    assert client.in_control and not client.released


def statustext(text):
    return _from_autopilot(mavlink2.MAVLink_statustext_message(4, text.encode()))


def _timesync_requests(conn):
    out = [m.ts1 for m in conn.sent if m.get_type() == "TIMESYNC" and m.tc1 == 0]
    conn.sent.clear()
    return out


def _answer(client, ts1, now_ms):
    client.handle_message(_from_autopilot(mavlink2.MAVLink_timesync_message(7, ts1)), now_ms)


def _failsafe_hold_at(client, wall, now_ms, text="Radio Failsafe"):
    """The autopilot's failsafe takes HOLD: its text, then HOLD said twice."""
    client.handle_message(statustext(text), now_ms)
    client.handle_message(heartbeat(HOLD, True), now_ms)
    wall.t += 0.5
    client.handle_message(heartbeat(HOLD, True), now_ms + 500)


def test_a_failsafe_hold_on_a_delayed_link_is_reported_and_reclaimed_once_the_link_is_quick():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True), 0)
    assert client.in_control
    conn.sent.clear()
    for k in range(10):                                      # a quick link: answered at once
        client.after_tick(float(k))
        for ts1 in _timesync_requests(conn):
            _answer(client, ts1, k * 1000)
    assert client.round_trip.latest_s == 0.0
    for k in range(10, 17):                                  # from 10 s nothing comes back for 8 s
        client.after_tick(float(k))
    late = _timesync_requests(conn)
    _failsafe_hold_at(client, wall, 16_500)
    assert not client.in_control and client.released and not client.claiming
    assert "failsafe_hold" in names(events) and "control_taken_over" not in names(events)
    client.after_tick(17.0)                                  # 7 s unanswered: over the 6.5 s
    assert names(events)[-1] == "failsafe_delayed_link"
    assert not client.claiming and not any(m.get_type() == "COMMAND_LONG" for m in conn.sent)
    _answer(client, late[0], 18_000)
    assert "round_trip_long" in names(events)
    for k in range(18, 30):
        client.after_tick(float(k))
    assert not client.claiming
    conn.sent.clear()
    client.after_tick(30.0)
    (quick,) = _timesync_requests(conn)
    _answer(client, quick, 30_000)                           # the delay is over
    client.after_tick(30.1)
    assert names(events)[-3:] == ["round_trip_normal", "failsafe_reclaim", "set_mode"]
    assert any(m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_DO_SET_MODE
               and m.param2 == MANUAL for m in conn.sent)
    wall.t += 0.5
    client.handle_message(heartbeat(MANUAL, True), 30_200)
    assert client.in_control and not client.released


def test_a_failsafe_hold_on_a_quick_link_is_left_as_a_takeover():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True), 0)
    conn.sent.clear()
    for k in range(10):
        client.after_tick(float(k))
        for ts1 in _timesync_requests(conn):
            _answer(client, ts1, k * 1000 + 100)
    _failsafe_hold_at(client, wall, 9_200, text="GCS Failsafe")
    assert "failsafe_hold" in names(events) and "control_taken_over" not in names(events)
    client.after_tick(10.0)
    for ts1 in _timesync_requests(conn):
        _answer(client, ts1, 10_100)                         # measured after it: quick
    client.after_tick(10.1)
    assert names(events)[-1] == "control_taken_over" and "failsafe_delayed_link" not in names(events)
    conn.sent.clear()
    for k in range(50):
        client.after_tick(11.0 + k * 0.1)
    assert not any(m.get_type() == "COMMAND_LONG" for m in conn.sent)


def test_a_failsafe_hold_from_an_autopilot_that_never_answered_timesync_is_a_takeover():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True), 0)
    for k in range(10):
        client.after_tick(float(k))                          # requests, never answered
    _failsafe_hold_at(client, wall, 9_200)
    assert names(events)[-1] == "control_taken_over" and "failsafe_hold" not in names(events)


def test_a_forged_hold_heartbeat_between_real_ones_neither_releases_nor_flaps():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True))
    assert client.in_control
    before = len(events)
    for _ in range(20):
        wall.t += 0.5
        client.handle_message(heartbeat(HOLD, True))         # forged
        assert client.in_control and not client.released
        wall.t += 0.01
        client.handle_message(heartbeat(MANUAL, True))       # the autopilot's own
    assert names(events[before:]) == []
    client.handle_message(heartbeat(MANUAL, False))          # disarmed, once: not yet
    assert client.in_control
    client.handle_message(heartbeat(MANUAL, False))
    assert not client.in_control and "control_taken_over" in names(events)


def test_failsafe_mode_change_during_a_link_loss_is_taken_back():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True))
    wall.t += 3.5
    client.supervise()
    assert client.link == "lost" and not client.in_control
    assert any(e == "link_lost" and "autopilot link lost, retrying" in m for e, m, _ in events)
    wall.t += 5.0
    client.handle_message(heartbeat(HOLD, True))             # failsafe put it in HOLD
    assert "link_regained" in names(events) and "control_taken_over" not in names(events)
    assert client.claiming
    conn.sent.clear()
    client.after_tick(30.0)
    assert any(m.get_type() == "COMMAND_LONG" and m.command == mavlink2.MAV_CMD_DO_SET_MODE
               and m.param2 == MANUAL for m in conn.sent)


def test_short_silence_also_reclaims():
    client, conn, wall, events = make("guided")
    client.handle_message(heartbeat(GUIDED, True))
    wall.t += 2.0                                            # > 1 s, < heartbeat timeout
    client.handle_message(heartbeat(HOLD, True))
    assert client.claiming and "control_taken_over" not in names(events)


def attitude(time_boot_ms):
    return _from_autopilot(mavlink2.MAVLink_attitude_message(time_boot_ms, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))


def test_a_silence_in_autopilot_time_reclaims_though_the_wall_barely_moved():
    """Under the simulator's lockstep an 8 s link drop can pass in a fraction of a wall
    second, and the first message back need not be a heartbeat: the gap in the
    autopilot's own time stamps says the link was not healthy."""
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True))
    client.handle_message(attitude(20_000))
    wall.t += 0.2
    client.handle_message(attitude(28_000))
    wall.t += 0.05
    client.handle_message(heartbeat(HOLD, True))
    assert client.claiming and "control_taken_over" not in names(events)


def test_a_mode_change_with_steady_time_stamps_is_still_an_operator_takeover():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, True))
    for step in range(10):
        wall.t += 0.1
        client.handle_message(attitude(20_000 + 100 * step))
    client.handle_message(heartbeat(HOLD, True))
    wall.t += 0.1
    client.handle_message(attitude(21_000))
    client.handle_message(heartbeat(HOLD, True))        # a change is said twice before it counts
    assert "control_taken_over" in names(events) and not client.claiming


def test_refusal_quotes_the_autopilot_statustext():
    client, conn, wall, events = make()
    client.handle_message(heartbeat(MANUAL, False))
    client.handle_message(_from_autopilot(mavlink2.MAVLink_statustext_message(2, b"PreArm: Battery low")))
    client.handle_message(_from_autopilot(mavlink2.MAVLink_command_ack_message(
        mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, mavlink2.MAV_RESULT_DENIED)))
    refused = [m for e, m, _ in events if e == "command_refused"]
    assert refused == ["autopilot refused arm: DENIED; autopilot says: PreArm: Battery low"]


def test_unreachable_message_names_the_url():
    client, conn, wall, events = make()
    wall.t += 3.1
    client.supervise()
    msgs = [m for e, m, _ in events if e == "no_heartbeat"]
    assert msgs and msgs[0].startswith("no heartbeat from autopilot at udpout:127.0.0.1:14550 yet")
    assert "HEARTBEAT" in conn.types()                       # keeps announcing itself


def test_commands_encode_per_mavlink():
    from onboard.control.output import RcOverrideCommand, VelocityCommand
    client, conn, wall, events = make()
    client.commands.send_command(RcOverrideCommand(0.5, 0.25, 1, 3, 1700, 1600), 1234)
    rc = conn.sent.pop()
    assert (rc.chan1_raw, rc.chan2_raw, rc.chan3_raw, rc.chan4_raw, rc.chan9_raw) == (1700, 65535, 1600, 65535, 0)
    assert (rc.target_system, rc.target_component) == (1, 1)
    client.commands.send_command(RcOverrideCommand(0, 0, 1, 3, 0, 0, released=True), 1234)
    rel = conn.sent.pop()
    assert (rel.chan1_raw, rel.chan3_raw) == (0, 0)
    client.commands.send_command(VelocityCommand(1.0, -0.5), 1234)
    sp = conn.sent.pop()
    assert sp.type_mask == 0x0DE7 and sp.coordinate_frame == mavlink2.MAV_FRAME_LOCAL_NED
    assert (sp.vx, sp.vy, sp.time_boot_ms) == (1.0, -0.5, 1234)
