"""Where a boat last saw the other boats: the memory it searches with.

A vision-only boat that loses sight of most of its row has nothing in its
measurements that says where the others went. In a big swarm's gathering this
happens: in grid-5x5 seeds 11 and 16 a few boats that started on the edge of the
box were left behind within 40 s, while the rest pulled together 20-40 m away,
beyond the cameras' range; both parts then held still and never met again. What
such a boat does have is its memory: where, in its own compass frame, it last saw
each boat, and its own travel since.

Dead reckoning: the boat's travel is its speed through the water along the bow
(the formation mission's surge model, or the speed it asked for) turned by its
compass heading. The current carries every boat alike, so travel through the
water is what changes the offsets between boats; the wind's leeway and the
neighbours' own motion are not known, so a remembered offset is a guess that gets
worse with age (kept for at most `memory_s`).

Frames: offsets are complex numbers in the compass frame, north' + i east', where
north' is whatever the boat's compass calls north. A constant compass offset is a
rotation of that frame, and every offset goes in and comes out through the same
heading, so it cancels: the memory, like the law, needs no true north.

Pure: no I/O, no clock of its own (the caller passes the time).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable, Mapping


def body_to_compass(xy: tuple[float, float], heading_rad: float) -> complex:
    """A body-frame vector (x fwd, y stbd) in the compass frame (north', east'), as
    north' + i east'. The compass may be off true north by any constant angle."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return complex(xy[0] * c - xy[1] * s, xy[0] * s + xy[1] * c)


def compass_to_body(v: complex, heading_rad: float) -> tuple[float, float]:
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return (v.real * c + v.imag * s, -v.real * s + v.imag * c)


@dataclass
class NeighbourMemory:
    """Last seen compass-frame offsets of neighbours, moved by the boat's own travel."""
    _offset_m: dict = field(default_factory=dict)     # id -> offset of j from this boat, compass frame
    _seen_s: dict = field(default_factory=dict)       # id -> time of the last sighting
    _travel_time_s: float | None = None

    def travel(self, speed_mps: float, heading_rad: float, now_s: float) -> None:
        """Dead-reckon this boat's own travel since the last call: speed through the
        water along the bow (< 0: astern) at heading_rad. Every remembered offset
        shrinks by it. Gaps over 0.5 s count as 0.5 s (a stalled tick must not
        teleport the boat)."""
        if self._travel_time_s is not None and math.isfinite(speed_mps) and math.isfinite(heading_rad):
            dt = min(max(now_s - self._travel_time_s, 0.0), 0.5)
            moved = body_to_compass((speed_mps * dt, 0.0), heading_rad)
            for j in self._offset_m:
                self._offset_m[j] -= moved
        self._travel_time_s = now_s

    def observe(self, observations: Mapping[int, tuple[float, float]], heading_rad: float,
                now_s: float) -> None:
        """Remember every (finite, body-frame) sighting, in the compass frame."""
        if not math.isfinite(heading_rad):
            return
        for j, (x, y) in observations.items():
            self._offset_m[j] = body_to_compass((x, y), heading_rad)
            self._seen_s[j] = now_s

    def forget(self, ids: Iterable[int]) -> None:
        for j in list(ids):
            self._offset_m.pop(j, None)
            self._seen_s.pop(j, None)

    def missing(self, now_s: float, window_s: float, max_age_s: float) -> dict[int, complex]:
        """The offsets (compass frame, m) of the boats last seen more than window_s but at
        most max_age_s ago (older sightings are forgotten)."""
        self.forget([j for j, t in self._seen_s.items() if now_s - t > max_age_s])
        return {j: self._offset_m[j] for j, t in self._seen_s.items() if now_s - t > window_s}
