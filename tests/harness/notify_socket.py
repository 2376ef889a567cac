"""A service manager's end of sd_notify for tests: binds the AF_UNIX datagram
socket a NOTIFY_SOCKET names and records every datagram with its arrival time."""
from __future__ import annotations

import os
import socket
import threading
import time


class NotifySocket:
    def __init__(self, address: str | None = None):
        """`address`: a file path, or None for an abstract one ('@...', as systemd uses)."""
        self.address = address or f"@scarab-test-notify-{os.getpid()}-{id(self)}"
        bind_to = "\0" + self.address[1:] if self.address.startswith("@") else self.address
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind(bind_to)
        self.sock.settimeout(0.1)
        self.messages: list[tuple[float, str]] = []      # (time.monotonic(), datagram text)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._pump, daemon=True)
        self._thread.start()

    def _pump(self) -> None:
        while not self._stop.is_set():
            try:
                data = self.sock.recv(4096)
            except socket.timeout:
                continue
            except OSError:
                return
            self.messages.append((time.monotonic(), data.decode("utf-8", "replace")))

    def lines(self, key: str) -> list[tuple[float, str]]:
        """(time, value) of every KEY=value line received, in order."""
        found = []
        for at, text in list(self.messages):
            for line in text.split("\n"):
                name, sep, value = line.partition("=")
                if sep and name == key:
                    found.append((at, value))
        return found

    def wait_for(self, key: str, timeout: float, value_contains: str = "") -> float:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for at, value in self.lines(key):
                if value_contains in value:
                    return at
            time.sleep(0.05)
        raise AssertionError(f"no {key}={value_contains}... within {timeout} s; got {self.messages}")

    def close(self) -> None:
        self._stop.set()
        self._thread.join(timeout=1)
        self.sock.close()
        if not self.address.startswith("@"):
            try:
                os.unlink(self.address)
            except OSError:
                pass
