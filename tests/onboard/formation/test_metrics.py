import math

import numpy as np
import pytest

from onboard.formation.metrics import (SeparationTracker, convergence_time_s, fit_shape,
                                       formation_error, ne_to_plane, separations_m)
from onboard.formation.shapes import load_shape, make_shape


def plane_to_ne(c):
    c = np.asarray(c)
    return np.column_stack([c.imag, c.real])


def square():
    z = np.array([0, 1, 1 + 1j, 1j])
    return make_shape("square", [1, 2, 3, 4], z, 1.0, ~np.eye(4, dtype=bool))


def test_plane_convention():
    assert ne_to_plane([[1.0, 0.0]])[0] == 1j       # north is "up" in the drawing
    assert ne_to_plane([[0.0, 1.0]])[0] == 1.0      # east is "right"


def test_exact_shape_anywhere_has_zero_error():
    shape = load_shape("raft-2x3")
    world = shape.positions_m * np.exp(2.2j) + (12 - 30j)
    err = formation_error(plane_to_ne(world), shape)
    assert err.e_f_m < 1e-12 and np.all(err.per_agent_m < 1e-12)
    assert err.rotation_rad == pytest.approx(2.2)


def test_mirror_image_is_an_error():
    shape = load_shape("raft-2x3")
    assert formation_error(plane_to_ne(np.conj(shape.positions_m)), shape).e_f_m > 1.0


def test_scale_is_not_fitted_hand_computed():
    # square of side 1 blown up 10 % about its centre: by symmetry the best rotation
    # is none; each side is off by 0.1, each diagonal by 0.1 sqrt 2
    shape = square()
    centre = 0.5 + 0.5j
    actual = centre + 1.1 * (shape.coords - centre)
    err = formation_error(plane_to_ne(actual), shape)
    expected = (4 * 0.1 + 2 * 0.1 * math.sqrt(2)) / 6
    assert err.e_f_m == pytest.approx(expected)
    assert np.allclose(err.per_agent_m, (0.2 + 0.1 * math.sqrt(2)) / 3)


def test_bent_line_hand_computed():
    # desired (-1,0),(0,0),(1,0); the middle boat h off the line: the fit moves the
    # shape h/3 towards it without turning it; pairs (1,2) and (2,3) are off by h,
    # (1,3) not at all: e_f = 2h/3, per agent h/2, h, h/2
    h = 0.3
    shape = make_shape("line3", [1, 2, 3], [-1, 0, 1], 1.0, ~np.eye(3, dtype=bool))
    actual = np.array([-1, h * 1j, 1])
    fitted, rotation, translation = fit_shape(actual, shape.positions_m)
    assert rotation == pytest.approx(1.0) and translation == pytest.approx(h / 3 * 1j)
    err = formation_error(plane_to_ne(actual), shape)
    assert err.e_f_m == pytest.approx(2 * h / 3)
    assert np.allclose(err.per_agent_m, [h / 2, h, h / 2])


def test_only_sensed_pairs_count():
    shape = load_shape("x-5")
    pairs = shape.sensed_pairs()
    assert len(pairs) == 8                       # 4 centre-corner + 4 sides, no diagonals
    world = shape.positions_m.copy()
    world[0] += 0.2                              # move corner 1 by 0.2 m east
    err = formation_error(plane_to_ne(world), shape)
    assert 0 < err.e_f_m < 0.2
    explicit = formation_error(plane_to_ne(world), shape, pairs=pairs)
    assert explicit.e_f_m == err.e_f_m
    with pytest.raises(ValueError, match="has 5 boats"):
        formation_error(plane_to_ne(world[:4]), shape)


def test_convergence_time_counts_like_the_paper():
    times = np.arange(600) * 0.1
    e_f = np.where(np.arange(600) >= 482, 0.5, 2.0)
    assert convergence_time_s(times, e_f, 1.0) == pytest.approx(49.2)   # paper: e_t = 492 steps
    e_f = np.array([2, 0.5, 0.5, 0.5, 2] + [0.5] * 10 + [2])
    times = np.arange(len(e_f)) * 0.1
    assert convergence_time_s(times, e_f, 1.0) == pytest.approx(0.5 + 1.0)
    assert convergence_time_s(times, e_f, 0.1) is None
    assert convergence_time_s(times[:9], [0.0] * 9, 1.0) is None


def test_separation_and_collision_onsets():
    r = 0.6
    sep = separations_m(plane_to_ne([0, 1.0, 5.0]), r)
    assert sep[0, 1] == pytest.approx(1.0 - 1.2) and sep[0, 2] == pytest.approx(3.8)
    assert math.isinf(sep[1, 1])
    tracker = SeparationTracker(r)
    for gap in [3.0, 1.5, 1.0, 1.1, 2.0, 1.19, 1.19, 3.0]:   # contact, leave, contact again
        tracker.update(plane_to_ne([0, gap]))
    assert tracker.collisions == 2
    assert tracker.min_separation_m == pytest.approx(-0.2)
    starts_touching = SeparationTracker(r)
    starts_touching.update(plane_to_ne([0, 0.5]))
    assert starts_touching.collisions == 1
