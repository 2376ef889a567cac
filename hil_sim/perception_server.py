"""The simulator's end of a boat's perception stream (onboard/perception/wire.py):
a non-blocking TCP server that sends packets to every connected client.

The runner sends a packet before the MAVLink telemetry of the same instant; a
boat process drains this socket at each control tick before it computes, so the
records it uses at a tick never depend on how the two sockets' data happened to
be scheduled. "Sent" means in the boat's socket, not only in ours: a camera
frame is larger than what TCP puts in flight at once, and its tail would wait in
this end's send queue while the boat ticked on the instant's telemetry without
it (and the kernel may hold even a small packet back for a moment to coalesce
it with the next). So a send waits, up to `wait_s`, until the kernel has
transmitted every byte of every client's send queue. On loopback a
transmitted segment is in the peer's receive queue before the datagrams sent
after it (the same in-order delivery the MAVLink side relies on). It does not wait for the peer's
acknowledgement: a boat never sends on this socket, so its kernel acknowledges
only when the boat process runs and reads (or on the 40 ms delayed-ACK timer),
and waiting for that put every boat's scheduling, one boat at a time, on the
simulator's path."""
from __future__ import annotations

import fcntl
import select
import socket
import struct
import time

from onboard.perception.wire import encode_packet

# A client that cannot keep up (not reading) is dropped rather than let the
# simulator's memory grow without bound.
MAX_BUFFERED_BYTES = 32 << 20


# How often to look at a send queue that still holds bytes: the reader is a
# process on this machine, so the queue empties within a scheduler slice or two.
_QUEUE_POLL_S = 0.0002


# Linux's SIOCOUTQNSD (linux/sockios.h): bytes in the send queue not yet sent.
_SIOCOUTQNSD = 0x894B


def _unsent_bytes(sock: socket.socket) -> int:
    """Bytes in the socket's send queue the kernel has not yet transmitted
    (SIOCOUTQNSD); 0 where the ioctl is not there: a send then waits only until
    the kernel has taken its bytes."""
    try:
        return struct.unpack("i", fcntl.ioctl(sock.fileno(), _SIOCOUTQNSD, b"\0\0\0\0"))[0]
    except OSError:
        return 0


def _peer_closed(sock: socket.socket) -> bool:
    """Whether the peer has closed its end: the socket reads as end-of-stream
    (boats send nothing on it) or is in error."""
    try:
        readable, _, _ = select.select([sock], [], [], 0.0)
        return bool(readable) and sock.recv(1, socket.MSG_PEEK) == b""
    except (OSError, ValueError):
        return True


# While waiting for a send queue to empty, look this often whether the peer is gone.
_PEER_CHECK_S = 0.1


def _wait_until_taken(sock: socket.socket, deadline: float) -> bool:
    """Wait until every byte queued so far has been transmitted to the peer
    (False at the deadline, or as soon as the peer is gone: its bytes will never
    be taken)."""
    next_check = time.monotonic() + _PEER_CHECK_S
    while _unsent_bytes(sock) > 0:
        now = time.monotonic()
        if now >= deadline:
            return False
        if now >= next_check:
            if _peer_closed(sock):
                return False
            next_check = now + _PEER_CHECK_S
        time.sleep(_QUEUE_POLL_S)
    return True


class PerceptionServer:
    def __init__(self, host: str, port: int, wait_s: float = 2.0):
        self.wait_s = wait_s
        self.address = (host, port)
        self._listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        self._listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        self._listener.bind(self.address)
        self._listener.listen(4)
        self._listener.setblocking(False)
        self._clients: list[tuple[socket.socket, bytearray]] = []
        self.packets_sent = 0
        self.unconfirmed_sends = 0      # sends whose bytes were not all taken within wait_s
        self._next_accept_wall = 0.0

    @property
    def client_count(self) -> int:
        return len(self._clients)

    # With a client connected, look for another (a boat that reconnected) only
    # this often: a failed accept per packet was a tenth of the simulator's
    # socket time in a swarm.
    ACCEPT_EVERY_S = 0.5

    def _accept(self) -> None:
        if self._clients:
            now = time.monotonic()
            if now < self._next_accept_wall:
                return
            self._next_accept_wall = now + self.ACCEPT_EVERY_S
        while True:
            try:
                client, _ = self._listener.accept()
            except (BlockingIOError, InterruptedError):
                return
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._clients.append((client, bytearray()))

    def send(self, header: dict | bytes, payload: bytes = b"") -> None:
        """Queue a packet for every client and push it out. In lockstep the packet
        must be in the boat's socket before the MAVLink telemetry of the same
        instant, so this waits (up to wait_s) for a slow reader to take a large
        frame rather than leave its tail for the next send."""
        self._accept()
        if not self._clients:
            return
        packet = encode_packet(header, payload)
        for client, pending in self._clients:
            pending.extend(packet)
        self.flush(wait_s=self.wait_s)
        self.packets_sent += 1

    def flush(self, wait_s: float = 0.0) -> None:
        deadline = time.monotonic() + wait_s
        alive = []
        for client, pending in self._clients:
            try:
                while pending:
                    try:
                        sent = client.send(pending)
                        del pending[:sent]
                    except (BlockingIOError, InterruptedError):
                        remaining = deadline - time.monotonic()
                        if remaining <= 0:
                            break
                        select.select([], [client], [], remaining)
            except OSError:
                client.close()
                continue
            if len(pending) > MAX_BUFFERED_BYTES:
                client.close()
                continue
            if wait_s > 0 and not pending and not _wait_until_taken(client, deadline):
                self.unconfirmed_sends += 1
            alive.append((client, pending))
        self._clients = alive

    def peer_gone(self) -> bool:
        """Whether a boat that was connected has closed its end (its process
        exited): its socket reads as end-of-stream. Boats send nothing on it."""
        return any(_peer_closed(client) for client, _ in self._clients)

    def close(self) -> None:
        for client, _ in self._clients:
            client.close()
        self._clients = []
        self._listener.close()
