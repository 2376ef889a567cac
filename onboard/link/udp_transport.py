"""The autopilot over UDP: one non-blocking socket, read with `loop.add_reader`.

udpout  we send to HOST:PORT first and take replies on our own ephemeral port
        (the autopilot emulator and mavlink-router's UDP server endpoints answer
        whoever talks to them). The socket is `connect()`ed, so the kernel's ICMP
        "port unreachable" is seen and counted, and datagrams from anyone else
        are dropped by the kernel.
udpin   we bind HOST:PORT alone (no SO_REUSEADDR: a second process on the port
        is an error at start, not a silent share of the datagrams) and answer
        the address the autopilot's own messages come from, locked to its
        system and component id; a GCS or another vehicle on the same port
        never becomes the peer.
"""
from __future__ import annotations

import asyncio
import errno
import socket
from typing import Callable

from onboard.link.endpoint import UdpEndpoint
from onboard.link.transport import LinkOpenError, resolve

_RECV_BYTES = 65535


class UdpTransport:
    datagrams = True                # every read is whole packets: parsed on its own
    # Bundled messages are packed into datagrams of at most this size (below the
    # 1472-byte UDP payload of a 1500-byte Ethernet MTU: no IP fragmentation).
    max_write_bytes = 1400

    def __init__(self, endpoint: UdpEndpoint, emit: Callable[..., None]):
        self.endpoint = endpoint
        self.emit = emit
        self.sock: socket.socket | None = None
        self.peer: tuple[str, int] | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._connected = False
        self.tx_errors = 0
        self.refused = 0            # ICMP port unreachable: nothing listens at the autopilot address

    @property
    def description(self) -> str:
        return self.endpoint.describe()

    def silence_hint(self) -> str:
        return "nothing listens there: ICMP port unreachable" if self.refused else ""

    def open(self, loop: asyncio.AbstractEventLoop, on_readable: Callable[[], None]) -> None:
        ep = self.endpoint
        address = resolve(ep.host, ep.port, socket.SOCK_DGRAM, ep.describe())
        sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        sock.setblocking(False)
        if ep.listen:
            try:
                sock.bind(address)
            except OSError as exc:
                sock.close()
                busy = ("; another process listens on this port (mavlink-router, MAVProxy or a second "
                        "boat process?)" if exc.errno == errno.EADDRINUSE else "")
                raise LinkOpenError(f"cannot listen on {ep.describe()} ({exc.strerror}){busy}") from None
        else:
            self.peer = address
            # If the network is not up yet (boot), stay unconnected and keep sending anyway.
            try:
                sock.connect(address)
                self._connected = True
            except OSError:
                self._connected = False
        self.sock = sock
        self._loop = loop
        loop.add_reader(sock.fileno(), on_readable)

    def close(self) -> None:
        if self.sock is not None:
            if self._loop is not None:
                self._loop.remove_reader(self.sock.fileno())
            self.sock.close()
            self.sock = None

    def heard_autopilot(self, source: tuple[str, int]) -> None:
        """A message from the autopilot's own system and component came from `source`."""
        if not self.endpoint.listen or source == self.peer:
            return
        previous, self.peer = self.peer, source
        if previous is None:
            self.emit("udpin_locked", None, address=f"{source[0]}:{source[1]}")
        else:
            self.emit("udpin_moved", f"autopilot now heard at {source[0]}:{source[1]} (was "
                      f"{previous[0]}:{previous[1]}); answering there",
                      address=f"{source[0]}:{source[1]}", previous=f"{previous[0]}:{previous[1]}")

    def supervise(self) -> None:
        pass

    def write(self, data: bytes) -> None:
        if self.sock is None or self.peer is None:
            return
        try:
            if self._connected:
                self.sock.send(data)
            else:
                self.sock.sendto(data, self.peer)
        except BlockingIOError:
            self.tx_errors += 1     # socket buffer full: drop, the next tick sends again
        except ConnectionRefusedError:
            self.refused += 1
        except OSError:
            self.tx_errors += 1     # e.g. network down on a real boat; supervision reports it

    def read(self) -> tuple[bytes, tuple[str, int]] | None:
        """One waiting datagram and its sender, or None when none waits."""
        sock = self.sock
        while sock is not None:
            try:
                return sock.recvfrom(_RECV_BYTES)
            except (BlockingIOError, InterruptedError):
                return None
            except ConnectionRefusedError:
                # Linux reports an earlier ICMP "port unreachable" on the next recv.
                self.refused += 1
                continue
            except OSError as exc:
                if exc.errno not in (errno.EAGAIN, errno.EWOULDBLOCK):
                    self.tx_errors += 1
                return None
        return None
