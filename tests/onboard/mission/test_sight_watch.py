"""A formation boat's sight: blind only once it has had a neighbour near, then
slowing, holding, and the first sighting ending it."""
import pytest

from onboard.config_reader import FieldError
from onboard.mission.sight import BlindConfig, SightWatch

ON = BlindConfig(enabled=True)


def run(watch, start_s, end_s, ranges):
    events = []
    t = start_s
    while t < end_s - 1e-9:
        events += [e[0] for e in watch.update(round(t, 3), ranges)]
        t += 0.1
    return events


def test_a_boat_that_never_had_a_neighbour_near_is_searching_not_blind():
    watch = SightWatch(ON)
    assert run(watch, 0, 5, [20.0]) == [] and run(watch, 5, 20, []) == []
    assert watch.speed_factor(20.0) == 1.0


def test_near_then_nobody_slows_then_holds_and_a_sighting_ends_it():
    watch = SightWatch(ON)
    assert run(watch, 0, 5, [3.0, 4.5]) == []
    assert run(watch, 5, 6.05, []) == ["sight_lost"]
    assert watch.speed_factor(6.0) == pytest.approx(1.0, abs=0.06)
    assert watch.speed_factor(6.9) == pytest.approx(0.55, abs=0.06)
    assert run(watch, 6.1, 9, []) == ["sight_hold"] and watch.speed_factor(8.0) == 0.0
    assert run(watch, 9, 9.05, [3.2]) == ["sight_regained"] and watch.speed_factor(9.0) == 1.0


def test_off_by_default_and_bounds_in_order():
    watch = SightWatch(BlindConfig())
    assert run(watch, 0, 1, [3.0]) + run(watch, 1, 10, []) == []
    with pytest.raises(FieldError, match="hold_after_s"):
        BlindConfig(slow_after_s=3.0, hold_after_s=2.0)
