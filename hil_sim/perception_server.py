"""The simulator's end of a boat's perception stream (onboard/perception/wire.py):
a non-blocking TCP server that sends packets to every connected client.

The runner sends a packet before the MAVLink telemetry of the same instant; a
boat process drains this socket at each control tick before it computes, so the
records it uses at a tick never depend on how the two sockets' data happened to
be scheduled."""
from __future__ import annotations

import select
import socket
import time

from onboard.perception.wire import encode_packet

# A client that cannot keep up (not reading) is dropped rather than let the
# simulator's memory grow without bound.
MAX_BUFFERED_BYTES = 32 << 20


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
            alive.append((client, pending))
        self._clients = alive

    def close(self) -> None:
        for client, _ in self._clients:
            client.close()
        self._clients = []
        self._listener.close()
