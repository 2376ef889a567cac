"""MAVLink 2 signing in the emulator, as ArduPilot does it once a key is set:
everything it sends is signed; unsigned, wrongly signed and replayed commands
and RC overrides are dropped; SETUP_SIGNING sets the key (an all-zero one turns
signing off). Over real UDP, the emulator in this process."""
from __future__ import annotations

import os
import socket
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from hil_sim.autopilot.emulator import AutopilotEmulator
from onboard.link.signing import clock_timestamp, enable
from udp_harness import free_udp_port

KEY = bytes(range(32))


class Client:
    """A companion (system 1, component 191) with its own codec and socket."""

    def __init__(self, emu: AutopilotEmulator, key: bytes | None):
        self.emu = emu
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.codec = mav.MAVLink(None, srcSystem=1, srcComponent=191)
        self.codec.robust_parsing = True
        if key is not None:
            enable(self.codec, key, clock_timestamp(time.time()))
        self.t = 0.0

    def send(self, msg) -> bytes:
        data = msg.pack(self.codec)
        self.resend(data)
        return data

    def resend(self, data: bytes) -> None:
        self.sock.sendto(data, self.emu.listen_address)
        time.sleep(0.01)
        self.t += 0.05
        self.emu.handle_incoming(self.t)

    def received(self) -> list:
        out = []
        while True:
            try:
                data = self.sock.recv(65535)
            except BlockingIOError:
                return out
            out += self.codec.parse_buffer(data) or []

    def arm(self) -> list:
        self.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
        return [m for m in self.received() if m.get_type() == "COMMAND_ACK"]

    def override(self) -> None:
        self.send(mav.MAVLink_rc_channels_override_message(1, 1, 1700, 65535, 1600, *([65535] * 5), *([0] * 10)))


@pytest.fixture
def emulator():
    emu = AutopilotEmulator(boat_id=1, listen_port=free_udp_port(), signing_key=KEY)
    yield emu
    emu.close()


def test_unsigned_and_wrongly_signed_commands_and_overrides_are_refused(emulator):
    for key in (None, os.urandom(32)):
        client = Client(emulator, key)
        before = emulator.companion_command_count
        assert client.arm() == [] and not emulator.armed
        client.override()
        assert emulator.companion_command_count == before      # never reached the autopilot
    assert emulator.signing.rejected >= 4


def test_a_signed_companion_is_obeyed_and_hears_signed_telemetry(emulator):
    client = Client(emulator, KEY)
    acks = client.arm()
    assert [a.result for a in acks] == [mav.MAV_RESULT_ACCEPTED] and emulator.armed
    before = emulator.companion_command_count
    client.override()
    assert emulator.companion_command_count == before + 1
    emulator.send_due_telemetry(client.t + 1.0)
    time.sleep(0.01)
    heard = [m for m in client.received() if m.get_type() != "BAD_DATA"]
    assert heard and all(m._signed for m in heard)
    wrong = mav.MAVLink(None, srcSystem=1, srcComponent=191)
    wrong.robust_parsing = True
    enable(wrong, os.urandom(32), clock_timestamp(time.time()))
    emulator.send_due_telemetry(client.t + 2.0)
    time.sleep(0.01)
    data = client.sock.recv(65535)
    assert {m.get_type() for m in wrong.parse_buffer(data)} == {"BAD_DATA"}


def test_a_replayed_command_is_refused(emulator):
    client = Client(emulator, KEY)
    arm = client.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0))
    assert emulator.armed
    client.send(mav.MAVLink_command_long_message(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0))
    assert not emulator.armed
    rejected = emulator.signing.rejected
    client.resend(arm)                        # the same bytes, the same timestamp
    assert not emulator.armed and emulator.signing.rejected == rejected + 1


def test_setup_signing_sets_the_key_and_a_zero_key_clears_it():
    emu = AutopilotEmulator(boat_id=1, listen_port=free_udp_port())
    try:
        plain = Client(emu, None)
        assert not emu.signing.active
        plain.send(mav.MAVLink_setup_signing_message(1, 1, list(KEY), clock_timestamp(time.time())))
        assert emu.signing.active
        assert Client(emu, None).arm() == []                 # unsigned: refused from now on
        signed = Client(emu, KEY)
        assert [a.result for a in signed.arm()] == [mav.MAV_RESULT_ACCEPTED]
        signed.send(mav.MAVLink_setup_signing_message(1, 1, [0] * 32, 0))
        assert not emu.signing.active
        assert Client(emu, None).arm()                       # unsigned accepted again
    finally:
        emu.close()
