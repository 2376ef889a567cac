"""What a formation looks like from the boats' own words: their compass headings
and the neighbours each sees in its body frame. Pure; the boat uses it for the
formation error it reports, the monitor for its map.

Frames. Body: x forward, y starboard. World: local NED, here the compass's (a
boat's compass offset turns its view with it: the picture is only as good as
the headings). Positions are complex numbers in the shape plane,
c = east + i*north (onboard/formation/metrics.py), so a shape's desired
positions compare directly.
"""
from __future__ import annotations

import cmath
import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from onboard.formation.metrics import fit_shape
from onboard.formation.shapes import Shape


def body_to_plane(x_fwd_m: float, y_stbd_m: float, heading_rad: float) -> complex:
    """A vector in the body frame of a boat heading `heading_rad` (from north,
    clockwise) -> the shape plane (east + i*north)."""
    north = x_fwd_m * math.cos(heading_rad) - y_stbd_m * math.sin(heading_rad)
    east = x_fwd_m * math.sin(heading_rad) + y_stbd_m * math.cos(heading_rad)
    return complex(east, north)


def local_formation_error(own_id: int, neighbours: Sequence[Sequence[float]], shape: Shape | None
                          ) -> float | None:
    """The formation error as one boat sees it: the mean distance between where
    its neighbours are (body frame) and where the shape wants them relative to it,
    after the best rotation (it has no common heading; its own place is the
    origin of both). `neighbours` are [id, x_fwd_m, y_stbd_m]; those not in the
    shape are left out. None: no neighbour of the shape in view."""
    if shape is None or own_id not in shape.ids:
        return None
    positions = shape.positions_m
    own = positions[shape.index_of(own_id)]
    measured, desired = [], []
    for boat, x_fwd, y_stbd in neighbours:
        if int(boat) in shape.ids and int(boat) != own_id:
            measured.append(body_to_plane(x_fwd, y_stbd, 0.0))
            desired.append(positions[shape.index_of(int(boat))] - own)
    if not measured:
        return None
    m, d = np.asarray(measured), np.asarray(desired)
    cross = np.sum(m * np.conj(d))
    rotation = cross / abs(cross) if abs(cross) > 1e-12 else 1.0 + 0j
    return float(np.mean(np.abs(m - rotation * d)))


@dataclass(frozen=True, slots=True)
class BoatView:
    """One boat's report, as the map needs it."""
    heading_rad: float | None
    neighbours: tuple[tuple[int, float, float], ...]        # (id, x_fwd_m, y_stbd_m)
    estimate_ne: tuple[float, float] | None = None           # its own position estimate, if any


# An own position estimate weighs this much more than one relative observation:
# where a boat knows where it is, the map keeps it there.
_ESTIMATE_WEIGHT = 10.0


def localise(views: Mapping[int, BoatView]) -> dict[int, complex]:
    """Positions of the boats (shape plane) that fit their reports best, least
    squares: each seen neighbour says p_j - p_i = (its body vector turned by i's
    heading), each own estimate says p_i = estimate. Without any estimate the
    picture's centroid is the origin (the minimum-norm solution). Boats that see
    nobody and are seen by nobody, and have no estimate, are left out."""
    ids = sorted(views)
    index = {boat: k for k, boat in enumerate(ids)}
    rows: list[dict[int, float]] = []
    rhs: list[complex] = []
    linked: set[int] = set()
    for boat in ids:
        view = views[boat]
        if view.estimate_ne is not None:
            north, east = view.estimate_ne
            rows.append({index[boat]: _ESTIMATE_WEIGHT})
            rhs.append(_ESTIMATE_WEIGHT * complex(east, north))
            linked.add(boat)
        if view.heading_rad is None:
            continue
        for other, x_fwd, y_stbd in view.neighbours:
            if other not in index or other == boat:
                continue
            rows.append({index[other]: 1.0, index[boat]: -1.0})
            rhs.append(body_to_plane(x_fwd, y_stbd, view.heading_rad))
            linked.update((boat, other))
    if not rows:
        return {}
    a = np.zeros((len(rows), len(ids)))
    for r, row in enumerate(rows):
        for k, w in row.items():
            a[r, k] = w
    b = np.asarray(rhs)
    solution = (np.linalg.lstsq(a, b.real, rcond=None)[0] + 1j * np.linalg.lstsq(a, b.imag, rcond=None)[0])
    return {boat: complex(solution[index[boat]]) for boat in ids if boat in linked}


@dataclass(frozen=True)
class ShapeFit:
    fitted: dict[int, complex]     # the desired shape moved onto the picture, per boat
    error_m: float                 # mean over the shape's sensed pairs present, after the fit
    rotation_rad: float


def fit_to_shape(positions: Mapping[int, complex], shape: Shape | None) -> ShapeFit | None:
    """The shape rotated and moved onto the boats present (no scaling, no mirror:
    onboard/formation/metrics.py) and e_f over the sensed pairs among them. None:
    fewer than two of the shape's boats in the picture."""
    if shape is None:
        return None
    present = [b for b in shape.ids if b in positions]
    if len(present) < 2:
        return None
    actual = np.asarray([positions[b] for b in present])
    desired = shape.positions_m[[shape.index_of(b) for b in present]]
    fitted, rotation, _ = fit_shape(actual, desired)
    where = {b: k for k, b in enumerate(present)}
    errors = []
    for i, j in shape.sensed_pairs():
        a, b = shape.ids[i], shape.ids[j]
        if a in where and b in where:
            ka, kb = where[a], where[b]
            errors.append(abs((actual[kb] - actual[ka]) - (fitted[kb] - fitted[ka])))
    error = float(np.mean(errors)) if errors else float(np.mean(np.abs(actual - fitted)))
    return ShapeFit({b: complex(fitted[where[b]]) for b in present}, error, cmath.phase(rotation))
