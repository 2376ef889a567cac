import math

import pytest

from hil_sim.path_geometry import locate_on_path, path_length_m


def test_cross_track_sign_is_starboard_positive():
    # travelling north: east of the line is starboard
    assert locate_on_path([[0, 0], [100, 0]], 50, 2).cross_track_m == pytest.approx(2)
    assert locate_on_path([[0, 0], [100, 0]], 50, -3).cross_track_m == pytest.approx(-3)
    # travelling east: south of the line is starboard
    assert locate_on_path([[0, 0], [0, 100]], -1, 30).cross_track_m == pytest.approx(1)


def test_along_track_accumulates_over_segments():
    path = [[0, 0], [10, 0], [10, 10]]
    position = locate_on_path(path, 10.5, 4)
    assert position.segment == 1
    assert position.along_track_m == pytest.approx(14)
    assert position.cross_track_m == pytest.approx(-0.5)  # north of an eastbound leg is port
    assert path_length_m(path) == pytest.approx(20)


def test_degenerate_path_refused():
    with pytest.raises(ValueError):
        locate_on_path([[1, 1]], 0, 0)
    with pytest.raises(ValueError):
        locate_on_path([[1, 1], [1, 1]], 0, 0)


def test_diagonal():
    position = locate_on_path([[0, 0], [10, 10]], 10, 0)
    assert position.along_track_m == pytest.approx(math.sqrt(50))
    assert position.cross_track_m == pytest.approx(-math.sqrt(50))
