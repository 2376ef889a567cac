"""The boat's recent attitude, to look it up at a past capture time.

A frame or a neighbour record is seen at its capture instant, but used later:
the vision pipeline needs the IMU attitude of that instant, and the neighbour
table needs the heading then to turn an old record into today's body frame.
Both read this history, fed with every ATTITUDE (boat clock, integer ms).

Pure: no I/O, no clock of its own.
"""
from __future__ import annotations

import math
from bisect import bisect_right
from collections import deque

from onboard.angles import wrap_pi
from onboard.perception.pose import Attitude


class AttitudeHistory:
    """Recent IMU attitude samples (boat-clock ms). Between two samples, heading
    is interpolated along the shorter arc, roll and pitch linearly; at a sample's
    own time it is that sample. Outside the kept window the nearest sample is
    used, but a lookup more than `max_extrapolation_ms` away from every sample is
    None (the IMU was silent: a guessed attitude is worse than none)."""

    def __init__(self, keep_ms: int = 3000, max_extrapolation_ms: int = 200):
        self.keep_ms = keep_ms
        self.max_extrapolation_ms = max_extrapolation_ms
        self._t: deque[int] = deque()
        self._v: deque[tuple[float, float, float]] = deque()    # roll, pitch, heading

    def __len__(self) -> int:
        return len(self._t)

    def clear(self) -> None:
        self._t.clear()
        self._v.clear()

    def add(self, time_ms: int, roll_rad: float, pitch_rad: float, heading_rad: float) -> None:
        if not all(math.isfinite(v) for v in (roll_rad, pitch_rad, heading_rad)):
            return
        if self._t and time_ms <= self._t[-1]:
            if time_ms == self._t[-1]:
                self._v[-1] = (roll_rad, pitch_rad, heading_rad)   # same stamp again: the newer value
            return                                                 # out of order: ignore
        self._t.append(int(time_ms))
        self._v.append((roll_rad, pitch_rad, heading_rad))
        while self._t and self._t[0] < time_ms - self.keep_ms:
            self._t.popleft()
            self._v.popleft()

    def at(self, time_ms: int) -> Attitude | None:
        if not self._t:
            return None
        t = self._t
        if time_ms <= t[0] or time_ms >= t[-1]:
            k = 0 if time_ms <= t[0] else -1
            if abs(time_ms - t[k]) > self.max_extrapolation_ms:
                return None
            return Attitude(*self._v[k])
        k = bisect_right(t, time_ms)                               # t[k-1] <= time_ms < t[k]
        t0, t1 = t[k - 1], t[k]
        if time_ms == t0:
            return Attitude(*self._v[k - 1])
        (r0, p0, h0), (r1, p1, h1) = self._v[k - 1], self._v[k]
        a = (time_ms - t0) / (t1 - t0)
        return Attitude(r0 + a * (r1 - r0), p0 + a * (p1 - p0), wrap_pi(h0 + a * wrap_pi(h1 - h0)))

    def heading_at(self, time_ms: int) -> float | None:
        attitude = self.at(time_ms)
        return None if attitude is None else attitude.heading_rad
