"""MAVLink 2 to the autopilot that never blocks the event loop.

The transport (onboard/link/udp_transport.py, tcp_transport.py,
serial_transport.py, chosen by the connection string, onboard/link/endpoint.py)
calls `_on_readable` whenever bytes wait; it drains them all, parses them with
pymavlink's MAVLink parser and hands every message to the subscriber. There is
no `recv_match(blocking=True)` anywhere: nothing in the boat process waits on
the link. Everything received passes `_receive`, everything sent passes
`_transmit`: one place each way.

A UDP datagram holds whole packets and is parsed on its own; TCP and serial are
byte streams, parsed on from one read to the next.
"""
from __future__ import annotations

import asyncio
from contextlib import contextmanager
from typing import Callable, Iterator

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.endpoint import SerialEndpoint, TcpEndpoint, UdpEndpoint, parse_endpoint
from onboard.link.serial_transport import SerialTransport
from onboard.link.tcp_transport import TcpTransport
from onboard.link.transport import LinkOpenError
from onboard.link.udp_transport import UdpTransport

__all__ = ["LinkOpenError", "MavlinkConnection"]

# Read at most this many datagrams (or stream chunks) per wake-up so a flood cannot
# starve the other tasks (link supervision, log flushing); the reader fires again at once.
_MAX_READS_PER_WAKEUP = 2000


def _make_transport(url: str, emit: Callable[..., None]):
    endpoint = parse_endpoint(url)
    if isinstance(endpoint, UdpEndpoint):
        return UdpTransport(endpoint, emit)
    if isinstance(endpoint, TcpEndpoint):
        return TcpTransport(endpoint, emit)
    if isinstance(endpoint, SerialEndpoint):
        return SerialTransport(endpoint, emit)
    raise TypeError(f"not an endpoint: {endpoint!r}")


def _no_events(event: str, message: str | None = None, **fields) -> None:
    pass


class MavlinkConnection:
    """`autopilot` is the (system id, component id) whose messages tell a `udpin`
    link where to answer; `emit(event, message, **fields)` gets the transport's
    events (a serial device gone and back, a TCP connection lost)."""

    def __init__(self, url: str, source_system: int, source_component: int,
                 on_message: Callable[[object], None],
                 on_batch: Callable[[], None] | None = None, *,
                 autopilot: tuple[int, int] | None = None,
                 emit: Callable[..., None] = _no_events):
        self.url = url
        self.transport = _make_transport(url, emit)
        self.on_message = on_message
        self.on_batch = on_batch
        self.autopilot = autopilot
        # pymavlink's MAVLink object is the codec; we are its "file" (write()).
        self.mav = mavlink2.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True      # bad bytes become BAD_DATA, never an exception
        self.source = None                  # where the message being dispatched came from
        self.rx_messages = 0
        self.rx_bad = 0
        self.tx_messages = 0
        self._bundle: list[bytes] | None = None
        self._connected = False
        # Sees every packet that crosses the link (onboard/tlog.py): .received(bytes), .sent(bytes)
        self.tap = None

    @property
    def refused(self) -> int:
        """ICMP port unreachable / connection refused: nothing listens at the autopilot address."""
        return self.transport.refused

    @property
    def tx_errors(self) -> int:
        return self.transport.tx_errors

    def source_text(self, source=None) -> str:
        """Where a message came from, for people: '127.0.0.1:5760', '/dev/ttyACM0'."""
        source = self.source if source is None else source
        if isinstance(source, tuple):
            return f"{source[0]}:{source[1]}"
        return str(source)

    def silence_hint(self) -> str:
        """Why nothing may be heard ('' when the transport knows of no reason)."""
        return self.transport.silence_hint()

    # -- lifecycle
    def open(self, loop: asyncio.AbstractEventLoop) -> None:
        self.transport.open(loop, self._on_readable)

    def close(self) -> None:
        self.transport.close()

    def supervise(self) -> None:
        """Every ~0.2 s of wall time: a serial device checks its path still names it."""
        self.transport.supervise()

    # -- sending
    @contextmanager
    def bundle(self) -> Iterator[None]:
        """Everything sent inside goes out together, as few datagrams as fit.

        MAVLink is a byte stream, so several packets in one datagram are fine for
        every receiver (ArduPilot, mavlink-router, pymavlink). It matters for the
        simulator's lockstep, which counts the companion's messages as its answer
        to a step: a tick's command and its extras (heartbeat, mode/arm requests)
        must arrive in the same read, or the extras would count as a premature
        answer to the next step."""
        if self._bundle is not None:        # nested: the outer bundle sends
            yield
            return
        self._bundle = []
        try:
            yield
        finally:
            parts, self._bundle = self._bundle, None
            self._send_parts(parts)

    def flush_bundle(self) -> None:
        """Send what the open bundle holds now and keep bundling: a tick's command
        leaves as soon as it is complete, before the tick's logging."""
        if self._bundle:
            parts, self._bundle = self._bundle, []
            self._send_parts(parts)

    def _send_parts(self, parts: list[bytes]) -> None:
        limit = self.transport.max_write_bytes
        chunk = b""
        for part in parts:
            if chunk and len(chunk) + len(part) > limit:
                self._transmit(chunk)
                chunk = b""
            chunk += part
        if chunk:
            self._transmit(chunk)

    def write(self, buf: bytes) -> None:
        """Called by pymavlink's MAVLink.send(), once per packet; never blocks."""
        if self.tap is not None:
            self.tap.sent(buf)
        if self._bundle is not None:
            self._bundle.append(bytes(buf))
            return
        self._transmit(bytes(buf))

    def _transmit(self, data: bytes) -> None:
        """Every byte to the autopilot leaves here."""
        self.transport.write(data)

    def send(self, msg) -> None:
        self.mav.send(msg)
        self.tx_messages += 1

    # -- receiving
    def _start_datagram(self) -> None:
        """Parse every datagram on its own. Senders put whole packets in a datagram,
        so bytes left over from the previous one are garbage; a stream parser would
        instead take them as the start of a packet and swallow the next datagrams
        (up to 280 bytes) before it resynchronises."""
        if self.mav.buf_len() > 0:
            self.rx_bad += 1
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink2.HEADER_LEN_V1 + 2

    def _on_readable(self) -> None:
        # Whatever the handlers send in answer to this batch leaves as one bundle.
        with self.bundle():
            got_any = False
            for _ in range(_MAX_READS_PER_WAKEUP):
                chunk = self.transport.read()
                if chunk is None:
                    break
                got_any = self._receive(*chunk) or got_any
            if got_any and self.on_batch is not None:
                self.on_batch()

    def _receive(self, data: bytes, source) -> bool:
        """Every byte from the autopilot arrives here. True if it completed a message."""
        if self.transport.datagrams:
            self._start_datagram()
        messages = self.mav.parse_buffer(data) or []
        got_any = False
        for msg in messages:
            if msg.get_type() == "BAD_DATA":
                self.rx_bad += 1
                continue
            self.rx_messages += 1
            if self.tap is not None:
                self.tap.received(msg.get_msgbuf())
            got_any = True
            if self.autopilot is not None and (msg.get_srcSystem(), msg.get_srcComponent()) == self.autopilot:
                self.transport.heard_autopilot(source)
            self.source = source
            self.on_message(msg)
        return got_any
