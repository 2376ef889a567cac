"""The autopilot behind a TCP server (ArduPilot SITL's tcp:5760, mavlink-router's
TCP server, a serial-to-TCP bridge): one non-blocking client socket that
reconnects.

Connecting never blocks: the socket connects in the background and
`loop.add_writer` says when it is done. A refused or failed attempt is tried
again after 0.5 s, doubling to 5 s; a connection the other end closes or resets
is reported with one status line and made again the same way, with one status
line when it is back. The host name is resolved once, at start (as for UDP).
"""
from __future__ import annotations

import asyncio
import errno
import socket
import time
from typing import Callable

from onboard.link.endpoint import TcpEndpoint
from onboard.link.transport import StreamLink, os_error_text, resolve

_RECV_BYTES = 65536
_RETRY_INITIAL_S = 0.5
_RETRY_MAX_S = 5.0


class TcpTransport(StreamLink):
    END_OF_STREAM = "closed by the other end"

    def __init__(self, endpoint: TcpEndpoint, emit: Callable[..., None],
                 wall_clock: Callable[[], float] = time.monotonic):
        super().__init__(emit, wall_clock, retry_initial_s=_RETRY_INITIAL_S, retry_max_s=_RETRY_MAX_S)
        self.endpoint = endpoint
        self.sock: socket.socket | None = None
        self._connecting: socket.socket | None = None
        self._address: tuple[str, int] | None = None
        self._lost_since: float | None = None
        self._last_error = ""
        self.connects = 0

    @property
    def description(self) -> str:
        return self.endpoint.describe()

    def silence_hint(self) -> str:
        return "" if self.sock is not None or not self._last_error else f"TCP: {self._last_error}"

    def open(self, loop: asyncio.AbstractEventLoop, on_readable: Callable[[], None]) -> None:
        ep = self.endpoint
        self._address = resolve(ep.host, ep.port, socket.SOCK_STREAM, ep.describe())
        self._loop, self._on_readable = loop, on_readable
        self._lost_since = self.wall()
        self._connect()

    def close(self) -> None:
        self._abandon_attempt()
        super().close()

    # ------------------------------------------------------------------ connecting
    def _connect(self) -> None:
        self._retry = None
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setblocking(False)
        code = sock.connect_ex(self._address)
        if code not in (0, errno.EINPROGRESS):
            sock.close()
            self._attempt_failed(OSError(code, "connect"))
            return
        self._connecting = sock
        self._loop.add_writer(sock.fileno(), self._connect_done)

    def _connect_done(self) -> None:
        sock, self._connecting = self._connecting, None
        if sock is None:
            return
        self._loop.remove_writer(sock.fileno())
        code = sock.getsockopt(socket.SOL_SOCKET, socket.SO_ERROR)
        if code != 0:
            sock.close()
            self._attempt_failed(OSError(code, "connect"))
            return
        try:
            sock.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        except OSError:
            pass
        self.sock = sock
        self.connects += 1
        self._reset_backoff()
        self._last_error = ""
        self._attach(sock.fileno(), sock.send)
        waited = self.wall() - self._lost_since if self._lost_since is not None else 0.0
        self._lost_since = None
        if self.connects == 1:
            self.emit("tcp_connected", f"connected to {self.description}", address=self.description,
                      after_s=round(waited, 3), reconnect=False)
        else:
            self.emit("tcp_connected", f"TCP connection to {self.description} back after {waited:.1f} s",
                      address=self.description, after_s=round(waited, 3), reconnect=True)

    def _attempt_failed(self, exc: OSError) -> None:
        if exc.errno == errno.ECONNREFUSED:
            self.refused += 1
        self._last_error = os_error_text(exc)
        self._retry_later(self._connect)

    def _abandon_attempt(self) -> None:
        sock, self._connecting = self._connecting, None
        if sock is not None:
            if self._loop is not None:
                self._loop.remove_writer(sock.fileno())
            sock.close()

    def _release(self) -> None:
        self._detach()
        sock, self.sock = self.sock, None
        if sock is not None:
            sock.close()

    def _lost(self, reason: str) -> None:
        if self.sock is None:
            return
        self._release()
        self._lost_since = self.wall()
        self._last_error = reason
        self.emit("tcp_lost", f"TCP connection to {self.description} lost ({reason}); reconnecting",
                  address=self.description, reason=reason)
        self._retry_later(self._connect, delay_s=self.retry_initial_s)

    # ------------------------------------------------------------------ bytes
    def read(self) -> tuple[bytes, str] | None:
        sock = self.sock
        if sock is None:
            return None
        return self._read_chunk(lambda: sock.recv(_RECV_BYTES), self.description)
