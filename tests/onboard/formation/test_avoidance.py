"""Collision avoidance alone: the surroundings and their cones, deflection, blocking
and the escape, the gridlock timer, the obstacle memory, separation and braking."""
import math

import numpy as np
import pytest

from onboard.formation.avoidance import (Gridlock, ObstacleMemory, avoid_collisions, braking_speed_limit,
                                         collision_cones, escape_wait_s, limit_for_braking,
                                         separation_velocity)
from onboard.formation.params import ControlParams

from .views import around, seen

PARAMS = ControlParams()


def test_surroundings_hold_every_boat_and_cones_for_the_near_ones():
    s = around({7: (2.0, 0.0), 8: (0.0, -1.0), 9: (10.0, 10.0)}, PARAMS)
    assert [o.boat_id for o in s.obstacles] == [7, 8, 9]
    assert s.obstacles[1].distance_m == 1.0 and s.obstacles[1].bearing_rad == pytest.approx(-math.pi / 2)
    assert s.obstacles[2].distance_m == pytest.approx(math.hypot(10, 10))
    # cones for the two within detect_radius_m only; 90 deg inside the keep-out
    assert s.cones == collision_cones(s.obstacles, PARAMS)
    assert [tuple(c) for c in s.cones] == [(0.0, math.asin(1.4 / 2.0)), (-math.pi / 2, math.pi / 2)]
    assert list(s.seen) == [7, 8, 9]


def test_cone_deflects_keeping_speed_and_ties_go_to_starboard():
    obs = around({7: (2.0, 0.0)}, PARAMS)                   # dead ahead, 2 m
    cones = obs.cones
    assert cones[0][1] == pytest.approx(math.asin(1.4 / 2.0))
    out = avoid_collisions((1.0, 0.0), obs, PARAMS)
    assert out.mode == "deflected"
    angle = math.atan2(out.velocity_body[1], out.velocity_body[0])
    assert angle > 0                                        # starboard
    assert angle > cones[0][1] and math.hypot(*out.velocity_body) == pytest.approx(1.0)
    # a boat beyond the detection radius does not matter
    assert avoid_collisions((1.0, 0.0), around({7: (2.3, 0.0)}, PARAMS), PARAMS).mode == "clear"
    assert avoid_collisions((0.0, 0.0), obs, PARAMS).mode == "clear"


def test_blocked_then_escape():
    obs = around({7: (1.5, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}, PARAMS)   # close ahead and on both beams
    assert avoid_collisions((1.0, 0.0), obs, PARAMS).mode == "blocked"
    escape = avoid_collisions((1.0, 0.0), obs, PARAMS, escape=True)
    assert escape.mode == "escape"
    assert math.hypot(*escape.velocity_body) == pytest.approx(PARAMS.escape_speed_mps)
    assert escape.velocity_body[0] < 0                      # astern is the only way out


def test_surrounded_boat_stops_even_when_escaping():
    ring = {k: (1.3 * math.cos(a), 1.3 * math.sin(a))
            for k, a in enumerate(np.linspace(0, 2 * math.pi, 4, endpoint=False))}
    assert avoid_collisions((1.0, 0.3), around(ring, PARAMS), PARAMS, escape=True).mode == "blocked"


@pytest.mark.parametrize("seed", range(20))
def test_avoidance_never_turns_ninety_degrees_or_more(seed):
    """The stability condition Re(d_i) >= 0: the output has a non-negative component
    along the law's velocity (zero when stopped)."""
    rng = np.random.default_rng(seed)
    obs = around({k: tuple(rng.uniform(-3, 3, 2)) for k in range(rng.integers(1, 6))}, PARAMS)
    u = tuple(rng.normal(0, 1, 2))
    out = avoid_collisions(u, obs, PARAMS)
    assert out.velocity_body[0] * u[0] + out.velocity_body[1] * u[1] >= -1e-12
    if out.mode in ("clear", "deflected"):
        v = out.velocity_body
        assert not any(abs(math.atan2(math.sin(math.atan2(v[1], v[0]) - c),
                                      math.cos(math.atan2(v[1], v[0]) - c))) < h
                       for c, h in obs.cones)


def test_gridlock_escapes_after_its_wait_for_its_duration_then_waits_again():
    g = Gridlock(wait_s=4.0, duration_s=3.0)
    assert [g.escaping(t) for t in (0.0, 2.0, 3.9)] == [False, False, False]
    assert g.escaping(4.0) and g.escaping(6.9)
    assert not g.escaping(7.0)                               # spent: the wait starts again
    assert not g.escaping(10.9) and g.escaping(11.0)
    g.clear()                                                # free again: a fresh wait
    assert not g.escaping(12.0) and not g.escaping(15.9) and g.escaping(16.0)


def test_escape_wait_is_staggered_by_id():
    assert escape_wait_s(PARAMS, 3) == pytest.approx(PARAMS.gridlock_wait_s + 3 * PARAMS.gridlock_stagger_s)
    assert escape_wait_s(PARAMS, 13) == escape_wait_s(PARAMS, 3)
    assert escape_wait_s(PARAMS, 10) == PARAMS.gridlock_wait_s


def test_obstacle_memory_keeps_a_boat_that_blinked_out_for_its_hold():
    memory = ObstacleMemory(hold_s=0.3)
    assert list(memory.recall(seen({7: (2.0, 0.0), 8: (0.0, 1.5)}), 0.0)) == [7, 8]
    kept = memory.recall(seen({7: (1.9, 0.0)}), 0.2)
    assert list(kept) == [7, 8] and kept[7].x_fwd_m == 1.9 and kept[8].y_stbd_m == 1.5   # 8 stale
    assert list(memory.recall(seen({7: (1.8, 0.0)}), 0.35)) == [7]                       # 8 gone


def test_separation_backs_away_from_a_boat_inside_the_keep_out():
    assert separation_velocity(around({7: (2.0, 0.0)}, PARAMS), PARAMS) == (0.0, 0.0)
    sx, sy = separation_velocity(around({7: (1.2, 0.0)}, PARAMS), PARAMS)
    assert sx == pytest.approx(-PARAMS.separation_gain_per_s * 0.2) and sy == 0.0
    assert math.hypot(*separation_velocity(around({7: (0.1, 0.1)}, PARAMS), PARAMS)) == \
        pytest.approx(PARAMS.escape_speed_mps)
    both = separation_velocity(around({7: (1.0, 0.0), 8: (-1.0, 0.0)}, PARAMS), PARAMS)
    assert math.hypot(*both) < 1e-12                       # squeezed evenly: no way out
    off = ControlParams(separation_gain_per_s=0.0)
    assert separation_velocity(around({7: (1.0, 0.0)}, off), off) == (0.0, 0.0)


def test_braking_envelope():
    obs = around({7: (2.4, 0.0)}, PARAMS)                   # 1 m beyond the keep-out radius
    assert braking_speed_limit(0.0, obs, PARAMS) == pytest.approx(math.sqrt(0.25 * 1.0))
    assert braking_speed_limit(math.pi, obs, PARAMS) == math.inf
    # at 60 deg off the line to it the speed may be twice as high
    assert braking_speed_limit(math.radians(60), obs, PARAMS) == pytest.approx(2 * math.sqrt(0.25))
    assert limit_for_braking((2.0, 0.0), obs, PARAMS) == pytest.approx((0.5, 0.0))
    assert limit_for_braking((0.3, 0.0), obs, PARAMS) == (0.3, 0.0)
    assert limit_for_braking((-2.0, 0.0), obs, PARAMS) == (-2.0, 0.0)


def test_braking_envelope_allows_for_the_surge_models_lag():
    modelled = ControlParams(surge_drag_linear_per_s=0.18, surge_drag_quadratic_per_m=0.29,
                             speed_time_constant_s=0.5)
    assert modelled.surge_model and not PARAMS.surge_model
    assert braking_speed_limit(0.0, around({7: (2.4, 0.0)}, modelled), modelled) == \
        pytest.approx(math.sqrt(0.25) - 0.25 * 0.5)
    assert braking_speed_limit(0.0, around({7: (1.45, 0.0)}, modelled), modelled) == 0.0


# The bay's surge model (the formation scenarios' control overrides)
BAY = ControlParams(surge_drag_linear_per_s=0.1818, surge_drag_quadratic_per_m=0.2909, thrust_lag_s=0.235)


def test_within_the_braking_envelopes_reach_the_whole_half_plane_towards_a_boat_is_closed():
    closed = BAY.avoid_radius_m + BAY.brake_decel_mps2 * BAY.speed_time_constant_s ** 2
    just_inside, just_outside = around({9: (closed - 0.01, 0.0)}, BAY), around({9: (closed + 0.01, 0.0)}, BAY)
    assert just_inside.cones[0].half_angle_rad == math.pi / 2
    assert just_outside.cones[0].half_angle_rad == pytest.approx(math.asin(BAY.avoid_radius_m / (closed + 0.01)))
    # what the wider cone closes is what the envelope brakes to nought
    assert braking_speed_limit(math.radians(80), just_inside, BAY) == 0.0
    # with no surge model there is no lag, and the cone is the keep-out's
    assert around({9: (1.45, 0.0)}, PARAMS).cones[0].half_angle_rad == pytest.approx(math.asin(1.4 / 1.45))


def test_a_boat_next_to_a_close_boat_is_deflected_where_it_can_move_not_at_speed_zero():
    # grid-3x3 seed 2 at 100 s: boat 7 wants its place beyond boat 9 (1.46 m off its
    # port quarter). The keep-out cone's edge left it a direction the braking
    # envelope stopped, and it sat "deflected" at speed 0 (so never blocked, never
    # escaping) for three minutes
    s = around({3: (7.514, 2.568), 5: (4.61, -0.604), 6: (4.39, 2.379), 8: (1.951, -1.174),
                9: (-0.707, -1.277)}, BAY)
    wanted = (0.3 * math.cos(math.radians(-100)), 0.3 * math.sin(math.radians(-100)))
    out = avoid_collisions(wanted, s, BAY)
    assert out.mode == "deflected"
    assert math.hypot(*limit_for_braking(out.velocity_body, s, BAY)) == pytest.approx(0.3)
