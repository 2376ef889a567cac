"""The ways to the autopilot under MavlinkConnection, over real sockets and real
pseudo-terminals in one event loop: udpin locks to the autopilot and holds its port
alone; TCP reconnects; a serial device that vanishes and returns is reopened."""
from __future__ import annotations

import asyncio
import os
import socket
import termios
import tty

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.mavlink_connection import LinkOpenError, MavlinkConnection

pytestmark = pytest.mark.timeout(30)


def _heartbeat(sysid: int, compid: int = 1) -> bytes:
    enc = mavlink2.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    return mavlink2.MAVLink_heartbeat_message(10, 3, 0, 0, 4, 3).pack(enc)


async def _until(predicate, timeout_s: float = 3.0) -> None:
    for _ in range(int(timeout_s / 0.01)):
        if predicate():
            return
        await asyncio.sleep(0.01)
    raise AssertionError("condition not met in time")


class Recorder:
    def __init__(self):
        self.messages, self.events = [], []

    def message(self, msg):
        self.messages.append(msg)

    def emit(self, event, message=None, **fields):
        self.events.append((event, message, fields))

    def names(self):
        return [e[0] for e in self.events]


def _free_port(kind=socket.SOCK_DGRAM) -> int:
    with socket.socket(socket.AF_INET, kind) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_udpin_answers_the_autopilot_it_hears_not_whoever_spoke_last():
    async def run():
        port = _free_port()
        rec = Recorder()
        conn = MavlinkConnection(f"udpin:127.0.0.1:{port}", 1, 191, on_message=rec.message,
                                 autopilot=(1, 1), emit=rec.emit)
        conn.open(asyncio.get_running_loop())
        autopilot, gcs = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
        for s in (autopilot, gcs):
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
        gcs.sendto(_heartbeat(255, 190), ("127.0.0.1", port))
        await _until(lambda: len(rec.messages) == 1)
        conn.send(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        await asyncio.sleep(0.05)
        with pytest.raises(BlockingIOError):
            gcs.recv(1000)                     # not locked yet: nobody is answered
        autopilot.sendto(_heartbeat(1), ("127.0.0.1", port))
        gcs.sendto(_heartbeat(255, 190), ("127.0.0.1", port))
        await _until(lambda: len(rec.messages) == 3)
        conn.send(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        await asyncio.sleep(0.05)
        got = autopilot.recv(1000)
        with pytest.raises(BlockingIOError):
            gcs.recv(1000)                     # the GCS spoke last, the autopilot is answered
        conn.close()
        autopilot.close()
        gcs.close()
        return rec, got
    rec, got = asyncio.run(run())
    assert mavlink2.MAVLink(None).parse_buffer(got)[0].get_type() == "HEARTBEAT"
    assert "udpin_locked" in rec.names()


def test_two_processes_on_one_udpin_port_is_an_error():
    port = _free_port()

    async def run():
        first = MavlinkConnection(f"udpin:127.0.0.1:{port}", 1, 191, on_message=lambda m: None)
        first.open(asyncio.get_running_loop())
        second = MavlinkConnection(f"udpin:127.0.0.1:{port}", 1, 191, on_message=lambda m: None)
        try:
            with pytest.raises(LinkOpenError, match="another process listens on this port"):
                second.open(asyncio.get_running_loop())
        finally:
            first.close()
    asyncio.run(run())


def test_tcp_reads_a_stream_and_reconnects_when_the_server_closes():
    async def run():
        loop = asyncio.get_running_loop()
        server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        server.bind(("127.0.0.1", 0))
        server.listen(2)
        server.setblocking(False)
        port = server.getsockname()[1]
        rec = Recorder()
        conn = MavlinkConnection(f"tcp://127.0.0.1:{port}", 1, 191, on_message=rec.message, emit=rec.emit)
        conn.open(loop)
        peer, _ = await loop.sock_accept(server)
        await _until(lambda: "tcp_connected" in rec.names())
        packet = _heartbeat(1)
        peer.sendall(packet[:5])               # a packet split across reads
        await asyncio.sleep(0.05)
        peer.sendall(packet[5:] + packet)
        await _until(lambda: len(rec.messages) == 2)
        conn.send(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        data = await loop.sock_recv(peer, 1000)
        peer.close()                           # the server goes away...
        await _until(lambda: "tcp_lost" in rec.names())
        peer, _ = await asyncio.wait_for(loop.sock_accept(server), 5)   # ...and comes back
        await _until(lambda: rec.names().count("tcp_connected") == 2)
        peer.sendall(packet)
        await _until(lambda: len(rec.messages) == 3)
        conn.close()
        peer.close()
        server.close()
        return rec, data
    rec, data = asyncio.run(run())
    assert mavlink2.MAVLink(None).parse_buffer(data)[0].get_type() == "HEARTBEAT"
    lost = [e for e in rec.events if e[0] == "tcp_lost"][0]
    assert "closed by the other end" in lost[1] and "reconnecting" in lost[1]
    assert "back after" in [e for e in rec.events if e[0] == "tcp_connected"][1][1]


class FakeSerialDevice:
    """A pseudo-terminal behind a symlink, as the simulator's serial port is, which
    the test can unplug and plug back."""

    def __init__(self, link):
        self.link = link
        self.master = None
        self.plug()

    def plug(self):
        master, slave = os.openpty()
        tty.setraw(slave, termios.TCSANOW)
        name = os.ttyname(slave)
        os.close(slave)
        os.set_blocking(master, False)
        self.master = master
        tmp = self.link.with_name(self.link.name + ".new")
        os.symlink(name, tmp)
        os.replace(tmp, self.link)

    def unplug(self):
        os.unlink(self.link)
        os.close(self.master)
        self.master = None

    def read(self) -> bytes:
        try:
            return os.read(self.master, 65536)
        except (BlockingIOError, OSError):
            return b""


def test_a_serial_device_that_vanishes_is_reopened_when_it_returns(tmp_path):
    async def run():
        device = FakeSerialDevice(tmp_path / "ttyACM0")
        rec = Recorder()
        conn = MavlinkConnection(f"serial://{device.link}:921600", 1, 191, on_message=rec.message,
                                 emit=rec.emit)
        conn.open(asyncio.get_running_loop())
        packet = _heartbeat(1)
        os.write(device.master, packet[:7])
        await asyncio.sleep(0.02)
        os.write(device.master, packet[7:])
        await _until(lambda: len(rec.messages) == 1)
        conn.send(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))
        await _until(lambda: device.read() != b"")
        device.unplug()
        await _until(lambda: "serial_lost" in rec.names())
        conn.send(mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3))    # dropped, not raised
        await asyncio.sleep(0.5)
        device.plug()
        await _until(lambda: "serial_back" in rec.names())
        os.write(device.master, packet)
        await _until(lambda: len(rec.messages) == 2)
        conn.close()
        device.unplug()
        return rec
    rec = asyncio.run(run())
    lost = [e for e in rec.events if e[0] == "serial_lost"]
    back = [e for e in rec.events if e[0] == "serial_back"]
    assert len(lost) == 1 and len(back) == 1          # one line each way
    assert "gone" in lost[0][1] and "reopening" in lost[0][1]
    assert "back after" in back[0][1] and "921600 baud" in back[0][1]


def test_a_serial_path_that_names_a_new_device_is_reopened(tmp_path):
    async def run():
        device = FakeSerialDevice(tmp_path / "ttyACM0")
        rec = Recorder()
        conn = MavlinkConnection(f"{device.link},115200", 1, 191, on_message=rec.message, emit=rec.emit)
        conn.open(asyncio.get_running_loop())
        old = device.master
        device.plug()                          # udev points the link at a new device; the old
        await asyncio.sleep(1.1)               # descriptor has not failed
        conn.supervise()
        assert "serial_lost" in rec.names()
        await _until(lambda: "serial_back" in rec.names())
        os.write(device.master, _heartbeat(1))
        await _until(lambda: len(rec.messages) == 1)
        conn.close()
        os.close(old)
        device.unplug()
        return rec
    rec = asyncio.run(run())
    assert "another device" in [e for e in rec.events if e[0] == "serial_lost"][0][1]


def test_a_missing_serial_device_is_waited_for_and_a_file_is_refused(tmp_path):
    async def run():
        rec = Recorder()
        link = tmp_path / "ttyUSB0"
        conn = MavlinkConnection(f"serial://{link}:57600", 1, 191, on_message=rec.message, emit=rec.emit)
        conn.open(asyncio.get_running_loop())
        assert rec.names() == ["serial_waiting"] and "is not there" in conn.silence_hint()
        device = FakeSerialDevice(link)
        await _until(lambda: "serial_back" in rec.names())
        conn.close()
        device.unplug()
        plain = tmp_path / "notatty"
        plain.write_text("")
        other = MavlinkConnection(f"{plain},57600", 1, 191, on_message=rec.message)
        with pytest.raises(LinkOpenError, match="is not a serial device"):
            other.open(asyncio.get_running_loop())
        return rec
    rec = asyncio.run(run())
    assert "there after" in [e for e in rec.events if e[0] == "serial_back"][0][1]
