"""MavlinkConnection over real UDP sockets in one event loop: bundling, draining,
garbage tolerance, ICMP 'port unreachable'."""
from __future__ import annotations

import asyncio
import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.mavlink_connection import MavlinkConnection


def _peer():
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(2.0)
    return s, s.getsockname()[1]


def _hb():
    return mavlink2.MAVLink_heartbeat_message(18, 8, 0, 0, 4, 3)


def test_bundle_sends_one_datagram_and_the_reader_dispatches_every_message():
    async def run():
        loop = asyncio.get_running_loop()
        peer, port = _peer()
        got, batches = [], []
        conn = MavlinkConnection(f"udpout:127.0.0.1:{port}", 7, 191, on_message=got.append,
                                 on_batch=lambda: batches.append(len(got)))
        conn.open(loop)
        with conn.bundle():
            for _ in range(3):
                conn.send(_hb())
        data, addr = peer.recvfrom(65535)
        msgs = mavlink2.MAVLink(None).parse_buffer(data)
        assert [m.get_type() for m in msgs] == ["HEARTBEAT"] * 3
        assert all(m.get_srcSystem() == 7 and m.get_srcComponent() == 191 for m in msgs)
        assert data[0] == 0xFD                                   # MAVLink 2
        peer.settimeout(0.2)
        try:
            peer.recvfrom(65535)
            raise AssertionError("a bundle must be one datagram")
        except socket.timeout:
            pass
        # Answer with garbage, then two messages in one datagram and one alone.
        enc = mavlink2.MAVLink(None, srcSystem=7, srcComponent=1)
        att = mavlink2.MAVLink_attitude_message(1000, 0, 0, 0.5, 0, 0, 0.1)
        peer.sendto(b"\x00\x01garbage\xfe\xfd", addr)
        peer.sendto(att.pack(enc) + _hb().pack(enc), addr)
        peer.sendto(att.pack(enc), addr)
        for _ in range(100):
            await asyncio.sleep(0.01)
            if len(got) >= 3:
                break
        conn.close()
        peer.close()
        return got, batches, conn
    got, batches, conn = asyncio.run(run())
    assert [m.get_type() for m in got] == ["ATTITUDE", "HEARTBEAT", "ATTITUDE"]
    assert conn.rx_bad >= 1 and batches and batches[-1] == 3


def test_unreachable_port_is_counted_not_raised():
    async def run():
        loop = asyncio.get_running_loop()
        _, port = _peer()          # bound then closed below: nobody listens
        closed = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        closed.bind(("127.0.0.1", 0))
        port = closed.getsockname()[1]
        closed.close()
        conn = MavlinkConnection(f"udpout:127.0.0.1:{port}", 1, 191, on_message=lambda m: None)
        conn.open(loop)
        for _ in range(5):
            conn.send(_hb())
            await asyncio.sleep(0.02)
        conn.close()
        return conn
    conn = asyncio.run(run())
    assert conn.refused >= 1 and conn.tx_messages == 5
