"""The emulator's serial port: a pseudo-terminal behind a stable symlink that a
client opens like a flight controller's /dev/ttyACM0, carrying the same MAVLink as
the UDP port; pulled out (the device vanishes) and plugged back (a new pty behind
the same path)."""
from __future__ import annotations

import os
import select
import termios
import tty

from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import still_truth
from hil_sim.autopilot import AutopilotEmulator
from udp_harness import free_udp_port


def _open(path) -> int:
    fd = os.open(path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
    tty.setraw(fd, termios.TCSANOW)
    termios.tcflush(fd, termios.TCIOFLUSH)
    return fd


def _read_messages(fd: int, parser, timeout_s: float = 1.0) -> list:
    out = []
    while True:
        r, _, _ = select.select([fd], [], [], timeout_s)
        if not r:
            return out
        try:
            data = os.read(fd, 65536)
        except BlockingIOError:
            continue
        if not data:
            return out
        out += [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]
        timeout_s = 0.05


def test_a_client_on_the_pty_talks_mavlink_and_select_sees_it(tmp_path):
    link = tmp_path / "boat1"
    with AutopilotEmulator(boat_id=1, listen_port=free_udp_port(), serial_link=link) as emu:
        assert link.is_symlink() and os.readlink(link) == emu.serial.device_name
        fd = _open(link)
        enc = mav.MAVLink(None, srcSystem=1, srcComponent=191)
        os.write(fd, mav.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(enc))
        assert select.select([emu.fileno()], [], [], 1.0)[0] == [emu.fileno()]
        emu.handle_incoming(0.0)
        assert emu.companion_message_count == 1
        assert select.select([emu.fileno()], [], [], 0.0)[0] == []     # drained
        emu.send_due_telemetry(0.0, still_truth())
        got = _read_messages(fd, mav.MAVLink(None))
        assert "HEARTBEAT" in [m.get_type() for m in got]
        assert all(m.get_srcSystem() == 1 and m.get_srcComponent() == 1 for m in got)
        os.close(fd)


def test_the_device_vanishes_and_comes_back_at_the_same_path(tmp_path):
    link = tmp_path / "boat2"
    with AutopilotEmulator(boat_id=2, listen_port=free_udp_port(), serial_link=link) as emu:
        fd = _open(link)
        first = emu.serial.device_name
        emu.set_serial_present(False)
        assert not link.exists()
        try:
            data = os.read(fd, 100)
        except OSError:
            data = b""
        assert data == b""                        # the client sees the cable pulled
        os.close(fd)
        emu.send_due_telemetry(1.0, still_truth(1.0))   # nobody there: nothing raised
        emu.set_serial_present(True)
        assert link.is_symlink() and emu.serial.device_name and emu.serial.appearances == 2
        fd = _open(link)
        enc = mav.MAVLink(None, srcSystem=2, srcComponent=191)
        os.write(fd, mav.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3).pack(enc))
        assert select.select([emu.fileno()], [], [], 1.0)[0]
        emu.handle_incoming(2.0)
        assert emu.companion_message_count == 1
        os.close(fd)
        assert first is not None
    assert not link.exists()                      # closed: the symlink is gone too
