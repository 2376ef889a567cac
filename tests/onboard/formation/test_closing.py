"""The closing push: the range rate to the boats near this one, the push away from
a hull that closes faster than the braking envelope allows, and the keep-off
command's speed along the axis."""
import math

import pytest

from onboard.formation.avoidance import braking_speed_limit
from onboard.formation.closing import (RangeWatch, allowed_closing_mps, closing_push, keep_off_command,
                                       range_rate_mps)
from onboard.formation.controller import FormationController
from onboard.formation.hull_command import FormationCommand
from onboard.formation.params import AgentGains, ControlParams

from .views import around, rotate, seen

PARAMS = ControlParams()
# what the law asked: a turn to port while deflected
TURNING = FormationCommand(-1.2, 0.05, "deflected", (0.02, -0.05))


def test_range_rate_is_the_least_squares_slope():
    assert range_rate_mps([(0.0, 2.0), (0.5, 1.9), (1.0, 1.8)]) == pytest.approx(-0.2)
    assert range_rate_mps([(0.0, 2.0), (0.1, 2.1), (0.2, 1.9), (0.3, 2.0)]) == pytest.approx(-0.2)
    assert range_rate_mps([(0.0, 2.0), (0.1, 1.9)]) is None              # too few
    assert range_rate_mps([(1.0, 2.0), (1.0, 1.9), (1.0, 1.8)]) is None  # one instant


def _approach(watch, speed_mps, start_m, heading_swing_rad=0.0, steps=11, dt=0.1):
    """Feed watch a boat dead ahead closing at speed_mps while this boat's frame turns
    by heading_swing_rad per step; the last step's rates."""
    rates = {}
    for k in range(steps):
        xy = rotate((start_m - speed_mps * k * dt, 0.0), heading_swing_rad * k)
        rates = watch.update(seen({7: xy}), k * dt)
    return rates


def test_the_watch_gives_the_range_rate_whatever_the_boat_turns():
    assert _approach(RangeWatch(PARAMS), 0.3, 2.0)[7] == pytest.approx(-0.3)
    # the range does not change when the observer turns: the same rate
    assert _approach(RangeWatch(PARAMS), 0.3, 2.0, heading_swing_rad=0.2)[7] == pytest.approx(-0.3)
    # not before half a window of history
    assert _approach(RangeWatch(PARAMS), 0.3, 2.0, steps=5) == {}
    # a boat beyond detect_radius_m is not watched
    assert _approach(RangeWatch(PARAMS), 0.3, 5.0) == {}


def test_the_window_forgets_old_ranges_and_boats_gone():
    watch = RangeWatch(PARAMS)
    for k in range(11):                                   # 1 s opening at 0.2 m/s ...
        watch.update(seen({7: (1.6 + 0.02 * k, 0.0)}), k * 0.1)
    for k in range(11, 22):                               # ... then 1 s closing at 0.3 m/s
        rates = watch.update(seen({7: (1.8 - 0.03 * (k - 10), 0.0)}), k * 0.1)
    assert rates[7] == pytest.approx(-0.3)                # only the last window counts
    assert watch.update(seen({}), 3.5) == {}
    assert watch.update(seen({7: (1.5, 0.0)}), 3.6) == {}  # out of view longer than the window: new history


def test_the_allowance_is_both_boats_under_the_braking_envelope():
    a = PARAMS.brake_decel_mps2
    assert allowed_closing_mps(2.0, PARAMS) == pytest.approx(2 * math.sqrt(a * 0.6))
    assert allowed_closing_mps(PARAMS.avoid_radius_m, PARAMS) == 0.0
    assert allowed_closing_mps(1.0, PARAMS) == 0.0                    # inside the keep-out


def test_no_push_while_the_gap_closes_within_the_allowance():
    near = around({7: (2.0, 0.0)}, PARAMS)
    within = allowed_closing_mps(2.0, PARAMS) + PARAMS.closing_margin_mps - 1e-9
    assert closing_push(near, {7: -within}, PARAMS) == (0.0, 0.0)
    assert closing_push(near, {7: 0.3}, PARAMS) == (0.0, 0.0)         # opening
    assert closing_push(near, {}, PARAMS) == (0.0, 0.0)               # no rate yet
    off = ControlParams(closing_gain=0.0)
    assert closing_push(around({7: (1.3, 0.0)}, off), {7: -1.0}, off) == (0.0, 0.0)


def test_a_hull_closing_too_fast_pushes_straight_away_by_the_excess():
    # inside the keep-out every closing beyond the margin is excess
    push = closing_push(around({7: (0.0, 1.3)}, PARAMS), {7: -0.15}, PARAMS)
    assert push[0] == pytest.approx(0.0, abs=1e-12)
    assert push[1] == pytest.approx(-PARAMS.closing_gain * (0.15 - PARAMS.closing_margin_mps))
    # capped at the escape speed, summed over boats
    push = closing_push(around({7: (1.3, 0.0), 8: (0.0, -1.3)}, PARAMS), {7: -2.0, 8: -2.0}, PARAMS)
    assert math.hypot(*push) == pytest.approx(PARAMS.escape_speed_mps)
    assert push[0] < 0.0 and push[1] > 0.0


def test_keeping_off_sets_the_speed_along_the_axis_and_keeps_the_turn():
    alone = around({7: (-0.5, 1.2)}, PARAMS)             # aft, to starboard
    ahead = keep_off_command(TURNING, (0.2, -0.3), alone, PARAMS)
    assert (ahead.heading_rel_rad, ahead.mode, ahead.velocity_body) == (-1.2, "keeping_off", (0.02, -0.05))
    assert ahead.speed_mps == pytest.approx(math.hypot(0.2, -0.3))
    # away leads aft: astern, at most reverse_speed_mps
    astern = keep_off_command(TURNING, (-0.35, -0.2), around({7: (0.5, 1.2)}, PARAMS), PARAMS)
    assert astern.speed_mps == -PARAMS.reverse_speed_mps and astern.heading_rel_rad == -1.2
    # never slower away than the law's own speed, the same way
    faster = FormationCommand(-1.2, 0.5, "separating", (0.5, -0.1))
    assert keep_off_command(faster, (0.2, -0.3), alone, PARAMS).speed_mps == pytest.approx(0.5)
    backing = FormationCommand(-1.2, 0.35, "separating", (0.35, -0.1))
    assert keep_off_command(backing, (-0.1, -0.1), around({7: (0.5, 1.2)}, PARAMS),
                            PARAMS).speed_mps == pytest.approx(-math.hypot(0.1, 0.1))
    # a boat close ahead: the braking envelope holds it back, or stops it
    boxed = around({7: (-0.5, 1.2), 8: (1.5, 0.0)}, PARAMS)
    assert keep_off_command(TURNING, (0.3, -0.1), boxed, PARAMS).speed_mps == pytest.approx(braking_speed_limit(0.0, boxed, PARAMS))
    assert braking_speed_limit(0.0, boxed, PARAMS) < 0.2
    assert keep_off_command(TURNING, (0.3, -0.1), around({7: (-0.5, 1.2), 8: (1.3, 0.0)}, PARAMS), PARAMS).speed_mps == 0.0


def test_the_controller_keeps_off_a_stranger_drifting_in_and_is_unchanged_otherwise():
    gains = AgentGains(1, {2: complex(-0.5, 0.0)}, {2: 3.0})
    drifting, steady, twin = (FormationController(gains, PARAMS) for _ in range(3))
    inert = FormationController(gains, ControlParams(closing_gain=0.0))
    for k in range(12):
        t = 0.1 * k
        # neighbour 2 ahead at its place; stranger 9 aft-starboard, closing at 0.3 m/s inside the keep-out
        command = drifting.step({2: (3.0, 0.0), 9: (-0.5, 1.35 - 0.03 * k)}, t)
        # the same stranger at rest: the push never acts, the command is the plain law's
        calm = steady.step({2: (3.0, 0.0), 9: (-0.5, 1.35)}, t)
        assert calm == inert.step({2: (3.0, 0.0), 9: (-0.5, 1.35)}, t)
        twin.step({2: (3.0, 0.0), 9: (-0.5, 1.35)}, t)
    assert command.mode == "keeping_off"
    assert command.speed_mps > 0.0                       # the bow leads away from it
    assert calm.mode != "keeping_off"
