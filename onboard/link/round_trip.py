"""The link's round trip to the autopilot, measured with MAVLink TIMESYNC.

The boat sends a request (tc1 = 0, ts1 = its own time in ns); the autopilot answers
with ts1 mirrored and tc1 its own time of receipt (ArduPilot GCS_MAVLINK::
handle_timesync; docs/faults.md "A delayed link"). The round trip of a request is
the boat's time when its answer arrives minus ts1. Times are the boat clock's
(onboard/clock.py, the autopilot's time as the boat has heard it): it lags the
autopilot by the downlink's delay, but a difference of two of its readings is a
true duration, so the round trip comes out right whatever the delay.

An answer that has not come is itself a measure: a request sent t ago and still
unanswered says the round trip is at least t. Once a later request is answered,
the older ones are taken for lost (UDP drops; a link that catches up drops what is
stale) and no longer count. Pure: the caller gives every time.
"""
from __future__ import annotations

from collections import deque

NS_PER_MS = 1_000_000
_KEEP_SAMPLES = 120        # answers remembered (two minutes at one request a second)
_KEEP_REQUESTS = 64        # unanswered requests remembered (the oldest go first)


class RoundTrip:
    def __init__(self) -> None:
        self._pending: dict[int, int] = {}     # ts1 (ns) -> boat ms it was sent at
        self.samples: deque[tuple[int, float]] = deque(maxlen=_KEEP_SAMPLES)   # (boat ms answered, round trip s)

    @property
    def latest_s(self) -> float | None:
        """The newest measured round trip (None: nothing answered yet)."""
        return self.samples[-1][1] if self.samples else None

    def request(self, now_ms: int) -> int:
        """A new request sent at boat time now_ms: the ts1 to put in it."""
        ts1 = now_ms * NS_PER_MS
        self._pending[ts1] = now_ms
        while len(self._pending) > _KEEP_REQUESTS:
            del self._pending[min(self._pending)]
        return ts1

    def answer(self, ts1: int, tc1: int, now_ms: int) -> float | None:
        """An answer heard at boat time now_ms: its round trip in seconds, or None if
        it is not an answer (tc1 = 0) or not to a request of ours still waiting."""
        if tc1 == 0:
            return None
        sent_ms = self._pending.pop(ts1, None)
        if sent_ms is None or now_ms < sent_ms:
            return None
        for older in [k for k, sent in self._pending.items() if sent <= sent_ms]:
            del self._pending[older]
        round_trip_s = (now_ms - sent_ms) / 1000.0
        self.samples.append((now_ms, round_trip_s))
        return round_trip_s

    def waiting_s(self, now_ms: int) -> float:
        """How long the oldest request still counted has waited (0: none waiting)."""
        if not self._pending:
            return 0.0
        return max(0.0, (now_ms - min(self._pending.values())) / 1000.0)

    def bound_s(self, now_ms: int) -> float | None:
        """What the round trip is known to be at least now: the newest answer's, or
        longer if a request has waited longer than that (None: nothing known)."""
        waiting = self.waiting_s(now_ms)
        latest = self.latest_s
        if latest is None:
            return waiting if waiting > 0.0 else None
        return max(latest, waiting)

    def peak_since_s(self, since_ms: int, now_ms: int) -> float | None:
        """The longest round trip known since boat time since_ms: answers heard from
        then on, and what is still waiting now."""
        heard = [s for t, s in self.samples if t >= since_ms]
        waiting = self.waiting_s(now_ms)
        if not heard and waiting == 0.0:
            return None
        return max(heard + [waiting])

    def reset(self) -> None:
        """The autopilot rebooted (the boat's time moved on a new timeline): nothing
        sent before is comparable with what comes now."""
        self._pending.clear()
        self.samples.clear()
