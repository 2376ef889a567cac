"""The raw MAVLink telemetry log of the autopilot link (`.tlog`), what MAVProxy
writes and MAVExplorer, mavlogdump.py and pymavlink's `mavutil.mavlink_connection`
read: every packet received from or sent to the link, each as an 8-byte
big-endian count of microseconds since 1970 (the boat computer's clock) followed
by the packet's bytes.

The connection hands it each packet as it crosses (`received`, `sent`); it writes
through the same guard as the structured log (onboard/boat_log.py), so a full
disk stops the tlog, never the link.
"""
from __future__ import annotations

import struct
import time
from pathlib import Path
from typing import Callable

from onboard.boat_log import GuardedFile

_STAMP = struct.Struct(">Q")


def tlog_record(packet: bytes, unix_us: int) -> bytes:
    return _STAMP.pack(unix_us) + bytes(packet)


class TlogWriter(GuardedFile):
    def __init__(self, path: Path, on_failure: Callable[[Path, str], None] | None = None,
                 clock: Callable[[], float] = time.time):
        super().__init__(path, binary=True, on_failure=on_failure)
        self.clock = clock
        self.packets = 0

    def _packet(self, packet: bytes) -> None:
        self.packets += 1
        self._write(tlog_record(packet, int(self.clock() * 1e6)))

    def received(self, packet: bytes) -> None:
        self._packet(packet)

    def sent(self, packet: bytes) -> None:
        self._packet(packet)
