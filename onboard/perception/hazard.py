"""Hazard records: the nearest point of an obstacle's edge (a sandbar, a point
hazard) as this boat sees it, and the table the formation mission reads them from.

A hazard record is to an obstacle what a neighbour record (record.py) is to a
boat: a position in the observer's body frame (x forward, y starboard, metres) at
its capture instant, named by the obstacle's id. `inside` says the boat is on
the obstacle (the point is then where its edge is nearest, the way off).
`ends`, when known, is the obstacle's extent as the boat sees it: the points of
its outline (within the sensing range) where it ends to port and to starboard of
the nearest point, same frame; the formation reads from them which boats lie
beyond the obstacle and which end is the way round (onboard/formation/hazards.py).

Wire form: one entry of an `observations` packet's optional `hazards` list
(wire.py), {"obstacle_id": 1, "x_fwd_m": 4.2, "y_stbd_m": -0.7, "inside": false,
"ends": [[6.1, -12.0], [5.0, 9.3]]} (`ends` optional); the capture time is the
packet's `time_boot_ms`.

`HazardTable` keeps the newest record per obstacle, drops those older than the
perception's max_age_s, and turns each into the body frame of the tick by the
boat's own turn since its capture, as the neighbour table does (neighbours.py).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any, Iterable, Mapping

from onboard.angles import wrap_pi
from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.neighbours import rotate_body
from onboard.perception.record import entries_from_packet


@dataclass(frozen=True, slots=True)
class HazardRecord:
    obstacle_id: int
    capture_ms: int                 # boat clock
    x_fwd_m: float
    y_stbd_m: float
    inside: bool = False
    ends: tuple[tuple[float, float], tuple[float, float]] | None = None     # (port end, starboard end)

    def to_wire(self) -> dict:
        wire = {"obstacle_id": self.obstacle_id, "x_fwd_m": round(self.x_fwd_m, 4),
                "y_stbd_m": round(self.y_stbd_m, 4), "inside": self.inside}
        if self.ends is not None:
            wire["ends"] = [[round(x, 4), round(y, 4)] for x, y in self.ends]
        return wire

    def turned(self, turned_rad: float) -> "HazardRecord":
        """The record after the boat turned by turned_rad (starboard positive)."""
        x, y = rotate_body(self.x_fwd_m, self.y_stbd_m, turned_rad)
        ends = None if self.ends is None else tuple(rotate_body(ex, ey, turned_rad) for ex, ey in self.ends)
        return replace(self, x_fwd_m=x, y_stbd_m=y, ends=ends)


def _finite(v: Any) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _ends_from_wire(raw: Any) -> tuple[tuple[float, float], tuple[float, float]] | None:
    if raw is None:
        return None
    if (not isinstance(raw, list) or len(raw) != 2
            or not all(isinstance(p, list) and len(p) == 2 and all(_finite(v) for v in p) for p in raw)):
        raise ValueError(f"ends is {raw!r}, expected [[x_fwd_m, y_stbd_m], [x_fwd_m, y_stbd_m]] of finite numbers")
    return tuple((float(p[0]), float(p[1])) for p in raw)


def _hazard_from_wire(item: Any, capture_ms: int) -> HazardRecord:
    if not isinstance(item, dict):
        raise ValueError(f"hazard is {type(item).__name__}, expected an object")
    obstacle = item.get("obstacle_id")
    if isinstance(obstacle, bool) or not isinstance(obstacle, int) or obstacle < 1:
        raise ValueError(f"obstacle_id is {obstacle!r}, expected an id >= 1")
    values = []
    for key in ("x_fwd_m", "y_stbd_m"):
        v = item.get(key)
        if not _finite(v):
            raise ValueError(f"{key} is {v!r}, expected a finite number")
        values.append(float(v))
    inside = item.get("inside", False)
    if not isinstance(inside, bool):
        raise ValueError(f"inside is {inside!r}, expected true or false")
    return HazardRecord(obstacle, capture_ms, values[0], values[1], inside, _ends_from_wire(item.get("ends")))


def hazards_from_packet(header: Mapping[str, Any], offset_ms: int = 0) -> tuple[list[HazardRecord], list[str]]:
    """An `observations` packet header -> (good hazard records, problems); a packet
    without `hazards` has none. Bad entries are skipped and described, never raised."""
    if header.get("hazards") is None:
        return [], []
    return entries_from_packet(header, "hazards", _hazard_from_wire, "hazard", offset_ms)


class HazardTable:
    """The newest record per obstacle (module doc)."""

    def __init__(self):
        self._latest: dict[int, HazardRecord] = {}
        self.ever_seen = False

    def update(self, hazards: Iterable[HazardRecord]) -> None:
        for h in hazards:
            known = self._latest.get(h.obstacle_id)
            if known is None or h.capture_ms >= known.capture_ms:
                self._latest[h.obstacle_id] = h
                self.ever_seen = True

    def clear(self) -> None:
        self._latest.clear()

    def fresh(self, now_s: float, max_age_s: float, heading_now_rad: float | None = None,
              headings: AttitudeHistory | None = None) -> tuple[HazardRecord, ...]:
        """The records at most max_age_s old in the body frame at now_s, by obstacle id."""
        now_ms = int(round(now_s * 1000.0))
        max_ms = int(round(max_age_s * 1000.0))
        self._latest = {k: h for k, h in self._latest.items() if now_ms - h.capture_ms <= max_ms}
        out = []
        for k in sorted(self._latest):
            h = self._latest[k]
            if heading_now_rad is not None and headings is not None:
                then = headings.heading_at(h.capture_ms)
                if then is not None:
                    h = h.turned(wrap_pi(heading_now_rad - then))
            out.append(h)
        return tuple(out)
