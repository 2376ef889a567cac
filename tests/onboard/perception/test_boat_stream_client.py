"""The perception stream client over a real TCP socket on 127.0.0.1: packets
torn into pieces, drain() seeing what was written before it was called, the
peer not being there yet, connections that close, corrupt packets, and
subscribers that raise. Nothing may crash or print a traceback."""
from __future__ import annotations

import asyncio
import socket
import struct
import time

import pytest

from onboard.perception.stream_client import PerceptionStreamClient
from onboard.perception.wire import encode_packet

pytestmark = pytest.mark.timeout(30)


class Events:
    def __init__(self):
        self.items: list[tuple[str, str | None, dict]] = []
        self.errors: list[tuple[str, BaseException]] = []

    def emit(self, event, message=None, **fields):
        self.items.append((event, message, fields))

    def on_error(self, where, exc):
        self.errors.append((where, exc))

    def names(self):
        return [e for e, _, _ in self.items]


def listener(port: int = 0) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    s.bind(("127.0.0.1", port))
    s.listen(4)
    s.setblocking(False)
    return s


async def accept(server: socket.socket, timeout_s: float = 5.0) -> socket.socket:
    deadline = time.monotonic() + timeout_s
    while True:
        try:
            conn, _ = server.accept()
            conn.setblocking(True)
            conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            return conn
        except BlockingIOError:
            if time.monotonic() > deadline:
                raise AssertionError("the client never connected")
            await asyncio.sleep(0.005)


async def until(predicate, timeout_s: float = 5.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.005)


def observations(t_ms: int, *ids: int) -> bytes:
    return encode_packet({"type": "observations", "time_boot_ms": t_ms,
                          "records": [{"neighbour_id": j, "tag_id": 10 * j, "x_fwd_m": float(j),
                                       "y_stbd_m": 0.0, "cov_m2": [1e-4, 0.0, 1e-4]} for j in ids]})


def make_client(port: int, events: Events, **kw) -> PerceptionStreamClient:
    kw.setdefault("retry_initial_s", 0.02)
    kw.setdefault("retry_max_s", 0.1)
    return PerceptionStreamClient(f"tcp:127.0.0.1:{port}", events.emit, events.on_error, **kw)


class Stream:
    """A client for a listening socket on 127.0.0.1 (the simulator's side of the
    stream), and every connection it accepted, closed together."""

    def __init__(self):
        self.server = listener()
        self.events = Events()
        self.client = make_client(self.server.getsockname()[1], self.events)
        self.conns: list[socket.socket] = []

    async def connect(self) -> socket.socket:
        """Start the client (subscribe first) and accept its connection."""
        self.client.start(asyncio.get_running_loop())
        return await self.accept()

    async def accept(self) -> socket.socket:
        conn = await accept(self.server)
        self.conns.append(conn)
        await until(lambda: self.client.connected)
        return conn

    async def close(self) -> None:
        await self.client.close()
        for conn in self.conns:
            conn.close()
        self.server.close()


def test_torn_packets_are_reassembled_and_dispatched_by_type():
    async def main():
        stream = Stream()
        client, events = stream.client, stream.events
        got, frames = [], []
        client.subscribe("observations", got.append)
        client.subscribe("frame", frames.append)
        conn = await stream.connect()
        data = (observations(100, 2, 3) + encode_packet({"type": "frame", "time_boot_ms": 100}, b"\x01" * 5000)
                + encode_packet({"type": "mystery", "time_boot_ms": 100}) + observations(200, 4))
        for i in range(0, len(data), 7):                  # 7-byte pieces, each its own segment
            conn.sendall(data[i:i + 7])
            if i % 700 == 0:
                await asyncio.sleep(0)
        await until(lambda: len(got) == 2)
        assert [p.time_boot_ms for p in got] == [100, 200]
        assert [r["neighbour_id"] for r in got[0].header["records"]] == [2, 3]
        assert len(frames) == 1 and frames[0].payload == b"\x01" * 5000
        assert client.unhandled == {"mystery": 1}
        await stream.close()
        assert events.names() == ["perception_connected"] and not events.errors
    asyncio.run(main())


def test_drain_sees_what_was_written_before_it_was_called():
    """The determinism contract: no event-loop iteration between the write and
    drain(); drain() alone must pick the packet up, every time."""
    async def main():
        stream = Stream()
        client = stream.client
        got = []
        client.subscribe("observations", got.append)
        conn = await stream.connect()
        for k in range(300):
            conn.sendall(observations(k * 100, 2))        # then straight to drain(), no await
            assert client.drain() == 1, f"packet {k} not seen by drain()"
            assert got[-1].time_boot_ms == k * 100
            assert client.drain() == 0                    # nothing more: returns at once
        await stream.close()
    asyncio.run(main())


def test_no_stream_yet_is_reported_in_one_line_then_it_connects():
    async def main():
        probe = listener()
        port = probe.getsockname()[1]
        probe.close()                                     # nobody listens there now
        events = Events()
        client = make_client(port, events, notice_after_s=0.05)
        client.start(asyncio.get_running_loop())
        assert not await client.wait_connected(0.3)
        waiting = [m for e, m, _ in events.items if e == "perception_waiting"]
        assert waiting and waiting[0].startswith(f"no perception stream at tcp:127.0.0.1:{port} yet")
        assert "connection refused" in waiting[0] and "\n" not in waiting[0]
        server = listener(port)                           # the simulator comes up
        assert await client.wait_connected(3.0)
        conn = await accept(server)
        await client.close()
        conn.close()
        server.close()
        assert "perception_connected" in events.names() and not events.errors
    asyncio.run(main())


def test_a_closed_connection_is_reported_and_made_again():
    async def main():
        stream = Stream()
        client, events = stream.client, stream.events
        got = []
        client.subscribe("observations", got.append)
        conn = await stream.connect()
        conn.sendall(observations(100, 2) + observations(200, 2)[:5])   # and a torn tail
        await until(lambda: len(got) == 1)
        conn.close()                                      # the simulator restarts
        await until(lambda: "perception_lost" in events.names())
        conn = await stream.accept()
        conn.sendall(observations(300, 3))                # new connection, new decoder
        await until(lambda: len(got) == 2)
        assert got[-1].time_boot_ms == 300
        lost = [(m, f) for e, m, f in events.items if e == "perception_lost"][0]
        assert "closed by the other end" in lost[0]
        assert [f["reconnect"] for e, _, f in events.items if e == "perception_connected"] == [False, True]
        assert client.connects == 2
        await stream.close()
    asyncio.run(main())


@pytest.mark.parametrize("garbage", [
    struct.pack(">II", 0xFFFFFFF0, 0) + b"x" * 20,          # sizes out of range: out of step
    struct.pack(">II", 5, 0) + b"{bad}",                    # header not JSON
    struct.pack(">II", 2, 0) + b"[]",                       # header not an object
])
def test_a_corrupt_packet_resets_the_connection_and_is_logged_without_a_crash(garbage):
    async def main():
        stream = Stream()
        client, events = stream.client, stream.events
        got = []
        client.subscribe("observations", got.append)
        conn = await stream.connect()
        conn.sendall(observations(100, 2) + garbage + observations(200, 2))
        await until(lambda: "perception_corrupt" in events.names())
        corrupt = [m for e, m, _ in events.items if e == "perception_corrupt"][0]
        assert corrupt.startswith("corrupt packet on the perception stream") and "\n" not in corrupt
        assert client.resets == 1
        conn2 = await stream.accept()                     # it came back by itself
        conn2.sendall(observations(300, 4))
        await until(lambda: any(p.time_boot_ms == 300 for p in got))
        await stream.close()
        assert not events.errors
    asyncio.run(main())


def test_a_subscriber_that_raises_is_reported_and_the_stream_goes_on():
    async def main():
        stream = Stream()
        client, events = stream.client, stream.events
        got = []

        def bad(packet):
            if packet.time_boot_ms == 100:
                raise KeyError("records")
            got.append(packet)

        client.subscribe("observations", bad)
        conn = await stream.connect()
        conn.sendall(observations(100, 2) + observations(200, 2))
        await until(lambda: len(got) == 1)
        assert len(events.errors) == 1 and "observations" in events.errors[0][0]
        assert client.connected
        await stream.close()
    asyncio.run(main())


def test_drain_before_connecting_and_after_close_is_harmless():
    async def main():
        events = Events()
        client = make_client(9, events)                   # discard port: nobody there
        assert client.drain() == 0
        client.start(asyncio.get_running_loop())
        await asyncio.sleep(0.05)
        assert client.drain() == 0
        await client.close()
        assert client.drain() == 0
    asyncio.run(main())
