"""The boat's end of the perception stream (onboard/perception/wire.py): one TCP
connection to the simulator (or, on a boat, the camera service), read without
ever blocking the event loop.

- Connecting: an asyncio task connects (non-blocking socket, loop.sock_connect)
  and, when the peer is not there, retries with doubling delays up to
  `retry_max_s`, saying so once after `notice_after_s` and then every
  `_REPEAT_S`: "no perception stream at tcp:127.0.0.1:14551 yet (waited 3 s:
  connection refused); still trying". Never a traceback. A connection that
  closes or fails is reported and re-established the same way.
- Reading: the connected socket is registered with loop.add_reader; the
  callback and `drain()` read every byte already in the socket buffer (never
  waiting for more), feed them to wire.PacketDecoder and hand each whole packet
  to the subscribers of its `type` (`observations` -> the neighbour table;
  `frame` -> the camera pipeline).
- DETERMINISM CONTRACT. The simulator writes the packet of an instant before
  that instant's MAVLink telemetry, and the boat process calls `drain()` at the
  start of every control tick, before it computes. So the packets a tick uses
  are exactly those sent before its telemetry, whichever of the two sockets the
  event loop happened to serve first.
- A packet that cannot be decoded (wire.WireError) means the byte stream is out
  of step: there is no way to find the next packet boundary in it, so the
  connection is dropped (the event is logged) and a new one made; the server
  starts every new connection at a packet boundary. A subscriber that raises is
  reported through `on_error` and the stream goes on.

Wall time is used only to pace reconnection and notices; packet times are the
autopilot's (the header's time_boot_ms), for the subscribers to interpret.
"""
from __future__ import annotations

import asyncio
import errno
import os
import socket
import time
from typing import Callable

from onboard.perception.config import parse_tcp_url
from onboard.perception.wire import Packet, PacketDecoder, WireError

_REPEAT_S = 5.0                 # repeat "no perception stream yet" / "still lost" this often
_RECV_BYTES = 1 << 16
# A wake-up reads at most this much, so a flood (camera frames) cannot starve the
# autopilot link; the reader fires again at once for the rest. drain() has no cap:
# a tick must see everything that is there.
_MAX_BYTES_PER_WAKEUP = 8 << 20

Subscriber = Callable[[Packet], None]


def _reason(exc: BaseException) -> str:
    if isinstance(exc, asyncio.TimeoutError):
        return "no answer"
    if isinstance(exc, ConnectionRefusedError):
        return "connection refused"
    if isinstance(exc, OSError) and exc.errno is not None:
        return os.strerror(exc.errno).lower()
    return f"{type(exc).__name__}: {exc}"


class PerceptionStreamClient:
    """emit(event, message, **fields) gets every event (message: a line for people,
    or None); on_error(where, exc) gets exceptions raised by subscribers."""

    def __init__(self, url: str, emit: Callable[..., None],
                 on_error: Callable[[str, BaseException], None] | None = None, *,
                 retry_initial_s: float = 0.1, retry_max_s: float = 1.0,
                 notice_after_s: float = 1.0, connect_timeout_s: float = 2.0,
                 wall_clock: Callable[[], float] = time.monotonic):
        self.url = url
        self.host, self.port = parse_tcp_url(url)
        self.emit = emit
        self.on_error = on_error
        self.retry_initial_s = retry_initial_s
        self.retry_max_s = retry_max_s
        self.notice_after_s = notice_after_s
        self.connect_timeout_s = connect_timeout_s
        self.wall = wall_clock
        self._subscribers: dict[str, list[Subscriber]] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._task: asyncio.Task | None = None
        self._sock: socket.socket | None = None
        self._decoder = PacketDecoder()
        self._lost: asyncio.Future | None = None
        self._connected_event: asyncio.Event | None = None
        self._closing = False
        self.connects = 0
        self.resets = 0                 # connections dropped because of a corrupt packet
        self.packets = 0
        self.bytes = 0
        self.unhandled: dict[str, int] = {}     # packets of types nobody subscribed to

    # ------------------------------------------------------------------ subscribers
    def subscribe(self, kind: str, callback: Subscriber) -> None:
        """callback(packet) for every packet whose header type is `kind`."""
        self._subscribers.setdefault(kind, []).append(callback)

    @property
    def connected(self) -> bool:
        return self._sock is not None

    # ------------------------------------------------------------------ lifecycle
    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        self._connected_event = asyncio.Event()
        self._task = loop.create_task(self._run(), name=f"perception {self.url}")

    async def wait_connected(self, timeout_s: float) -> bool:
        """True as soon as the stream is connected, False after timeout_s (wall)."""
        if self.connected:
            return True
        if self._connected_event is None or timeout_s <= 0:
            return False
        try:
            await asyncio.wait_for(self._connected_event.wait(), timeout_s)
        except asyncio.TimeoutError:
            return False
        return self.connected

    async def close(self) -> None:
        self._closing = True
        self._teardown()
        if self._lost is not None and not self._lost.done():
            self._lost.set_result("closed")
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)

    async def _run(self) -> None:
        loop = self._loop
        delay = self.retry_initial_s
        waiting_since = self.wall()
        next_notice = waiting_since + self.notice_after_s
        ever_connected = False
        while not self._closing:
            sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            sock.setblocking(False)
            try:
                await asyncio.wait_for(loop.sock_connect(sock, (self.host, self.port)),
                                       self.connect_timeout_s)
            except asyncio.CancelledError:
                sock.close()
                raise
            except (OSError, asyncio.TimeoutError) as exc:
                sock.close()
                now = self.wall()
                if now >= next_notice:
                    next_notice = now + _REPEAT_S
                    waited = now - waiting_since
                    if ever_connected:
                        self.emit("perception_still_lost", f"perception stream at {self.url} still not back "
                                  f"(lost {waited:.0f} s ago: {_reason(exc)}); retrying",
                                  url=self.url, lost_s=round(waited, 1), error=_reason(exc))
                    else:
                        self.emit("perception_waiting", f"no perception stream at {self.url} yet "
                                  f"(waited {waited:.0f} s: {_reason(exc)}); still trying",
                                  url=self.url, waited_s=round(waited, 1), error=_reason(exc))
                await asyncio.sleep(delay)
                delay = min(delay * 2.0, self.retry_max_s)
                continue
            self._attach(sock)
            after = self.wall() - waiting_since
            if ever_connected:
                self.emit("perception_connected", f"perception stream at {self.url} back after {after:.1f} s",
                          url=self.url, after_s=round(after, 3), reconnect=True)
            else:
                self.emit("perception_connected", f"perception stream connected at {self.url}",
                          url=self.url, after_s=round(after, 3), reconnect=False)
            ever_connected = True
            delay = self.retry_initial_s
            self._lost = loop.create_future()
            reason = await self._lost
            if self._closing:
                return
            self.emit("perception_lost", f"perception stream at {self.url} lost ({reason}); reconnecting",
                      url=self.url, reason=reason)
            waiting_since = self.wall()
            next_notice = waiting_since + self.notice_after_s

    def _attach(self, sock: socket.socket) -> None:
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        self._sock = sock
        self._decoder = PacketDecoder()
        self.connects += 1
        self._loop.add_reader(sock.fileno(), self._on_readable)
        self._connected_event.set()

    def _teardown(self) -> None:
        sock, self._sock = self._sock, None
        if sock is not None:
            if self._loop is not None:
                self._loop.remove_reader(sock.fileno())
            sock.close()
        if self._connected_event is not None:
            self._connected_event.clear()

    def _drop(self, reason: str) -> None:
        """The connection is unusable: close it and let _run make a new one."""
        self._teardown()
        if self._lost is not None and not self._lost.done():
            self._lost.set_result(reason)

    # ------------------------------------------------------------------ reading
    def _on_readable(self) -> None:
        self._read(_MAX_BYTES_PER_WAKEUP)

    def drain(self) -> int:
        """Read and dispatch everything already in the socket buffer; never waits.
        Returns the number of packets dispatched. Call at the start of a control tick."""
        return self._read(None)

    def _read(self, limit: int | None) -> int:
        dispatched = 0
        taken = 0
        while self._sock is not None and (limit is None or taken < limit):
            try:
                data = self._sock.recv(_RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    break
                self._drop(_reason(exc))
                break
            if not data:
                self._drop("closed by the other end")
                break
            taken += len(data)
            self.bytes += len(data)
            try:
                packets = self._decoder.feed(data)
            except WireError as exc:
                self.resets += 1
                self.emit("perception_corrupt", f"corrupt packet on the perception stream ({exc}); "
                          "resetting the connection", url=self.url, error=str(exc))
                self._drop(f"corrupt packet: {exc}")
                break
            for packet in packets:
                self._dispatch(packet)
                dispatched += 1
        return dispatched

    def _dispatch(self, packet: Packet) -> None:
        self.packets += 1
        subscribers = self._subscribers.get(packet.kind)
        if not subscribers:
            self.unhandled[packet.kind] = self.unhandled.get(packet.kind, 0) + 1
            return
        for callback in subscribers:
            try:
                callback(packet)
            except Exception as exc:          # one bad packet or handler must not stop the stream
                if self.on_error is not None:
                    self.on_error(f"perception {packet.kind!r} packet", exc)
