"""The RF policy as the boat states it: in the start record of its log, and for
`scarab preflight` (`rf_preflight`). No Zenoh import: the policy of a boat with
RF off is known without loading the radio code."""
from __future__ import annotations

import importlib.util
from typing import Any

from onboard.comms.config import RfConfig

OFF_PROMISE = "no radio bus: the process opens no socket but its autopilot link and its cameras"


def zenoh_installed() -> bool:
    return importlib.util.find_spec("zenoh") is not None


def rf_start_fields(rf: RfConfig, bus_state: str) -> dict[str, Any]:
    """The start record's `rf`: the policy and what came of it (`bus_state`: off,
    open, or unavailable: why)."""
    fields: dict[str, Any] = {"allowed": rf.allowed, "bus": bus_state}
    if rf.allowed:
        fields.update(fleet=rf.fleet, mode=rf.mode, listen=list(rf.listen), connect=list(rf.connect),
                      multicast_scouting=rf.multicast_scouting, state_rate_hz=rf.state_rate_hz)
    return fields


def rf_preflight(rf: RfConfig) -> tuple[bool, str]:
    """(ok, one line) for a preflight check of the `rf:` section."""
    if not rf.allowed:
        return True, f"RF off (rf.allowed false): {OFF_PROMISE}"
    if not zenoh_installed():
        return False, "RF allowed but eclipse-zenoh is not installed (pip install 'scarab[rf]')"
    where = ", ".join(f"listen {e}" for e in rf.listen) or "listen on Zenoh's default"
    if rf.connect:
        where += ", connect " + ", ".join(rf.connect)
    return True, (f"RF allowed: Zenoh {rf.mode}, fleet {rf.fleet}, {where}, multicast scouting "
                  f"{'on' if rf.multicast_scouting else 'off'}, state at {rf.state_rate_hz:g} Hz")
