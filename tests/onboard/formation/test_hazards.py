"""Keeping off obstacles: the approach limit, skirting with a committed side, the
push out of the clearance, and the controller with and without obstacles."""
import math
from types import SimpleNamespace

import numpy as np
import pytest

from hil_sim.obstacles import Sandbar, silhouette_ends
from onboard.formation.controller import FormationController
from onboard.formation.hazards import (HazardSkirt, approach_limit_mps, behind, clean_hazards, hazard_push,
                                       way_round, with_hazard_cones)
from onboard.formation.metrics import formation_error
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


# The sandbar scenario's bar, 28 m long and 3 m wide (north 3-6 m, east -14..14 m),
# seen by boats that all face north (body x = north, y = east), as the sensor
# reports it without noise.
BAR = Sandbar(1, ((3.0, -14.0), (6.0, -14.0), (6.0, 14.0), (3.0, 14.0)))


def bar_seen_from(n, e, range_m=30.0):
    near = BAR.nearest(n, e)
    ends = silhouette_ends(BAR, n, e, range_m)
    ends = None if ends is None else tuple((en - n, ee - e) for en, ee in ends)
    return HazardRecord(1, 0, near.north_m - n, near.east_m - e, near.inside, ends)


def test_a_boat_beyond_the_obstacle_is_behind_its_extent_and_one_beside_it_is_not():
    (h,) = clean_hazards([bar_seen_from(9.0, 0.0)])
    assert behind(h, (-9.0, 1.0))           # south of the bar, within its span
    assert not behind(h, (-1.0, 2.0))       # on this side
    assert not behind(h, (-4.0, 24.0))      # beside the bar's east end
    (no_extent,) = hazard(-3.0, 0.0)
    assert not behind(no_extent, (-9.0, 1.0))


def test_the_side_with_fewer_boats_goes_round_the_end_nearer_the_others_and_the_rest_wait():
    # boat 2 north of the bar, boats 1 and 4 south of it, east of the middle
    (north,) = clean_hazards([bar_seen_from(9.0, 0.0)])
    seen_from_north = {1: (-9.0, 6.0), 4: (-9.5, 9.0)}
    side = way_round(north, seen_from_north, own_id=2)
    assert side == -1.0                      # facing the bar (south), the east end is to port
    (south,) = clean_hazards([bar_seen_from(0.0, 3.0)])
    assert way_round(south, {2: (9.0, -3.0), 4: (-0.5, 3.0)}, own_id=1) == 0.0
    # nobody beyond: no rule
    assert way_round(north, {5: (1.0, 3.0)}, own_id=2) is None
    # a tie: the side without the lowest id goes round
    assert way_round(north, {1: (-9.0, 3.0), 3: (0.0, 3.0), 4: (-9.0, 6.0)}, own_id=2) != 0.0
    assert way_round(south, {2: (9.0, -3.0), 3: (9.0, 0.0), 4: (-0.5, 3.0)}, own_id=1) == 0.0


def test_the_going_side_skirts_to_the_chosen_end_even_at_a_glance_and_the_waiting_side_as_before():
    (north,) = clean_hazards([bar_seen_from(6.0 + P.hazard_clearance_m, 0.0)])
    into, glancing = (-1.0, 0.05), (-0.6, -0.8)
    # the waiting side (boats 2 and 3 north, 1 south) does what it did without the rule
    waiting = {1: (-9.0, 0.0), 3: (0.0, 3.0)}
    for k, v in enumerate((into, glancing)):
        assert HazardSkirt(P).limit(v, (north,), k, waiting, own_id=2) == HazardSkirt(P).limit(v, (north,), k)
    # boat 2 alone north of three, east of the middle: it goes round the east end
    # (its port, facing the bar), against the law's starboard pull ...
    others = {1: (-9.0, 8.0), 4: (-9.0, 11.0), 5: (-9.0, 5.0)}
    skirt = HazardSkirt(P)
    (vx, vy), skirting = skirt.limit(into, (north,), 0.0, others, own_id=2)
    assert skirting and vy > 0.95
    # ... and keeps going when the law, pulled back past the foot of its target, glances
    # at the bar: without the rule the cut would take it back west
    (vx, vy), skirting = skirt.limit(glancing, (north,), 1.0, others, own_id=2)
    assert skirting and vy > 0.95
    (_, vy_plain), plain_skirting = HazardSkirt(P).limit(glancing, (north,), 1.0)
    assert not plain_skirting and vy_plain < 0.0
    # with the others near the middle, every boat on that side takes the starboard end
    middle = {1: (-9.0, 1.0), 4: (-9.0, 2.0), 5: (-9.0, -1.0)}
    assert way_round(north, middle, own_id=2) == 1.0


def test_bad_ends_count_as_an_unknown_extent():
    bad = SimpleNamespace(obstacle_id=1, x_fwd_m=-3.0, y_stbd_m=0.0, inside=False,
                          ends=((1.0, float("inf")), (2.0, 3.0)))
    assert clean_hazards([bad])[0].ends is None
    odd = SimpleNamespace(obstacle_id=1, x_fwd_m=-3.0, y_stbd_m=0.0, inside=False, ends="west")
    assert clean_hazards([odd])[0].ends is None


def test_a_raft_gathered_across_a_bar_ends_on_one_side_of_it(design_for):
    """Holonomic points, three north and three south of the bar, held at the
    clearance by it: the formation's place lies across the bar. They agree on a side
    and the raft forms beside the bar, every hull clear of it."""
    design = design_for("raft-2x3")
    params = ControlParams()
    start = {2: (9.0, -2.8), 3: (9.1, -0.7), 6: (8.8, 1.9), 1: (-0.5, -2.4), 4: (-2.1, 0.6), 5: (-0.9, 3.8)}
    pos = {i: list(p) for i, p in start.items()}
    boats = {i: FormationController(agent_gains(design, i), params) for i in pos}
    gap = math.inf
    for k in range(int(300.0 / 0.1)):
        t = k * 0.1
        moves = {}
        for i, ctl in boats.items():
            seen = {j: (q[0] - pos[i][0], q[1] - pos[i][1]) for j, q in pos.items() if j != i}
            command = ctl.step(seen, t, 0.0, 0.0, [bar_seen_from(*pos[i])])
            moves[i] = command.velocity_body
        for i, (vn, ve) in moves.items():
            pos[i][0] += vn * 0.1
            pos[i][1] += ve * 0.1
            gap = min(gap, BAR.nearest(*pos[i]).signed_distance_m)
    sides = {i: "north" if p[0] > 6.0 else "south" if p[0] < 3.0 else "beside" for i, p in pos.items()}
    assert len(set(sides.values())) == 1, sides
    ne = np.array([pos[i] for i in sorted(pos)])
    assert formation_error(ne, design.shape).e_f_m < 0.1
    assert gap > 1.0
