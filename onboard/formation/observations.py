"""The boats one boat sees this step, cleaned once for the whole controller.

A controller step takes, per seen boat id, either an `(x_fwd_m, y_stbd_m)` pair (the
tests and the kinematic simulator) or a record with `x_fwd_m`, `y_stbd_m` and
`cov_m2` attributes (`onboard.perception.record.NeighbourRecord`). Both are body
frame: x forward, y starboard, metres, at the observing boat's centre. A value that
is not a finite position, and the boat's own id, are left out, never raised on;
everything after `clean_observations` may take its input as clean.
docs/formation.md, "Control law".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping


@dataclass(frozen=True, slots=True)
class Observation:
    """One boat seen, body frame (x forward, y starboard), m."""
    x_fwd_m: float
    y_stbd_m: float
    cov_m2: tuple[float, float, float] | None = None   # xx, xy, yy (m^2), None: unknown

    @property
    def xy(self) -> tuple[float, float]:
        return (self.x_fwd_m, self.y_stbd_m)


Observations = Mapping[int, Observation]


def _position(value) -> tuple[float, float] | None:
    try:
        if hasattr(value, "x_fwd_m"):
            x, y = float(value.x_fwd_m), float(value.y_stbd_m)
        else:
            x, y = float(value[0]), float(value[1])
    except (TypeError, ValueError, IndexError, KeyError, AttributeError):
        return None
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    return x, y


def _covariance(value) -> tuple[float, float, float] | None:
    """The record's (xx, xy, yy) if it is three finite numbers with non-negative
    variances; anything else is an unknown covariance, not a reason to drop the
    position."""
    cov = getattr(value, "cov_m2", None)
    if cov is None:
        return None
    try:
        xx, xy, yy = (float(c) for c in cov)
    except (TypeError, ValueError):
        return None
    if not all(math.isfinite(c) for c in (xx, xy, yy)) or xx < 0.0 or yy < 0.0:
        return None
    return xx, xy, yy


def observation(value) -> Observation | None:
    """A pair or a record as an Observation; None if it holds no finite position."""
    xy = _position(value)
    if xy is None:
        return None
    return Observation(xy[0], xy[1], _covariance(value))


def clean_observations(raw: Mapping[int, object], own_id: int | None = None) -> dict[int, Observation]:
    """The finite observations of other boats, in the input's order."""
    clean = {}
    for j, value in raw.items():
        seen = observation(value)
        if seen is not None and j != own_id:
            clean[j] = seen
    return clean
