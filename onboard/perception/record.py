"""The neighbour record: one boat seen by this one at one instant, and its wire form.

The one type for a neighbour from the detector (tag_neighbours.py), the
simulator's sensor model (hil_sim/sensing/relative_sensor.py) and the perception
stream, through the neighbour table (neighbours.py) to the formation controller.
Positions are in the observer's body frame (x forward, y starboard, metres) at
the capture instant; the covariance is in the same frame. The neighbour table
hands the controller records turned into the body frame of the control tick
(NeighbourTable.fresh); capture_ms then still says when they were seen.

Wire form: one entry of an `observations` packet's `records` (wire.py),
    {"neighbour_id": 2, "tag_id": 20, "x_fwd_m": 3.1416, "y_stbd_m": -1.0,
     "cov_m2": [xx, xy, yy]}
positions to 0.1 mm, covariances to four significant digits; the capture time
is the packet's `time_boot_ms`, not the entry's.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping

from onboard.perception.tag_layout import BOAT_TAG_STRIDE


@dataclass(frozen=True, slots=True)
class NeighbourRecord:
    neighbour_id: int
    capture_ms: int                                   # boat clock (autopilot time + reboot offset)
    x_fwd_m: float
    y_stbd_m: float
    cov_m2: tuple[float, float, float] | None = None  # xx, xy, yy (m^2), or unknown
    tag_id: int | None = None                         # the nearest of its tags that was seen

    def to_wire(self) -> dict:
        """The entry of an `observations` packet's `records` (module doc)."""
        return {"neighbour_id": self.neighbour_id, "tag_id": self.tag_id,
                "x_fwd_m": round(self.x_fwd_m, 4), "y_stbd_m": round(self.y_stbd_m, 4),
                "cov_m2": None if self.cov_m2 is None else [float(f"{c:.3e}") for c in self.cov_m2]}


class RecordError(ValueError):
    """An observation record that cannot be used; the message says why."""


def _finite(value: Any, name: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise RecordError(f"{name} is {value!r}, expected a finite number")
    return float(value)


def record_from_wire(item: Any, capture_ms: int) -> NeighbourRecord:
    """One entry of an `observations` packet's `records` -> NeighbourRecord.

    The neighbour is `neighbour_id`, or if absent the boat whose tag `tag_id` is
    (tag_layout.py: 10*boat + face). RecordError says what is wrong with a bad entry."""
    if not isinstance(item, dict):
        raise RecordError(f"record is {type(item).__name__}, expected an object")
    tag = item.get("tag_id")
    if tag is not None and (isinstance(tag, bool) or not isinstance(tag, int)):
        raise RecordError(f"tag_id is {tag!r}, expected an integer")
    neighbour = item.get("neighbour_id")
    if neighbour is None:
        if tag is None:
            raise RecordError("record has neither neighbour_id nor tag_id")
        neighbour = tag // BOAT_TAG_STRIDE
    if isinstance(neighbour, bool) or not isinstance(neighbour, int) or neighbour < 1:
        raise RecordError(f"neighbour_id is {neighbour!r}, expected a boat id >= 1")
    x = _finite(item.get("x_fwd_m"), "x_fwd_m")
    y = _finite(item.get("y_stbd_m"), "y_stbd_m")
    cov = item.get("cov_m2")
    if cov is not None:
        if not isinstance(cov, (list, tuple)) or len(cov) != 3:
            raise RecordError(f"cov_m2 is {cov!r}, expected [xx, xy, yy]")
        cov = tuple(_finite(c, "cov_m2") for c in cov)
    return NeighbourRecord(neighbour, int(capture_ms), x, y, cov, tag)


def records_from_packet(header: Mapping[str, Any], offset_ms: int = 0
                        ) -> tuple[list[NeighbourRecord], list[str]]:
    """An `observations` packet header -> (good records, problems). The capture time
    is the header's time_boot_ms (autopilot clock) + offset_ms (the boat clock's
    reboot offset). Bad entries are skipped and described, never raised."""
    return entries_from_packet(header, "records", record_from_wire, "record", offset_ms)


def entries_from_packet(header: Mapping[str, Any], key: str, parse: Callable[[Any, int], Any], label: str,
                        offset_ms: int = 0) -> tuple[list, list[str]]:
    """The entries of the list `key` of an `observations` packet header, each through
    parse(item, capture_ms) (a ValueError names what is wrong with it), and the
    problems, each "label k: why"."""
    problems: list[str] = []
    raw_time = header.get("time_boot_ms")
    if isinstance(raw_time, bool) or not isinstance(raw_time, (int, float)) or not math.isfinite(raw_time):
        return [], [f"observations packet without a valid time_boot_ms ({raw_time!r})"]
    capture_ms = int(round(raw_time)) + offset_ms
    items = header.get(key, [])
    if not isinstance(items, list):
        return [], [f"observations packet: {key} is {type(items).__name__}, expected a list"]
    entries = []
    for k, item in enumerate(items):
        try:
            entries.append(parse(item, capture_ms))
        except ValueError as exc:
            problems.append(f"{label} {k}: {exc}")
    return entries, problems
