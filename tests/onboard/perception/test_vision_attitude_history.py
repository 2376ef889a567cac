"""The attitude history (onboard/perception/attitude_history.py) that both the
vision front end and the neighbour table look past attitudes up in."""
from __future__ import annotations

import math

import pytest

from onboard.perception.attitude_history import AttitudeHistory


def test_interpolates_on_the_short_arc_and_refuses_to_guess():
    h = AttitudeHistory(keep_ms=1000, max_extrapolation_ms=100)
    assert h.at(0) is None and h.heading_at(0) is None
    h.add(1000, 0.0, 0.0, math.radians(179.0))
    h.add(1050, 0.02, 0.0, math.radians(-179.0))      # crossed +-180 to starboard
    mid = h.at(1025)
    assert abs(math.degrees(mid.heading_rad)) == pytest.approx(180.0, abs=1e-6)   # not 0: the short arc
    assert mid.roll_rad == pytest.approx(0.01)
    assert math.degrees(h.heading_at(1010)) == pytest.approx(179.4)
    assert h.at(1120).heading_rad == pytest.approx(math.radians(-179.0))   # nearest, within 100 ms
    assert h.at(950).heading_rad == pytest.approx(math.radians(179.0))
    assert h.at(1200) is None                                            # IMU silent: no guess
    assert h.at(850) is None
    h.add(1040, 0.0, 0.0, 1.0)                                           # out of order: ignored
    assert h.at(1050).heading_rad == pytest.approx(math.radians(-179.0))
    h.add(1050, 0.03, 0.0, math.radians(-178.0))                         # same stamp: the newer value
    assert h.at(1050).roll_rad == 0.03 and len(h) == 2
    h.add(3000, 0.0, 0.0, 0.5)                                           # the window moves on
    assert len(h) == 1
    h.clear()
    assert len(h) == 0 and h.at(3000) is None


def test_a_sample_time_gives_that_sample_exactly():
    """No wrap arithmetic on a stored heading: a capture at an ATTITUDE's own stamp
    gets that heading to the last bit."""
    h = AttitudeHistory()
    headings = [0.1, 0.30000000000000004, -2.9, 3.1]
    for k, heading in enumerate(headings):
        h.add(1000 + 100 * k, 0.01 * k, -0.02 * k, heading)
    for k, heading in enumerate(headings):
        a = h.at(1000 + 100 * k)
        assert (a.roll_rad, a.pitch_rad, a.heading_rad) == (0.01 * k, -0.02 * k, heading)


def test_non_finite_samples_are_ignored():
    h = AttitudeHistory()
    h.add(1000, 0.0, 0.0, float("nan"))
    h.add(1100, float("inf"), 0.0, 0.0)
    assert len(h) == 0
