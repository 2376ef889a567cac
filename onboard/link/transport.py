"""What every way to the autopilot (UDP, TCP, serial) offers the MAVLink
connection, and what the byte-stream ones (TCP, serial) share: the non-blocking
output queue and the plumbing of a link that goes and comes back.

A transport is opened on the event loop with the connection's reader callback
and calls it whenever bytes wait (re-registering it itself when it reconnects
or reopens a device); `read()` hands out one chunk (a datagram, or whatever a
stream had) with where it came from, `write()` never blocks. `datagrams` says
whether a chunk is whole packets (UDP: parsed on its own) or a piece of a byte
stream (TCP, serial: parsed on from the last chunk).
"""
from __future__ import annotations

import asyncio
import os
import socket
import time
from typing import Callable

# A stream peer that stops reading (a serial device whose driver is wedged, a TCP
# server that stalled) may hold this much of our output; beyond it new output is
# dropped whole, as a UART would lose it, rather than growing without bound.
MAX_PENDING_BYTES = 64 * 1024


class LinkOpenError(Exception):
    """The link could not be set up at all (bad host, port in use, no permission); one-line message."""


def resolve(host: str, port: int, kind: int, description: str) -> tuple[str, int]:
    """The IPv4 address of host:port (looked up once, when the link opens)."""
    try:
        infos = socket.getaddrinfo(host, port, socket.AF_INET, kind)
    except socket.gaierror as exc:
        raise LinkOpenError(f"cannot resolve autopilot host {host!r} in {description} ({exc.strerror})") from None
    return infos[0][4]


class StreamOutput:
    """Bytes for a non-blocking file descriptor: written at once when the kernel
    takes them, the rest when the descriptor is writable again (loop.add_writer).
    `write_fd(data) -> int` writes what it can and raises OSError on failure."""

    def __init__(self, on_error: Callable[[OSError], None]):
        self.on_error = on_error
        self._loop: asyncio.AbstractEventLoop | None = None
        self._fd: int | None = None
        self._write_fd: Callable[[bytes], int] | None = None
        self._pending = bytearray()
        self.dropped_bytes = 0

    def attach(self, loop: asyncio.AbstractEventLoop, fd: int, write_fd: Callable[[bytes], int]) -> None:
        self.detach()
        self._loop, self._fd, self._write_fd = loop, fd, write_fd

    def detach(self) -> None:
        if self._fd is not None and self._pending and self._loop is not None:
            self._loop.remove_writer(self._fd)
        self.dropped_bytes += len(self._pending)
        self._pending.clear()
        self._fd = self._write_fd = None

    @property
    def attached(self) -> bool:
        return self._fd is not None

    def write(self, data: bytes) -> None:
        if self._fd is None:
            self.dropped_bytes += len(data)
            return
        if self._pending:
            if len(self._pending) + len(data) > MAX_PENDING_BYTES:
                self.dropped_bytes += len(data)
            else:
                self._pending += data
            return
        try:
            sent = self._write_fd(data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError as exc:
            self.on_error(exc)
            return
        if sent < len(data):
            self._pending += data[sent:]
            self._loop.add_writer(self._fd, self._flush)

    def _flush(self) -> None:
        try:
            sent = self._write_fd(bytes(self._pending))
        except (BlockingIOError, InterruptedError):
            return
        except OSError as exc:
            self.on_error(exc)
            return
        del self._pending[:sent]
        if not self._pending:
            self._loop.remove_writer(self._fd)


def os_error_text(exc: BaseException) -> str:
    """'input/output error' for an OSError, the exception's text otherwise."""
    if isinstance(exc, OSError) and exc.errno is not None:
        return os.strerror(exc.errno).lower()
    return str(exc) or type(exc).__name__


class StreamLink:
    """A byte-stream link that can be lost and made again (TCP, serial): the
    descriptor's reader and output, the retry timer with its doubling delay, and
    reads and writes that turn a failure into `_lost(reason)`. Subclasses open the
    descriptor, say what losing it means, and describe themselves."""

    datagrams = False               # a chunk is part of a byte stream: parsed on from the last
    max_write_bytes = 1 << 20

    def __init__(self, emit: Callable[..., None], wall_clock: Callable[[], float] = time.monotonic, *,
                 retry_initial_s: float, retry_max_s: float):
        self.emit = emit
        self.wall = wall_clock
        self.retry_initial_s = retry_initial_s
        self.retry_max_s = retry_max_s
        self._loop: asyncio.AbstractEventLoop | None = None
        self._on_readable: Callable[[], None] | None = None
        self._retry: asyncio.TimerHandle | None = None
        self._retry_s = retry_initial_s
        self._closed = False
        self._fd: int | None = None
        self.output = StreamOutput(self._write_failed)
        self.tx_errors = 0
        self.refused = 0

    def _attach(self, fd: int, write_fd: Callable[[bytes], int]) -> None:
        self._fd = fd
        self.output.attach(self._loop, fd, write_fd)
        self._loop.add_reader(fd, self._on_readable)

    def _detach(self) -> int | None:
        """Stop reading and writing the descriptor; returns it for the caller to close."""
        fd, self._fd = self._fd, None
        self.output.detach()
        if fd is not None and self._loop is not None:
            self._loop.remove_reader(fd)
        return fd

    def _retry_later(self, callback: Callable[[], None], delay_s: float | None = None) -> None:
        if self._closed or self._loop is None:
            return
        self._retry = self._loop.call_later(self._retry_s if delay_s is None else delay_s, callback)
        if delay_s is None:
            self._retry_s = min(self._retry_s * 2.0, self.retry_max_s)

    def _reset_backoff(self) -> None:
        self._retry_s = self.retry_initial_s

    def close(self) -> None:
        self._closed = True
        if self._retry is not None:
            self._retry.cancel()
            self._retry = None
        self._release()

    def _release(self) -> None:
        raise NotImplementedError

    def _lost(self, reason: str) -> None:
        raise NotImplementedError

    def _read_chunk(self, read: Callable[[], bytes], source) -> tuple[bytes, object] | None:
        """One read of whatever waits: None when nothing does, or the link was lost
        (an error, or the end of the stream)."""
        try:
            data = read()
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as exc:
            self._lost(f"read: {os_error_text(exc)}")
            return None
        if not data:
            self._lost(self.END_OF_STREAM)
            return None
        return data, source

    END_OF_STREAM = "read: end of file"

    def write(self, data: bytes) -> None:
        self.output.write(data)

    def _write_failed(self, exc: OSError) -> None:
        self.tx_errors += 1
        self._lost(f"write: {os_error_text(exc)}")

    def heard_autopilot(self, source) -> None:
        pass

    def supervise(self) -> None:
        pass
