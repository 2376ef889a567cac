"""The neighbour record: one boat seen by this one at one instant.

The one type for a neighbour from the detector (or the simulator's sensor model,
or the perception stream) through the neighbour table to the formation
controller. Positions are in the observer's body frame at the capture instant
(x forward, y starboard, metres); the covariance is in the same frame.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class NeighbourRecord:
    neighbour_id: int
    capture_ms: int                                   # boat clock (autopilot time + reboot offset)
    x_fwd_m: float
    y_stbd_m: float
    cov_m2: tuple[float, float, float] | None = None  # xx, xy, yy (m^2), or unknown
    tag_id: int | None = None                         # the nearest of its tags that was seen
