"""A mode the autopilot's GCS failsafe took on a link that never fell silent:
a delayed link, or a person?

ArduPilot's GCS failsafe takes FS_ACTION (HOLD on the bays) once it has heard
nothing from its ground station, here the boat process, for FS_GCS_TIMEOUT +
FS_TIMEOUT, and says so: a "<name> Failsafe" STATUSTEXT just before the heartbeat
that reports the new mode, and MAV_STATE_CRITICAL in its heartbeats while the
failsafe stands. The name is that of whichever check ran first once FS_TIMEOUT had
passed (Rover::failsafe_trigger), so a GCS failsafe is often announced as "Radio
Failsafe"; both are the companion's silence when the RC input is its override. A
boat whose link still carries everything, only late, sees that mode change
without a silence. If the link's round trip (measured with
TIMESYNC, onboard/link/round_trip.py) was over the failsafe time, the delay alone
explains the failsafe: the boat reclaims its mode once the round trip is back
under a bound. If it was not, nothing but the autopilot's own judgement explains
it, and the boat leaves it as it leaves an operator's change. Pure: the caller
gives the round trip and every time.
"""
from __future__ import annotations

from dataclasses import dataclass

from onboard.link.round_trip import RoundTrip

# Rover/failsafe.cpp: "%s Failsafe", named by the check that ran (Rover/radio.cpp, Rover.cpp)
LINK_FAILSAFE_TEXTS = ("gcs failsafe", "radio failsafe")


def says_link_failsafe(text: str) -> bool:
    """A STATUSTEXT ArduPilot sends when its GCS or radio failsafe acts (not "... Cleared")."""
    return text.strip().lower() in LINK_FAILSAFE_TEXTS


@dataclass
class FailsafeHold:
    seen_ms: int                 # boat time the mode change was confirmed
    failsafe_s: float            # the autopilot's silence before its failsafe acts
    reclaim_below_s: float       # reclaim once the round trip is under this
    delayed: bool = False        # the round trip has been found over failsafe_s
    peak_s: float = 0.0          # the longest round trip known around the failsafe

    def update(self, round_trip: RoundTrip, now_ms: int) -> str | None:
        """What changed at now_ms: "delayed" (the round trip explains the failsafe),
        "reclaim" (after "delayed", the round trip is back under the bound),
        "takeover" (a request sent after the mode change was answered and the round
        trip was never over the failsafe time), or None."""
        window_ms = self.seen_ms - round(self.failsafe_s * 1000)
        peak = round_trip.peak_since_s(window_ms, now_ms)
        if peak is not None:
            self.peak_s = max(self.peak_s, peak)
        if not self.delayed:
            if self.peak_s > self.failsafe_s:
                self.delayed = True
                return "delayed"
            answered_after = any(t - round(s * 1000) >= self.seen_ms for t, s in round_trip.samples)
            return "takeover" if answered_after else None
        bound = round_trip.bound_s(now_ms)
        if bound is not None and bound < self.reclaim_below_s:
            return "reclaim"
        return None
