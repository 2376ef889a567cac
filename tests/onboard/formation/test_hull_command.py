"""The hull command alone: heading change and signed speed along the axis, stern
first with hysteresis, the heading correction weight, and the leading end's checks."""
import math

import pytest

from onboard.formation.avoidance import braking_speed_limit
from onboard.formation.hull_command import boat_command, correction_axis, steer, wants_reverse
from onboard.formation.params import ControlParams

from .views import around

PARAMS = ControlParams()
EMPTY = around({}, PARAMS)


def test_speed_is_the_bow_component_and_never_astern_when_backing_is_off():
    ahead = boat_command((1.0, 0.0), EMPTY, PARAMS, "formation")
    assert ahead.heading_rel_rad == 0.0 and ahead.speed_mps == pytest.approx(1.0)
    stbd = boat_command((0.5, 0.5 * math.sqrt(3)), EMPTY, PARAMS, "formation")
    assert stbd.heading_rel_rad == pytest.approx(math.radians(60))      # to starboard: +
    assert stbd.speed_mps == pytest.approx(0.5)
    no_backing = ControlParams(reverse_speed_mps=0.0)
    astern = boat_command((-1.0, 0.1), EMPTY, no_backing, "formation")
    assert astern.speed_mps == 0.0 and abs(astern.heading_rel_rad) > 3.0
    assert boat_command((0.0, 0.0), EMPTY, PARAMS, "hold").speed_mps == 0.0
    assert boat_command((3.0, 0.0), EMPTY, PARAMS, "formation").speed_mps == PARAMS.max_speed_mps


def test_backing_points_the_stern_at_the_velocity_slowly():
    v = (-0.2, 0.05)                                    # behind, a little to starboard
    back = boat_command(v, EMPTY, PARAMS, "formation", reversing=True)
    # the stern turns towards the velocity: the bow swings to port
    assert back.heading_rel_rad == pytest.approx(math.atan2(0.05, -0.2) - math.pi)
    assert back.speed_mps == pytest.approx(-0.2)       # the component along the bow, astern
    fast = boat_command((-1.0, 0.0), EMPTY, PARAMS, "formation", reversing=True)
    assert fast.speed_mps == pytest.approx(-PARAMS.reverse_speed_mps)
    # turning round (not backing) with backing allowed: it already moves the right way
    turning = boat_command((-1.0, 0.1), EMPTY, PARAMS, "formation")
    assert abs(turning.heading_rel_rad) > 3.0 and turning.speed_mps == pytest.approx(-PARAMS.reverse_speed_mps)
    # a boat close astern: the stern must not drive into it
    assert boat_command(v, around({7: (-1.8, 0.0)}, PARAMS), PARAMS, "formation",
                        reversing=True).speed_mps == 0.0
    # ... and the braking envelope holds astern too
    quick = ControlParams(reverse_speed_mps=1.0)
    assert boat_command((-1.0, 0.0), around({7: (-2.4, 0.0)}, quick), quick, "formation",
                        reversing=True).speed_mps == pytest.approx(-math.sqrt(0.25 * 1.0))


def test_backing_switches_with_hysteresis_and_only_when_slow():
    p = ControlParams(reverse_speed_mps=0.3, reverse_hysteresis_rad=math.radians(40))

    def v(deg, speed=0.2):
        return (speed * math.cos(math.radians(deg)), speed * math.sin(math.radians(deg)))

    assert not wants_reverse(v(120), p, reversing=False)        # within 90 + 40 of the bow
    assert wants_reverse(v(140), p, reversing=False)
    assert wants_reverse(v(-140), p, reversing=False)
    assert wants_reverse(v(60), p, reversing=True)              # keeps backing down to 90 - 40
    assert not wants_reverse(v(45), p, reversing=True)
    assert not wants_reverse(v(170, speed=0.35), p, reversing=False)   # too fast: turn round
    assert wants_reverse(v(170, speed=0.4), p, reversing=True)         # ... but 1.5x to stop backing
    assert not wants_reverse(v(170, speed=0.5), p, reversing=True)
    assert not wants_reverse(v(170), ControlParams(reverse_speed_mps=0.0), reversing=True)
    assert wants_reverse((0.0, 0.0), p, reversing=True) and not wants_reverse((0.0, 0.0), p, False)


def test_the_bow_in_a_cone_turns_first():
    # the law wants to go to starboard, but the bow points at a close boat: turn first
    command = boat_command((0.3, 0.8), around({7: (1.8, 0.0)}, PARAMS), PARAMS, "deflected")
    assert command.speed_mps == 0.0 and command.heading_rel_rad > 0


def test_an_end_leading_away_from_an_intruder_moves_within_the_envelope():
    """Bow in a cone, a boat inside the keep-out astern: with the separation push along
    the bow the boat creeps ahead, no faster than the envelope toward the boat ahead."""
    wedged = around({101: (-1.2, 0.0), 102: (1.9, 0.05)}, PARAMS)
    v = (1.0, 0.0)
    assert boat_command(v, wedged, PARAMS, "separating").speed_mps == 0.0          # no push: turn first
    creeping = boat_command(v, wedged, PARAMS, "separating", separation_body=(0.2, 0.0))
    assert 0.0 < creeping.speed_mps == pytest.approx(braking_speed_limit(0.0, wedged, PARAMS))
    # astern the same, mirrored
    mirrored = around({101: (1.2, 0.0), 102: (-1.9, 0.05)}, PARAMS)
    backing = boat_command((-0.2, 0.0), mirrored, PARAMS, "separating", reversing=True,
                           separation_body=(-0.2, 0.0))
    assert -PARAMS.reverse_speed_mps <= backing.speed_mps < 0.0


def test_the_axis_aims_at_the_cruise_plus_a_share_of_the_correction():
    cruise, v = (0.2, 0.0), (0.2, -0.1)                       # a correction of 0.1 m/s to port
    axis = correction_axis(v, cruise, "formation", PARAMS)
    assert axis == pytest.approx((0.2, -0.1 * PARAMS.heading_correction_weight))
    assert correction_axis(v, cruise, "deflected", PARAMS) is None
    assert correction_axis(v, (0.0, 0.0), "formation", PARAMS) is None
    assert correction_axis(v, cruise, "formation", ControlParams(heading_correction_weight=1.0)) is None
    # the speed is still the whole velocity's component along the bow
    command = boat_command(v, EMPTY, PARAMS, "formation", axis_body=axis)
    assert command.heading_rel_rad == pytest.approx(math.atan2(axis[1], axis[0]))
    assert command.speed_mps == pytest.approx(0.2) and command.velocity_body == v


def test_steer_carries_the_backing_state_and_cruises_bow_first():
    behind = (-0.2, 0.01)
    command, reversing = steer(behind, EMPTY, PARAMS, "formation", (0.0, 0.0), (0.0, 0.0), False)
    assert reversing and command.speed_mps < 0.0
    # within 90 deg + hysteresis of the bow, it keeps backing only because it already was
    near_beam = (-0.2 * math.cos(1.0), 0.2 * math.sin(1.0))
    assert steer(near_beam, EMPTY, PARAMS, "formation", (0.0, 0.0), (0.0, 0.0), True)[1]
    assert not steer(near_beam, EMPTY, PARAMS, "formation", (0.0, 0.0), (0.0, 0.0), False)[1]
    # cruising: never backs
    command, reversing = steer(behind, EMPTY, PARAMS, "formation", (-0.2, 0.0), (0.0, 0.0), True)
    assert not reversing and abs(command.heading_rel_rad) > 3.0
