"""The search of a boat cut off from its row: where it last saw the other boats,
and the push toward them.

A vision-only boat that loses sight of most of its row has nothing in its
measurements that says where the others went. What it does have is its memory:
where, in its own compass frame, it last saw each boat, and its own travel since
(`NeighbourMemory`). `Search` turns that memory into a push toward the missing
boats while the boat sees too little of its row; `near_ghosts` reads the same
memory for the boats just lost from view close by, which avoidance keeps
counting.

Dead reckoning: the boat's travel is its speed through the water along the bow
(the formation mission's surge model, or the speed it asked for) turned by its
compass heading. The current carries every boat alike, so travel through the
water is what changes the offsets between boats; the wind's leeway and the
neighbours' own motion are not known, so a remembered offset is a guess that gets
worse with age (kept for at most `search_memory_s`).

Frames: offsets are complex numbers in the compass frame, north' + i east'
(frames.py). A constant compass offset is a rotation of that frame, and every
offset goes in and comes out through the same heading, so it cancels: the memory,
like the law, needs no true north. Pure: no I/O, no clock of its own (the caller
passes the time). Why and how far to trust it: docs/formation.md, "Search".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Collection, Iterable

from onboard.formation.frames import body_to_compass, compass_to_body
from onboard.formation.observations import Observation, Observations
from onboard.formation.params import ControlParams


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

    def observe(self, observations: Observations, heading_rad: float, now_s: float) -> None:
        """Remember every (cleaned, body-frame) sighting, in the compass frame."""
        if not math.isfinite(heading_rad):
            return
        for j, o in observations.items():
            self._offset_m[j] = body_to_compass((o.x_fwd_m, o.y_stbd_m), heading_rad)
            self._seen_s[j] = now_s

    def forget(self, ids: Iterable[int]) -> None:
        for j in list(ids):
            self._offset_m.pop(j, None)
            self._seen_s.pop(j, None)

    def lost_near(self, now_s: float, after_s: float, within_s: float, radius_m: float) -> dict[int, complex]:
        """The offsets (compass frame, m) of the boats last seen more than after_s but at
        most within_s ago, and remembered within radius_m."""
        return {j: self._offset_m[j] for j, t in self._seen_s.items()
                if after_s < now_s - t <= within_s and abs(self._offset_m[j]) < radius_m}

    def missing(self, now_s: float, window_s: float, max_age_s: float) -> dict[int, complex]:
        """The offsets (compass frame, m) of the boats last seen more than window_s but at
        most max_age_s ago (older sightings are forgotten)."""
        self.forget([j for j, t in self._seen_s.items() if now_s - t > max_age_s])
        return {j: self._offset_m[j] for j, t in self._seen_s.items() if now_s - t > window_s}


def near_ghosts(memory: NeighbourMemory, in_view: Collection[int], params: ControlParams, now_s: float,
                heading_rad: float | None) -> dict[int, Observation]:
    """Boats lost from view within detect_radius_m in the last near_hold_s (after
    obstacle_hold_s, which holds them as they were), where the boat's own travel since
    puts them, body frame: they cannot have gone far, and a boat that drives where
    it last saw one hits it. Not those in in_view; none without a heading."""
    if params.near_hold_s <= 0.0 or heading_rad is None or not math.isfinite(heading_rad):
        return {}
    lost = memory.lost_near(now_s, params.obstacle_hold_s, params.near_hold_s, params.detect_radius_m)
    return {j: Observation(*compass_to_body(c, heading_rad)) for j, c in lost.items() if j not in in_view}


def square_leg(travelled_m: float, leg_m: float) -> int:
    """Which leg of an expanding square a boat is on after travelled_m: legs 0 and 1
    are leg_m long, 2 and 3 twice that, and so on, each turned 90 degrees from the
    last, so the tracks lie leg_m apart."""
    leg, end_m = 0, leg_m
    while travelled_m >= end_m:
        leg += 1
        end_m += leg_m * (leg // 2 + 1)
    return leg


@dataclass
class Search:
    """When and where a boat searches: lost once it has seen less than search_coverage
    of its row for search_after_s; then it heads at search_speed_mps for the centroid
    of where the missing row neighbours were (failing those, any boat lost from view;
    failing those, the boats outside its row it sees now), giving a place up once
    within search_arrive_m of it. A boat that has seen nobody for explore_after_s and
    has none of those sweeps an expanding square."""
    params: ControlParams
    memory: NeighbourMemory = field(default_factory=NeighbourMemory)
    _lost_since_s: float | None = None     # since when the row's coverage is below search_coverage
    _alone_since_s: float | None = None    # since when this boat has seen nobody
    _square_start: complex | None = None   # the square's first leg, compass frame (unit)

    def push(self, observations: Observations, row: Collection[int], coverage: float, now_s: float,
             heading_rad: float | None, speed_mps: float | None) -> tuple[float, float] | None:
        """The search push (body frame, m/s), or None while the boat sees enough of its
        row (coverage: the share seen within coverage_window_s), has not been short of
        it for search_after_s, or remembers none of the missing ones; None too without
        a heading (speed_mps None counts as 0). Keeps the memory up to date either way."""
        p = self.params
        if heading_rad is None or not math.isfinite(heading_rad):
            return None
        self.memory.travel(0.0 if speed_mps is None else speed_mps, heading_rad, now_s)
        self.memory.observe(observations, heading_rad, now_s)
        if p.search_speed_mps <= 0.0:
            return None
        if observations:
            self._alone_since_s = self._square_start = None
        elif self._alone_since_s is None:
            self._alone_since_s = now_s
        if coverage >= p.search_coverage:
            self._lost_since_s = None
            return None
        if self._lost_since_s is None:
            self._lost_since_s = now_s
        if now_s - self._lost_since_s < p.search_after_s:
            return None
        missing = self.memory.missing(now_s, p.coverage_window_s, p.search_memory_s)
        # Where a missing boat was is reached, and it is not there: give it up.
        arrived = [j for j, c in missing.items() if abs(c) < p.search_arrive_m]
        self.memory.forget(arrived)
        missing = {j: c for j, c in missing.items() if j not in arrived}
        # The row's own boats first; failing them, any boat lost from view (a boat that
        # never saw its row still saw where the crowd was).
        targets = {j: c for j, c in missing.items() if j in row} or missing
        if not targets:
            return self._towards_strangers(observations, row, heading_rad) or self._explore(now_s, heading_rad)
        centre = sum(targets.values()) / len(targets)
        if abs(centre) < p.search_arrive_m:      # amid where they were: nowhere to go
            self.memory.forget(targets)
            return None
        return compass_to_body(p.search_speed_mps * centre / abs(centre), heading_rad)

    def _towards_strangers(self, observations: Observations, row: Collection[int],
                           heading_rad: float) -> tuple[float, float] | None:
        """Lost, with nothing remembered of the missing: the boats in view outside the
        row are part of the swarm whose rest this boat has never seen, so it heads for
        their centroid (body frame) while it is farther than search_arrive_m. Only with
        some of its row in view: with none, the controller joins the nearest boat."""
        strangers = [complex(o.x_fwd_m, o.y_stbd_m) for j, o in observations.items() if j not in row]
        if not strangers or len(strangers) == len(observations):
            return None
        centre = sum(strangers) / len(strangers)
        if abs(centre) < self.params.search_arrive_m:
            return None
        speed = self.params.search_speed_mps / abs(centre)
        return (speed * centre.real, speed * centre.imag)

    def _explore(self, now_s: float, heading_rad: float) -> tuple[float, float] | None:
        """Seen nobody for explore_after_s and nothing to go on: an expanding square
        from where the boat is, its first leg along the bow as it begins, in the
        compass frame; the distance run is the time at search_speed_mps."""
        p = self.params
        if p.explore_after_s <= 0.0 or self._alone_since_s is None:
            return None
        exploring_s = now_s - self._alone_since_s - p.explore_after_s
        if exploring_s < 0.0:
            return None
        if self._square_start is None:
            self._square_start = body_to_compass((1.0, 0.0), heading_rad)
        leg = square_leg(exploring_s * p.search_speed_mps, p.explore_leg_m)
        # compass frame north' + i east': times 1j turns a leg 90 degrees to starboard
        direction = self._square_start * 1j ** (leg % 4)
        return compass_to_body(p.search_speed_mps * direction, heading_rad)
