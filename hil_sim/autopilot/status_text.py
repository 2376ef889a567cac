"""The STATUSTEXT messages the emulated vehicle queues for the ground (severity and
text, at most 50 characters), and the MAV_SEVERITY levels it uses."""
from __future__ import annotations

from dataclasses import dataclass

# MAV_SEVERITY
SEV_CRITICAL = 2
SEV_WARNING = 4
SEV_INFO = 6


@dataclass(frozen=True)
class StatusText:
    severity: int
    text: str
