"""The neighbour table: what this boat currently knows of the boats it sees.

Pure (no I/O, no asyncio). Fed with neighbour records (record.py: from the
`observations` packets of the perception stream, or straight from the camera
path), read by the formation mission at every control tick as
{neighbour_id: NeighbourRecord} in the boat's body frame NOW.

- One record per neighbour: the one with the latest capture time wins (an older
  one arriving late is ignored).
- Records older than `max_age_s` (boat clock, capture time to the tick) are
  dropped. A neighbour that drops out of view keeps its last record until then
  (so one missed frame does not remove a term from the control law), then it is
  simply absent: the control law treats missing neighbours as absent terms.
- Own rotation since capture. A record captured at t_c is in the body frame of
  t_c. If the boat has turned by d = heading(now) - heading(t_c) since then, a
  world-fixed point appears rotated by -d in today's body frame:
        [x']   [ cos d   sin d] [x]        (x forward, y starboard; d > 0 is a
        [y'] = [-sin d   cos d] [y]         turn to starboard: a boat dead ahead
                                             ends up on the port side, y' < 0)
  and its covariance C becomes M C M^T with M that matrix. The headings come
  from the autopilot's ATTITUDE history (attitude_history.py), interpolated at
  t_c. Only the DIFFERENCE of two headings of the same compass is used, so a
  compass offset (a heading reference rotated by any fixed angle) cancels: the
  formation never needs a true heading.
- Own translation since capture is NOT compensated. At the 0.1 s sensing
  latency it is at most max_speed * 0.1 s (0.15 m at the formation's 1.5 m/s
  cap) during the transient, and near zero when the formation is held (the boats
  then only stem current and wind). The neighbour moves as well, by an unknown
  amount of the same order, so correcting our half alone would not make the
  relative position right; and the boat has no GPS-free speed over ground to do
  it with (the formation runs on open-loop throttle).

Times are integer milliseconds of the boat clock inside (onboard/clock.py:
autopilot time with a reboot offset), so ages compare exactly; the public
`fresh` takes seconds like the rest of the control code.
"""
from __future__ import annotations

import math
from dataclasses import replace
from typing import Iterable

from onboard.angles import wrap_pi
from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.record import NeighbourRecord


def rotate_body(x_fwd_m: float, y_stbd_m: float, turned_rad: float) -> tuple[float, float]:
    """Where a world-fixed point seen at body (x, y) appears after the boat turned by
    turned_rad (starboard positive): rotation by -turned_rad (module doc)."""
    c, s = math.cos(turned_rad), math.sin(turned_rad)
    return c * x_fwd_m + s * y_stbd_m, -s * x_fwd_m + c * y_stbd_m


def rotate_body_covariance(cov_m2: tuple[float, float, float], turned_rad: float
                           ) -> tuple[float, float, float]:
    """A body-frame covariance (xx, xy, yy) after the boat turned by turned_rad:
    M C M^T with M the rotation of rotate_body."""
    xx, xy, yy = cov_m2
    c, s = math.cos(turned_rad), math.sin(turned_rad)
    return (c * c * xx + 2.0 * c * s * xy + s * s * yy,
            (c * c - s * s) * xy + c * s * (yy - xx),
            s * s * xx - 2.0 * c * s * xy + c * c * yy)


def record_in_body_now(record: NeighbourRecord, turned_rad: float) -> NeighbourRecord:
    """The record (body frame at its capture) in the body frame after the boat turned
    by turned_rad since then; its capture time is kept (its age)."""
    x_now, y_now = rotate_body(record.x_fwd_m, record.y_stbd_m, turned_rad)
    cov_now = None if record.cov_m2 is None else rotate_body_covariance(record.cov_m2, turned_rad)
    return replace(record, x_fwd_m=x_now, y_stbd_m=y_now, cov_m2=cov_now)


def _ms(seconds: float) -> int:
    return int(round(seconds * 1000.0))


class NeighbourTable:
    def __init__(self, own_id: int | None = None):
        self.own_id = own_id
        self._latest: dict[int, NeighbourRecord] = {}

    def update(self, records: Iterable[NeighbourRecord]) -> int:
        """Take records in; returns how many replaced what was known (newer captures)."""
        taken = 0
        for record in records:
            if record.neighbour_id == self.own_id:
                continue                               # our own tag seen in a reflection
            known = self._latest.get(record.neighbour_id)
            if known is None or record.capture_ms >= known.capture_ms:
                self._latest[record.neighbour_id] = record
                taken += 1
        return taken

    def clear(self) -> None:
        self._latest.clear()

    def records(self) -> dict[int, NeighbourRecord]:
        """The latest record of each neighbour, as captured (body frame at its capture)."""
        return dict(self._latest)

    def drop_older_than(self, now_ms: int, max_age_ms: int) -> None:
        for neighbour_id in [j for j, r in self._latest.items() if now_ms - r.capture_ms > max_age_ms]:
            del self._latest[neighbour_id]

    def fresh(self, now_s: float, max_age_s: float, heading_now_rad: float | None = None,
              headings: AttitudeHistory | None = None) -> dict[int, NeighbourRecord]:
        """{neighbour_id: record} in the body frame at now_s, from the records at most
        max_age_s old (older ones are dropped from the table), in id order. With the
        current heading and the attitude history, each record and its covariance are
        turned by the boat's own turn since its capture (module doc); without them, or
        with no heading known at its capture, it is used as captured."""
        now_ms = _ms(now_s)
        self.drop_older_than(now_ms, _ms(max_age_s))
        out: dict[int, NeighbourRecord] = {}
        for neighbour_id in sorted(self._latest):
            record = self._latest[neighbour_id]
            if heading_now_rad is not None and headings is not None:
                heading_then = headings.heading_at(record.capture_ms)
                if heading_then is not None:
                    record = record_in_body_now(record, wrap_pi(heading_now_rad - heading_then))
            out[neighbour_id] = record
        return out

    def newest_capture_ms(self) -> int | None:
        return max((r.capture_ms for r in self._latest.values()), default=None)
