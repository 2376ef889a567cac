"""'Unit disabled' notices: a boat tells its peers that a unit (itself or one it
watches) is out of the formation, or back. This module holds the message's
meaning and the table of notices heard; the bus carries them only where RF is
allowed (onboard/comms/boat_comms.py `notify_unit_disabled`, `disabled_units`).
What a boat does about a disabled unit is the fault handling's to decide. Pure.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True, slots=True)
class UnitNotice:
    unit: int             # the boat id the notice is about
    disabled: bool        # False: back in service
    reason: str
    reported_by: int      # the boat that sent it
    t_s: float | None     # the sender's boat time
    received_wall_s: float


def notice_body(boat_id: int, unit: int, disabled: bool, reason: str, t_s: float | None) -> dict[str, Any]:
    """The fields of a `notice` message (onboard/comms/schema.py)."""
    return {"boat": boat_id, "notice": "unit_disabled", "unit": int(unit), "disabled": bool(disabled),
            "reason": str(reason)[:300], "t_s": t_s}


class UnitNotices:
    """The newest notice per unit."""

    def __init__(self):
        self._latest: dict[int, UnitNotice] = {}

    def record(self, body: dict[str, Any], received_wall_s: float) -> UnitNotice:
        notice = UnitNotice(body["unit"], body["disabled"], body["reason"], body["boat"], body["t_s"],
                            received_wall_s)
        self._latest[notice.unit] = notice
        return notice

    def disabled(self) -> dict[int, UnitNotice]:
        """Units whose newest notice says disabled."""
        return {unit: n for unit, n in self._latest.items() if n.disabled}
