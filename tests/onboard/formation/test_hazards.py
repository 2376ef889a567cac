"""Keeping off obstacles: the approach limit, skirting with a committed side, the
push out of the clearance, and the controller with and without obstacles."""
import math
from types import SimpleNamespace

import pytest

from onboard.formation.controller import FormationController
from onboard.formation.hazards import (HazardSkirt, approach_limit_mps, clean_hazards, hazard_push,
                                       with_hazard_cones)
from onboard.formation.params import ControlParams, agent_gains
from onboard.perception.hazard import HazardRecord

from .views import around

P = ControlParams()


def hazard(x, y, inside=False, obstacle_id=1):
    return clean_hazards([HazardRecord(obstacle_id, 0, x, y, inside)])


def test_approach_limit_brakes_to_the_clearance_and_pushes_out_inside_it():
    c = P.hazard_clearance_m
    assert approach_limit_mps(c + 4.0, False, P, 0.0) == pytest.approx(math.sqrt(P.brake_decel_mps2 * 4.0))
    assert approach_limit_mps(c + 4.0, False, P, 0.5) == pytest.approx(1.0 - 0.125)
    assert approach_limit_mps(c, False, P, 0.0) == 0.0
    assert approach_limit_mps(c - 0.1, False, P, 0.0) == pytest.approx(-0.1 * P.hazard_gain_per_s)
    assert approach_limit_mps(0.2, False, P, 0.0) == -P.escape_speed_mps
    assert approach_limit_mps(0.2, True, P, 0.0) == -P.escape_speed_mps


def test_far_obstacles_and_velocities_away_are_left_alone():
    skirt = HazardSkirt(P)
    assert skirt.limit((1.0, 0.3), hazard(P.hazard_influence_m + 0.1, 0.0), 0.0) == ((1.0, 0.3), False)
    assert skirt.limit((-1.0, 0.3), hazard(4.0, 0.0), 0.0) == ((-1.0, 0.3), False)
    assert hazard_push(hazard(10.0, 0.0), P) == (0.0, 0.0)


def test_a_glancing_velocity_keeps_its_tangential_part():
    # obstacle 4 m ahead (1 m of room beyond the clearance): at most 0.5 m/s towards it
    (vx, vy), skirting = HazardSkirt(P).limit((1.0, 1.5), hazard(P.hazard_clearance_m + 1.0, 0.0), 0.0)
    assert not skirting and vx == pytest.approx(0.5) and vy == 1.5


def test_an_obstacle_across_the_way_is_skirted_on_the_side_first_chosen():
    skirt = HazardSkirt(P)
    ahead = hazard(P.hazard_clearance_m + 0.5, 0.0)
    (vx, vy), skirting = skirt.limit((1.0, 0.05), ahead, 0.0)
    assert skirting and vy > 0.9 and math.hypot(vx, vy) == pytest.approx(math.hypot(1.0, 0.05))
    # the law swings a little to port: the boat keeps to starboard, it does not turn back
    (vx, vy), skirting = skirt.limit((1.0, -0.05), ahead, 1.0)
    assert skirting and vy > 0.9
    # ... until it has not been in its way for hazard_commit_s
    skirt.limit((-1.0, 0.0), ahead, 2.0)
    (vx, vy), _ = skirt.limit((1.0, -0.05), ahead, 2.0 + P.hazard_commit_s + 0.1)
    assert vy < -0.9
    # ties go to starboard, and each obstacle has its own side
    (_, vy), _ = HazardSkirt(P).limit((1.0, 0.0), ahead, 0.0)
    assert vy > 0


def test_inside_the_clearance_the_boat_backs_off_even_holding_still():
    near = hazard(0.0, 1.0)                                 # 1 m to starboard
    push = hazard_push(near, P)
    assert push == pytest.approx((0.0, -P.escape_speed_mps))
    (vx, vy), _ = HazardSkirt(P).limit((1.0, 0.0), near, 0.0)
    assert vy == pytest.approx(-P.escape_speed_mps) and vx > 0.9
    on_it = hazard(0.0, 1.0, inside=True)                  # aground: the way off is to starboard
    assert hazard_push(on_it, P) == pytest.approx((0.0, P.escape_speed_mps))


def test_cones_cover_the_half_plane_of_an_obstacle_inside_the_clearance():
    plain = around({}, P)
    assert with_hazard_cones(plain, hazard(5.0, 0.0), P) is plain
    (cone,) = with_hazard_cones(plain, hazard(0.0, -1.0), P).cones
    assert cone.bearing_rad == pytest.approx(-math.pi / 2) and cone.half_angle_rad == pytest.approx(math.pi / 2)


def test_hazards_with_a_bad_position_are_left_out():
    bad = SimpleNamespace(obstacle_id=1, x_fwd_m=float("nan"), y_stbd_m=0.0, inside=False)
    assert clean_hazards([bad]) == ()


def _kinematic_boat_towards(controller_step, start, hazard_fn, steps=600, dt=0.1):
    """A holonomic point that moves along what the controller asks, north-up body frame."""
    x, y = start
    path = []
    for k in range(steps):
        vx, vy = controller_step(x, y, hazard_fn(x, y), k * dt)
        x, y = x + vx * dt, y + vy * dt
        path.append((x, y))
    return path


def test_a_point_pushed_through_a_wall_goes_round_it_without_entering_the_clearance():
    """A point wants to go 20 m ahead through a wall 10 m long (x = 5, y in [-2, 8])."""
    skirt = HazardSkirt(P)

    def nearest(x, y):
        yy = min(max(y, -2.0), 8.0)
        return hazard(5.0 - x, yy - y) if x <= 5.0 else hazard(5.0 - x, yy - y)

    def step(x, y, hz, t):
        gx, gy = 20.0 - x, 0.0 - y
        d = math.hypot(gx, gy)
        v = (0.0, 0.0) if d < 0.1 else (min(1.0, d) * gx / d, min(1.0, d) * gy / d)
        v, _ = skirt.limit(v, hz, t)
        return v

    path = _kinematic_boat_towards(step, (0.0, 0.0), nearest, steps=900)
    gaps = [math.hypot(x - 5.0, y - min(max(y, -2.0), 8.0)) for x, y in path]
    assert min(gaps) > P.hazard_clearance_m - 0.2
    assert math.hypot(path[-1][0] - 20.0, path[-1][1]) < 0.5        # and it got there, round the short end


def test_the_controller_is_unchanged_without_obstacles_and_backs_off_one(design_for):
    gains = agent_gains(design_for("raft-2x3"), 1)
    seen = {j: (3.0 * k, 4.0) for k, j in enumerate(gains.gains, start=1)}
    a, b = FormationController(gains, P), FormationController(gains, P)
    for t in range(5):
        assert a.step(seen, t * 0.1, 0.3, 0.0) == b.step(seen, t * 0.1, 0.3, 0.0, ())
    # an obstacle just inside the clearance, on the side the law pulls towards
    law = a.step(seen, 0.6, 0.3, 0.0).velocity_body
    direction = math.atan2(law[1], law[0])
    c = FormationController(gains, P)
    for t in range(7):
        c.step(seen, t * 0.1, 0.3, 0.0)
    d = P.hazard_clearance_m - 0.5
    cmd = c.step(seen, 0.7, 0.3, 0.0, [HazardRecord(1, 0, d * math.cos(direction), d * math.sin(direction))])
    vx, vy = cmd.velocity_body
    towards = vx * math.cos(direction) + vy * math.sin(direction)
    assert towards < 0.0                                    # it backs off instead
