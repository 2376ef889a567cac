"""Setting an autopilot's MAVLink 2 signing key (SETUP_SIGNING) from the shore:
`scarab params signing`, and for preflight. Send the key (unsigned: ArduPilot
takes a first key from anyone; once it has one, only a message signed with it
can change it), then sign with it and wait for the autopilot's heartbeat signed
with the same key: that is the proof it took it."""
from __future__ import annotations

import time

from onboard.link.signing import clock_timestamp, enable

from .param_link import LinkError, ParamLink


def _signed_heartbeat(link: ParamLink, timeout_s: float, want_signed: bool) -> bool:
    deadline = link.clock() + timeout_s
    while True:
        heartbeat = link._recv(["HEARTBEAT"], deadline)
        if heartbeat is None:
            return False
        if heartbeat.get_srcComponent() == link.target_component and \
                bool(getattr(heartbeat, "_signed", False)) == want_signed:
            return True


def setup_signing(link: ParamLink, key: bytes, timeout_s: float = 5.0, wall_clock=time.time) -> None:
    """The autopilot at the other end of `link` signs with `key` from now on (and
    refuses what is not signed with it); LinkError when it does not take it."""
    mav = link.conn.mav
    timestamp = max(clock_timestamp(wall_clock()), mav.signing.timestamp)
    mav.setup_signing_send(link.target_system, link.target_component, list(key), timestamp)
    enable(mav, key, timestamp + 1)
    if not _signed_heartbeat(link, timeout_s, want_signed=True):
        raise LinkError(f"no heartbeat signed with this key from system {link.target_system} within "
                        f"{timeout_s:g} s: the autopilot did not take it (has it another key already? only a "
                        "message signed with that one can change it)")


def clear_signing(link: ParamLink, key: bytes, timeout_s: float = 5.0, wall_clock=time.time) -> None:
    """Turn the autopilot's signing off (an all-zero key), asking signed with `key`."""
    mav = link.conn.mav
    enable(mav, key, max(clock_timestamp(wall_clock()), mav.signing.timestamp))
    mav.setup_signing_send(link.target_system, link.target_component, [0] * 32, 0)
    mav.signing.secret_key = None
    mav.signing.sign_outgoing = False
    if not _signed_heartbeat(link, timeout_s, want_signed=False):
        raise LinkError(f"system {link.target_system} still signs after {timeout_s:g} s: was this its key?")
