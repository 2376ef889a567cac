"""The autopilot link's delay, as the autopilot client watches it.

It sends TIMESYNC requests every `timesync_period_s` of boat time, measures the
round trip from the answers (onboard/link/round_trip.py) and says when it goes
over `reclaim_round_trip_s` and when it is back. It remembers what the
autopilot's failsafe says of itself (its "GCS/Radio Failsafe" text, a heartbeat in
MAV_STATE_CRITICAL), so that when the autopilot leaves the wanted mode on a live
link the client can ask whether the link's delay may explain it; if so it keeps
the failsafe HOLD here (onboard/link/failsafe_hold.py) until the round trip tells
the delay from a person. The client owns control (claiming, handing over); this
room owns only what is known of the delay, and the events that report it.
"""
from __future__ import annotations

from typing import Callable

from onboard.link.config import AutopilotConfig
from onboard.link.failsafe_hold import FailsafeHold, says_link_failsafe
from onboard.link.round_trip import RoundTrip


class LinkDelay:
    def __init__(self, ap: AutopilotConfig, emit: Callable[..., None], text_keep_s: float) -> None:
        self.ap = ap
        self.emit = emit
        self._text_keep_s = text_keep_s    # how long a failsafe text counts for a mode change
        self.round_trip = RoundTrip()
        self.now_ms: int | None = None    # the boat's latest time, as the app last gave it
        self.hold: FailsafeHold | None = None
        self._long = False                # reported over reclaim_round_trip_s, not yet back under
        self._last_request_boat_s: float | None = None
        self._failsafe_said_wall = float("-inf")   # when the autopilot last said "GCS/Radio Failsafe"
        self._critical = False            # the last heartbeat said MAV_STATE_CRITICAL (a failsafe stands)

    def heard_heartbeat(self, critical: bool) -> None:
        self._critical = critical

    def heard_text(self, text: str, now_wall: float) -> None:
        if says_link_failsafe(text):
            self._failsafe_said_wall = now_wall

    def on_timesync(self, msg) -> None:
        """An answer to one of our TIMESYNC requests (a request from the autopilot,
        tc1 = 0, is not answered: ArduPilot's own are only logged by it)."""
        if self.now_ms is None:
            return
        round_trip_s = self.round_trip.answer(int(msg.ts1), int(msg.tc1), self.now_ms)
        if round_trip_s is not None:
            self._watch()

    def request_due(self, now_s: float) -> bool:
        """Whether a TIMESYNC request is due at boat time now_s (counted as sent if so)."""
        period = self.ap.timesync_period_s
        if period > 0 and (self._last_request_boat_s is None
                           or now_s - self._last_request_boat_s >= period - 1e-9):
            self._last_request_boat_s = now_s
            return True
        return False

    def after_requests(self) -> None:
        """A tick's requests are out: a long round trip may have ended meanwhile."""
        if self._long:
            self._watch()

    def _watch(self) -> None:
        """Say when the round trip goes over reclaim_round_trip_s and when it is back."""
        bound = self.round_trip.bound_s(self.now_ms)
        if bound is None:
            return
        limit = self.ap.reclaim_round_trip_s
        if not self._long and bound >= limit:
            self._long = True
            self.emit("round_trip_long", f"autopilot link's round trip {bound:.1f} s, over "
                      f"{limit:g} s: commands act on a state that old", round_trip_s=round(bound, 3))
        elif self._long and bound < limit:
            self._long = False
            self.emit("round_trip_normal", f"autopilot link's round trip back to {bound:.1f} s",
                      round_trip_s=round(bound, 3))

    def hold_failsafe(self, now_wall: float, mode_name: str, armed: bool) -> bool:
        """The autopilot left the wanted mode on a live link: if its failsafe said so and
        the round trip is measured, hold the failsafe's mode until the delay is told
        from a person (True); otherwise it is a takeover (False)."""
        said = now_wall - self._failsafe_said_wall <= self._text_keep_s
        # only an autopilot that has answered TIMESYNC can tell the delay from a person
        measured = self.round_trip.latest_s is not None
        if self.now_ms is None or not measured or not (said or self._critical):
            return False
        self._failsafe_said_wall = float("-inf")
        self.hold = FailsafeHold(self.now_ms, self.ap.link_failsafe_s, self.ap.reclaim_round_trip_s)
        bound = self.round_trip.bound_s(self.now_ms)
        self.emit("failsafe_hold",
                  f"autopilot's failsafe put it in {mode_name} on a live link "
                  f"(round trip {'unknown' if bound is None else f'{bound:.1f} s'}): RC channels "
                  f"handed back; a round trip over {self.ap.link_failsafe_s:g} s makes it the "
                  "link's doing, and control is claimed again once the link is quick",
                  mode=mode_name, armed=armed, round_trip_s=None if bound is None else round(bound, 3))
        return True

    def service_hold(self, mode_name: str, wanted_mode_name: str) -> str | None:
        """After a failsafe on a live link, tell the link's delay from a person:
        "reclaim" (the delay explained it and the link is quick again), "takeover"
        (it did not: the hold is dropped), or None (nothing to do yet)."""
        hold = self.hold
        now_ms = self.now_ms
        verdict = hold.update(self.round_trip, now_ms)
        if verdict == "delayed":
            self.emit("failsafe_delayed_link",
                      f"the link's round trip reached {hold.peak_s:.1f} s, over the failsafe's "
                      f"{hold.failsafe_s:g} s: the delay, not a person, put the autopilot in "
                      f"{mode_name}; claiming {wanted_mode_name} again once the round trip "
                      f"is under {hold.reclaim_below_s:g} s", round_trip_s=round(hold.peak_s, 3),
                      failsafe_s=hold.failsafe_s)
            return None
        if verdict == "reclaim":
            bound = self.round_trip.bound_s(now_ms)
            self.emit("failsafe_reclaim", f"the link's round trip is {bound:.1f} s again: claiming "
                      f"{wanted_mode_name} back from the failsafe's {mode_name}",
                      round_trip_s=round(bound, 3), held_s=round((now_ms - hold.seen_ms) / 1000.0, 3))
        elif verdict == "takeover":
            self.hold = None
        return verdict

    def on_reboot(self) -> None:
        """The autopilot restarted: nothing measured before compares with what comes now."""
        self._last_request_boat_s = None
        self.round_trip.reset()
