"""MAVLink 2 over UDP that never blocks the event loop.

One non-blocking UDP socket; `loop.add_reader` calls `_on_readable` whenever
datagrams wait, which drains them all, parses them with pymavlink's MAVLink
parser and hands every message to the subscriber. There is no
`recv_match(blocking=True)` anywhere: nothing in the boat process waits on the
socket.

URLs (pymavlink's spelling):
  udpout:HOST:PORT  we send to HOST:PORT first and take replies on our own
                    ephemeral port (the autopilot emulator and mavlink-router's
                    UDP server endpoints answer whoever talks to them);
  udpin:HOST:PORT   we bind HOST:PORT and reply to whoever sent us the last packet
                    (a telemetry radio bridge or mavlink-router client endpoint).
"""
from __future__ import annotations

import asyncio
import errno
import socket
from contextlib import contextmanager
from typing import Callable, Iterator

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.config import parse_udp_url

# Bundled messages are packed into datagrams of at most this size (below the
# 1472-byte UDP payload of a 1500-byte Ethernet MTU: no IP fragmentation).
_MAX_BUNDLE_BYTES = 1400

# Read at most this many datagrams per wake-up so a flood cannot starve the
# other tasks (link supervision, log flushing); the reader fires again at once.
_MAX_DATAGRAMS_PER_WAKEUP = 2000


class LinkOpenError(Exception):
    """The socket could not be set up (bad host, port in use); one-line message."""


class MavlinkConnection:
    def __init__(self, url: str, source_system: int, source_component: int,
                 on_message: Callable[[object], None],
                 on_batch: Callable[[], None] | None = None):
        self.url = url
        self.scheme, self.host, self.port = parse_udp_url(url)
        self.on_message = on_message
        self.on_batch = on_batch
        # pymavlink's MAVLink object is the codec; we are its "file" (write()).
        self.mav = mavlink2.MAVLink(self, srcSystem=source_system, srcComponent=source_component)
        self.mav.robust_parsing = True      # bad bytes become BAD_DATA, never an exception
        self.sock: socket.socket | None = None
        self.peer: tuple[str, int] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.rx_messages = 0
        self.rx_bad = 0
        self.tx_messages = 0
        self.tx_errors = 0
        self.refused = 0            # ICMP port unreachable: nothing listens at the autopilot address
        self._bundle: list[bytes] | None = None
        self._connected = False
        # Sees every packet that crosses the link (onboard/tlog.py): .received(bytes), .sent(bytes)
        self.tap = None

    # -- lifecycle
    def open(self, loop: asyncio.AbstractEventLoop) -> None:
        try:
            infos = socket.getaddrinfo(self.host, self.port, socket.AF_INET, socket.SOCK_DGRAM)
        except socket.gaierror as exc:
            raise LinkOpenError(f"cannot resolve autopilot host {self.host!r} in {self.url} ({exc.strerror})") from None
        address = infos[0][4]
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        try:
            if self.scheme == "udpin":
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
                sock.bind(address)
            else:
                self.peer = address
        except OSError as exc:
            sock.close()
            raise LinkOpenError(f"cannot listen on {self.url} ({exc.strerror})") from None
        if self.scheme == "udpout":
            # A connected UDP socket hears the kernel's ICMP "port unreachable"
            # (ECONNREFUSED), which tells the crew nothing listens there; it also
            # ignores datagrams from anyone but the autopilot. If the network is
            # not up yet (boot), stay unconnected and keep sending anyway.
            try:
                sock.connect(address)
                self._connected = True
            except OSError:
                self._connected = False
        self.sock = sock
        self._loop = loop
        loop.add_reader(sock.fileno(), self._on_readable)

    def close(self) -> None:
        if self.sock is not None:
            if self._loop is not None:
                self._loop.remove_reader(self.sock.fileno())
            self.sock.close()
            self.sock = None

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
        chunk = b""
        for part in parts:
            if chunk and len(chunk) + len(part) > _MAX_BUNDLE_BYTES:
                self._sendto(chunk)
                chunk = b""
            chunk += part
        if chunk:
            self._sendto(chunk)

    def write(self, buf: bytes) -> None:
        """Called by pymavlink's MAVLink.send(), once per packet; never blocks (UDP, non-blocking)."""
        if self.tap is not None:
            self.tap.sent(buf)
        if self._bundle is not None:
            self._bundle.append(bytes(buf))
            return
        self._sendto(buf)

    def _sendto(self, buf: bytes) -> None:
        if self.sock is None or self.peer is None:
            return
        try:
            if self._connected:
                self.sock.send(buf)
            else:
                self.sock.sendto(buf, self.peer)
        except BlockingIOError:
            self.tx_errors += 1     # socket buffer full: drop, the next tick sends again
        except ConnectionRefusedError:
            self.refused += 1
        except OSError:
            self.tx_errors += 1     # e.g. network down on a real boat; supervision reports it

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
            self._drain()

    def _drain(self) -> None:
        sock = self.sock
        if sock is None:
            return
        got_any = False
        for _ in range(_MAX_DATAGRAMS_PER_WAKEUP):
            try:
                data, sender = sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                break
            except ConnectionRefusedError:
                # Linux reports an earlier ICMP "port unreachable" on the next recv.
                self.refused += 1
                continue
            except OSError as exc:
                if exc.errno in (errno.EAGAIN, errno.EWOULDBLOCK):
                    break
                self.tx_errors += 1
                break
            if self.scheme == "udpin":
                self.peer = sender
            self._start_datagram()
            messages = self.mav.parse_buffer(data) or []
            for msg in messages:
                if msg.get_type() == "BAD_DATA":
                    self.rx_bad += 1
                    continue
                self.rx_messages += 1
                if self.tap is not None:
                    self.tap.received(msg.get_msgbuf())
                got_any = True
                self.on_message(msg)
        if got_any and self.on_batch is not None:
            self.on_batch()
