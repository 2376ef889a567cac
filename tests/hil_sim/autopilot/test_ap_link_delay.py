"""A delayed link in the emulator: both ways, in sim time, in order; a shorter
delay loses what would come after newer messages; a boat's command counts as its
answer when it leaves, not when the delayed link delivers it; TIMESYNC measures
it as ArduPilot answers it."""
import socket
import time
from contextlib import contextmanager

from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import DT, still_truth
from hil_sim.autopilot import AutopilotEmulator
from hil_sim.autopilot.link_delay import DelayLine


def test_the_delay_line_keeps_order_and_a_shorter_delay_loses_what_would_overtake():
    line = DelayLine()
    line.set_delay(0.0, 0.5)
    for k in range(5):
        line.hold(0.1 * k, k)                 # due 0.5, 0.6, ... 0.9
    assert line.due(0.45) == [] and line.due(0.6) == [0, 1]
    assert line.set_delay(0.4, 0.3) == [2, 3, 4]   # due 0.7 to 0.9: with or after 0.4 + 0.3
    line.hold(0.4, "new")
    assert line.due(0.7) == ["new"] and len(line) == 0
    assert line.set_delay(1.0, 0.6) == []       # a longer delay loses nothing: it leaves a gap


class Companion:
    """A boat's end of the link: a UDP socket that speaks as compid 191."""

    def __init__(self, emu: AutopilotEmulator):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.address = emu.listen_address
        self.mav = mav.MAVLink(None, srcSystem=1, srcComponent=191)
        self.parser = mav.MAVLink(None)

    def send(self, msg) -> None:
        self.sock.sendto(msg.pack(self.mav), self.address)
        time.sleep(0.02)                      # on the emulator's socket before it reads

    def received(self) -> list[str]:
        return [m.get_type() for m in self.messages()]

    def messages(self) -> list:
        time.sleep(0.02)
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out += self.parser.parse_buffer(data) or []

    def close(self) -> None:
        self.sock.close()


def heartbeat():
    return mav.MAVLink_heartbeat_message(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0, 3)


def override():
    return mav.MAVLink_rc_channels_override_message(1, 1, 1600, 0, 1600, 0, 0, 0, 0, 0)


def test_a_delayed_link_holds_both_ways_for_the_delay_in_sim_time():
    with AutopilotEmulator(boat_id=1, listen_port=0) as emu:
        boat = Companion(emu)
        try:
            boat.send(heartbeat())
            emu.handle_incoming(0.0)            # the boat is a peer from its first frame
            emu.send_due_telemetry(0.0, still_truth())
            assert "HEARTBEAT" in boat.received()
            emu.set_link_delay(0.0, 0.5)
            boat.send(override())
            emu.handle_incoming(0.0)
            # its answer has left: a lockstep step counts it, the autopilot has not got it
            assert emu.companion_command_count == 1 and emu.core.companion_command_count == 0
            t, sent = 0.0, []
            while t < 0.48:
                t = round(t + DT, 9)
                emu.update(t, DT, still_truth(t))
                emu.send_due_telemetry(t, still_truth(t))
                sent += boat.received()
            assert sent == [] and emu.core.companion_command_count == 0
            emu.update(0.5, DT, still_truth(0.5))
            emu.send_due_telemetry(0.5, still_truth(0.5))
            assert emu.core.companion_command_count == 1 and emu.companion_command_count == 1
            assert boat.received() == []            # nothing left at 0.0 once the delay began
            emu.update(0.52, DT, still_truth(0.52))
            emu.send_due_telemetry(0.52, still_truth(0.52))
            assert boat.received() and emu.delivered_s == 0.52    # what left at 0.02
            # the delay ends: what is in flight would come after what leaves now, so it is lost
            emu.set_link_delay(0.52, 0.0)
            assert len(emu._outbound) == 0
            for t in (0.54, 0.56, 0.58, 0.6):
                emu.send_due_telemetry(t, still_truth(t))
            assert boat.received() and emu.delivered_s == 0.6
        finally:
            boat.close()


@contextmanager
def delayed_link(delay_s: float):
    """(emulator, boat) with the boat a peer and the link delayed from 0 s."""
    with AutopilotEmulator(boat_id=1, listen_port=0) as emu:
        boat = Companion(emu)
        try:
            boat.send(heartbeat())
            emu.handle_incoming(0.0)
            emu.set_link_delay(0.0, delay_s)
            yield emu, boat
        finally:
            boat.close()


def test_commands_lost_in_flight_still_count_as_sent():
    with delayed_link(1.0) as (emu, boat):
        boat.send(override())
        emu.handle_incoming(0.0)
        emu.set_link_delay(0.1, 0.0)
        assert emu.companion_command_count == 1 and emu.core.companion_command_count == 0


def test_timesync_is_answered_with_the_request_mirrored_and_the_time_it_arrived():
    """GCS_MAVLINK::handle_timesync: tc1 = 0 is a request, answered with ts1 as it
    came and tc1 the autopilot's time of receipt (ns); an answer is not answered."""
    with delayed_link(0.5) as (emu, boat):
        boat.send(mav.MAVLink_timesync_message(0, 123_456_789))
        boat.send(mav.MAVLink_timesync_message(42, 987))          # an answer: ignored
        emu.handle_incoming(0.0)
        answers, t = [], 0.0
        while t < 1.1:
            t = round(t + DT, 9)
            emu.update(t, DT, still_truth(t))
            emu.send_due_telemetry(t, still_truth(t))
            answers += [(t, m) for m in boat.messages() if m.get_type() == "TIMESYNC"]
        ((heard_s, answer),) = answers
        # received after the uplink's 0.5 s, heard after the downlink's 0.5 s more
        assert answer.ts1 == 123_456_789 and answer.tc1 == 500_000_000
        assert abs(heard_s - 1.0) <= DT + 1e-9
