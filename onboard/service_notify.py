"""The boat process as a systemd `Type=notify` service: READY, the watchdog, and
STATUS lines, as datagrams to $NOTIFY_SOCKET (sd_notify(3)'s protocol: one
AF_UNIX datagram of `KEY=VALUE` lines; a path starting with '@' is in the
abstract namespace). Outside systemd (no NOTIFY_SOCKET) every call does nothing.

- READY=1 once the autopilot link is up: `systemctl start` returns and units
  ordered after this one start only then.
- WATCHDOG=1 from the event loop's supervision task (every 0.2 s), sent at half of
  $WATCHDOG_USEC: if the loop stalls (a callback that never returns), the pings
  stop and systemd kills and restarts the process after WatchdogSec. It is not
  the control tick that pings: the tick stops whenever the autopilot is silent,
  and a lost link must not restart the process (it waits for the link to return).
- Before READY, EXTEND_TIMEOUT_USEC does the watchdog's job: each ping gives the
  start-up another two watchdog periods, so a boat waits for its autopilot as long
  as it takes, and a loop that stalls before the link is up is still caught.
- STATUS=<line> whenever the line changes (link, mode, mission, log): what
  `systemctl status scarab-boat` shows.
"""
from __future__ import annotations

import os
import socket
import time
from typing import Callable, Mapping

DEFAULT_START_EXTENSION_US = 10_000_000     # without a watchdog: 10 s per ping before READY


class Notifier:
    """Sends sd_notify datagrams; never raises (the service manager may be gone)."""

    def __init__(self, address: str | None, watchdog_us: int | None = None):
        self.address = address
        self.watchdog_us = watchdog_us
        self.sent = 0
        self.errors = 0
        self._sock: socket.socket | None = None
        if address:
            self._sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
            self._sock.setblocking(False)

    @classmethod
    def from_environment(cls, env: Mapping[str, str] = os.environ) -> "Notifier":
        address = env.get("NOTIFY_SOCKET") or None
        watchdog_us = None
        try:
            pid = env.get("WATCHDOG_PID")
            if env.get("WATCHDOG_USEC") and (pid is None or int(pid) == os.getpid()):
                watchdog_us = int(env["WATCHDOG_USEC"]) or None
        except ValueError:
            watchdog_us = None
        return cls(address, watchdog_us)

    @property
    def enabled(self) -> bool:
        return self._sock is not None

    def send(self, *lines: str) -> bool:
        if self._sock is None:
            return False
        target = "\0" + self.address[1:] if self.address.startswith("@") else self.address
        try:
            self._sock.sendto("\n".join(lines).encode("utf-8", "replace"), target)
        except OSError:
            self.errors += 1
            return False
        self.sent += 1
        return True

    def close(self) -> None:
        if self._sock is not None:
            self._sock.close()
            self._sock = None


class ServiceReporter:
    """What the boat process tells systemd, decided on each supervision tick.
    `status_line()` gives the current STATUS text; `clock` is monotonic seconds."""

    def __init__(self, notifier: Notifier, status_line: Callable[[], str],
                 clock: Callable[[], float] = time.monotonic):
        self.notifier = notifier
        self.status_line = status_line
        self.clock = clock
        self.ready = False
        self._last_status: str | None = None
        self._last_ping_s = float("-inf")
        wd = notifier.watchdog_us
        self.ping_period_s = wd / 2e6 if wd else DEFAULT_START_EXTENSION_US / 4e6
        self._extension_us = 2 * wd if wd else DEFAULT_START_EXTENSION_US

    def tick(self, link_up: bool) -> None:
        if not self.notifier.enabled:
            return
        lines = []
        if link_up and not self.ready:
            self.ready = True
            lines.append("READY=1")
            self._last_ping_s = float("-inf")     # the watchdog starts counting now: ping at once
        status = self.status_line()
        if status != self._last_status:
            self._last_status = status
            lines.append(f"STATUS={status}")
        now = self.clock()
        if now - self._last_ping_s >= self.ping_period_s:
            self._last_ping_s = now
            if self.ready:
                if self.notifier.watchdog_us:
                    lines.append("WATCHDOG=1")
            else:
                lines.append(f"EXTEND_TIMEOUT_USEC={self._extension_us}")
        if lines:
            self.notifier.send(*lines)

    def stopping(self, status: str) -> None:
        self.notifier.send("STOPPING=1", f"STATUS={status}")
