"""What a formation looks like from the boats' own words: the error one boat sees,
and the map made from every boat's body-frame view (pure)."""
from __future__ import annotations

import cmath
import math

import numpy as np
import pytest

from onboard.comms.formation_view import BoatView, body_to_plane, fit_to_shape, local_formation_error, localise
from onboard.formation.shapes import load_shape

SHAPE = load_shape("raft-2x3")


def _body_view(positions: dict[int, complex], headings: dict[int, float], seen: dict[int, list[int]]):
    """Each boat's view of its neighbours in its body frame (x forward, y starboard)."""
    views = {}
    for boat, p in positions.items():
        h = headings[boat]
        out = []
        for other in seen.get(boat, []):
            d = positions[other] - p                     # east + i north
            north, east = d.imag, d.real
            out.append((other, north * math.cos(h) + east * math.sin(h), -north * math.sin(h) + east * math.cos(h)))
        views[boat] = BoatView(h, tuple(out))
    return views


def test_body_to_plane_turns_by_the_heading():
    assert body_to_plane(1.0, 0.0, 0.0) == pytest.approx(1j)                  # ahead, heading north: north
    assert body_to_plane(1.0, 0.0, math.pi / 2) == pytest.approx(1.0)          # heading east: east
    assert body_to_plane(0.0, 1.0, 0.0) == pytest.approx(1.0)                  # starboard, heading north: east


def test_a_boat_in_its_place_sees_no_error_whatever_its_heading():
    p = {b: SHAPE.positions_m[SHAPE.index_of(b)] for b in SHAPE.ids}
    for heading in (0.0, 1.0, -2.5):
        view = _body_view(p, {b: heading for b in p}, {1: list(SHAPE.neighbours(1))})[1]
        assert local_formation_error(1, view.neighbours, SHAPE) == pytest.approx(0.0, abs=1e-9)
    moved = {**p, 2: p[2] + 0.5}
    view = _body_view(moved, {b: 0.3 for b in p}, {1: [2]})[1]
    assert local_formation_error(1, view.neighbours, SHAPE) == pytest.approx(0.5, abs=0.02)  # |3.5 - 3| after rotation
    assert local_formation_error(1, [], SHAPE) is None


def test_the_map_from_body_views_is_the_truth_up_to_a_translation():
    rng = np.random.default_rng(3)
    truth = {b: complex(*rng.uniform(-20, 20, 2)) for b in SHAPE.ids}
    headings = {b: float(rng.uniform(-math.pi, math.pi)) for b in SHAPE.ids}
    seen = {b: list(SHAPE.neighbours(b)) for b in SHAPE.ids}
    picture = localise(_body_view(truth, headings, seen))
    offset = np.mean([picture[b] - truth[b] for b in SHAPE.ids])
    assert max(abs(picture[b] - offset - truth[b]) for b in SHAPE.ids) < 1e-9
    # an own estimate pins the picture to the world
    views = _body_view(truth, headings, seen)
    views[1] = BoatView(views[1].heading_rad, views[1].neighbours, estimate_ne=(truth[1].imag, truth[1].real))
    pinned = localise(views)
    assert max(abs(pinned[b] - truth[b]) for b in SHAPE.ids) < 1e-6


def test_the_shape_fits_a_rotated_formation_exactly_and_counts_a_misplaced_boat():
    rotation = cmath.exp(0.7j)
    formed = {b: rotation * SHAPE.positions_m[SHAPE.index_of(b)] + (5 - 3j) for b in SHAPE.ids}
    fit = fit_to_shape(formed, SHAPE)
    assert fit.error_m == pytest.approx(0.0, abs=1e-9) and fit.rotation_rad == pytest.approx(0.7)
    formed[4] += 1.0
    assert fit_to_shape(formed, SHAPE).error_m > 0.1
    assert fit_to_shape({1: 0j}, SHAPE) is None
