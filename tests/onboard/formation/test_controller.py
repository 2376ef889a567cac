"""The controller: one step's mode arbitration and its state (the loose-start clock,
coverage, the integral, the gridlock timer, the obstacle memory, backing), fed pairs
or neighbour records."""
import math

import numpy as np
import pytest

from onboard.formation.controller import FormationController, join_velocity
from onboard.formation.frames import body_to_compass
from onboard.formation.law import cruise_velocity, formation_velocity, shape_orientation
from onboard.formation.params import AgentGains, ControlParams, agent_gains, params_for_shape
from onboard.perception.record import NeighbourRecord

from .views import around, body_view, formed_views, rotate, seen, to_world

PARAMS = ControlParams()


@pytest.mark.parametrize("seed", range(5))
def test_law_is_rotation_equivariant_in_the_body_frame(design_for, seed):
    """Rotating a boat's frame rotates its measurements and, since complex products
    commute, its output by the same angle: no common heading is needed. This holds
    for the whole law: barycentric, distance, saturation, avoidance, braking."""
    design = design_for("x-5")
    rng = np.random.default_rng(seed)
    controller = FormationController(agent_gains(design, 3), PARAMS)
    twin = FormationController(agent_gains(design, 3), PARAMS)
    obs = {j: tuple(rng.normal(0, 3, 2)) for j in (1, 2, 4, 5)}
    obs[99] = tuple(rng.normal(0, 1.5, 2))                    # a stranger close by
    phi = rng.uniform(-math.pi, math.pi)
    a = controller.step(obs, 0.0)
    b = twin.step({j: rotate(v, phi) for j, v in obs.items()}, 0.0)
    assert a.mode == b.mode
    assert np.allclose(rotate(a.velocity_body, phi), b.velocity_body, atol=1e-9)


def test_missing_and_broken_measurements_are_absent_terms(design_for):
    design = design_for("grid-3x3")
    controller = FormationController(agent_gains(design, 5), PARAMS)
    assert controller.step({}, 0.0).mode == "no_neighbours"
    assert controller.step({}, 0.0).speed_mps == 0.0
    obs = {1: (3.0, -3.0), 2: (float("nan"), 1.0), 3: None, 4: ("a", 2), 6: (0.1,), 42: (5.0, 5.0)}
    command = controller.step(obs, 0.1)
    assert math.isfinite(command.heading_rel_rad) and command.speed_mps >= 0
    _, used = formation_velocity(agent_gains(design, 5), seen(obs, 5), PARAMS)
    assert used == 1                                        # only boat 1 was usable
    # a neighbour dropping out changes the command but never raises
    full = {j: (float(k), float(-k)) for k, j in enumerate((1, 2, 3, 4, 6, 7, 8, 9), start=2)}
    for drop in full:
        partial = {k: v for k, v in full.items() if k != drop}
        assert controller.step(partial, 0.2).speed_mps >= 0
    # its own id among the measurements is not a neighbour
    fresh = FormationController(agent_gains(design, 5), PARAMS)
    assert fresh.step({5: (3.0, 0.0)}, 0.0).mode == "no_neighbours"


def _record(j, xy, cov):
    return NeighbourRecord(neighbour_id=j, capture_ms=0, x_fwd_m=xy[0], y_stbd_m=xy[1], cov_m2=cov, tag_id=j)


@pytest.mark.parametrize("cov", [(0.01, 0.0, 0.01), None, (float("nan"), 0.0, 0.01),
                                 (0.01, float("inf"), 0.01), (0.01, 0.0, -float("inf"))])
def test_records_steer_as_their_pairs_whatever_their_covariance(design_for, cov):
    """A neighbour record and its (x, y) pair give the same commands; a NaN or
    infinite covariance is an unknown one, not a lost neighbour."""
    design = design_for("raft-2x3")
    views = formed_views(design, 0.4, 0j, [0.0] * 6)[2]
    obs = {j: (x + 0.3, y - 0.2) for j, (x, y) in views.items()}
    obs[99] = (1.0, 1.6)                                      # a stranger close by
    pairs = FormationController(agent_gains(design, 2), PARAMS)
    records = FormationController(agent_gains(design, 2), PARAMS)
    for k in range(20):
        a = pairs.step(obs, 0.1 * k, 0.3, 0.1)
        b = records.step({j: _record(j, xy, cov) for j, xy in obs.items()}, 0.1 * k, 0.3, 0.1)
        assert a == b
    assert a.mode != "no_neighbours"
    # a record without a finite position is left out like a broken pair
    broken = {**{j: _record(j, xy, cov) for j, xy in obs.items()}, 4: _record(4, (float("nan"), 1.0), cov)}
    without = {j: xy for j, xy in obs.items() if j != 4}
    assert records.step(broken, 2.0, 0.3, 0.1) == pairs.step(without, 2.0, 0.3, 0.1)


def test_gridlock_escape_comes_after_the_staggered_wait(design_for):
    obs = {7: (1.5, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}  # close ahead and on both beams
    gains = AgentGains(3, {7: 0.5 + 0j}, {7: 0.5})        # attracted straight at boat 7
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    wait = controller.escape_wait_s()
    assert wait == pytest.approx(PARAMS.gridlock_wait_s + 3 * PARAMS.gridlock_stagger_s)
    modes = [controller.step(obs, 0.1 * k).mode for k in range(int((wait + 1.0) / 0.1))]
    first_escape = modes.index("escape")
    assert set(modes[:first_escape]) == {"blocked"}
    assert first_escape * 0.1 == pytest.approx(wait, abs=0.11)


def test_loose_start_schedule(design_for):
    design = design_for("grid-5x5")
    controller = FormationController(agent_gains(design, 13), params_for_shape(design.shape))
    assert controller.scale(0.0) == 1.5                     # not started yet: loose
    controller.step({}, 10.0)                               # starts the clock
    hold, ramp = design.shape.loose_start["hold_s"], design.shape.loose_start["ramp_s"]
    assert controller.scale(10.0) == 1.5 and controller.scale(10.0 + hold - 1.0) == 1.5
    assert controller.scale(10.0 + hold + ramp / 2) == pytest.approx(1.25)
    assert controller.scale(10.0 + hold + ramp) == 1.0 and controller.scale(1e6) == 1.0


def test_join_when_no_neighbour_is_in_view(design_for):
    controller = FormationController(agent_gains(design_for("x-5"), 1), PARAMS)
    command = controller.step({77: (0.0, 20.0), 78: (-30.0, 0.0)}, 0.0)   # strangers only
    assert command.mode == "join"
    assert command.heading_rel_rad == pytest.approx(math.pi / 2)          # nearest: starboard
    assert join_velocity(around({}, PARAMS), PARAMS) is None


def test_joining_waits_beside_a_stranger_instead_of_pressing_into_it():
    speeds = [math.hypot(*join_velocity(around({77: (d, 0.0)}, PARAMS), PARAMS))
              for d in (20.0, 5.0, 4.0, 3.0, 1.5)]
    assert speeds[0] == speeds[1] == pytest.approx(PARAMS.join_speed_mps)      # full beyond 5 m
    assert speeds[2] == pytest.approx(PARAMS.join_speed_mps / 2)               # ramps in the last 2 m
    assert speeds[3] == speeds[4] == 0.0                                        # waits at 3 m and inside
    assert join_velocity(around({77: (1.5, 0.0)}, PARAMS), PARAMS) == (0.0, 0.0)   # still "join", not None
    step = ControlParams(join_ramp_m=0.0)
    assert join_velocity(around({77: (3.5, 0.0)}, step), step) == pytest.approx((step.join_speed_mps, 0.0))
    assert join_velocity(around({77: (2.5, 0.0)}, step), step) == (0.0, 0.0)


def test_a_boat_that_blinks_out_still_blocks(design_for):
    gains = AgentGains(3, {7: 0.5 + 0j}, {7: 0.5})            # attracted at boat 7
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    close = {7: (2.0, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}
    assert controller.step(close, 0.0).mode == "blocked"
    assert controller.step({7: (2.0, 0.0)}, 0.1).mode == "blocked"       # 8, 9 blinked
    assert controller.step({7: (2.0, 0.0)}, 0.1 + PARAMS.obstacle_hold_s + 0.05).mode \
        == "deflected"


def test_a_close_boat_lost_from_view_still_blocks_where_dead_reckoning_puts_it(design_for):
    """Near memory: boats within detect_radius_m that vanish (too close for the
    cameras, or across two cameras' edges) still count for near_hold_s, with a
    heading to carry them in; beyond it they are gone."""
    gains = AgentGains(3, {7: 0.5 + 0j}, {7: 0.5})
    params = ControlParams(distance_gain_mps=0.0)
    controller = FormationController(gains, params)
    close = {7: (2.0, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}
    assert controller.step(close, 0.0, heading_rad=0.4, speed_mps=0.0).mode == "blocked"
    later = 0.1 + params.obstacle_hold_s + 0.05
    assert controller.step({7: (2.0, 0.0)}, later, heading_rad=0.4, speed_mps=0.0).mode == "blocked"
    # the boat has turned by 90 deg to starboard: 8, on its beam, is now dead astern
    # in its body frame, 9 dead ahead, where it would drive
    turned = controller.step({7: (0.0, -2.0)}, later + 0.1, heading_rad=0.4 + math.pi / 2, speed_mps=0.0)
    assert turned.mode == "blocked"
    gone = params.near_hold_s + 0.2
    assert controller.step({7: (2.0, 0.0)}, gone, heading_rad=0.4, speed_mps=0.0).mode == "deflected"


def test_a_boat_holding_still_moves_off_from_an_intruder():
    """Below the deadband with a boat inside the keep-out alongside: separating, away
    from it, instead of drifting into it."""
    gains = AgentGains(3, {8: 0j, 9: 0j}, {8: 3.0, 9: 3.0})
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    command = controller.step({8: (0.0, 1.1), 9: (0.0, 5.0)}, 0.0)
    assert command.mode == "separating" and command.velocity_body[1] < 0     # away to port
    assert controller.step({8: (0.0, 2.0), 9: (0.0, 5.0)}, 0.1).mode == "hold"


def test_a_few_boats_that_see_only_each_other_neither_cruise_nor_push_off(design_for):
    """Cut off from the rest of a grid, a corner patch that fits the shape well must
    not cruise (or push with its integral) away from the others."""
    design = design_for("grid-5x5")
    views = formed_views(design, 0.0, 0j, [0.0] * 25)
    boat = 1                                     # a corner: 5 neighbours in its row
    gains = agent_gains(design, boat)
    full_view = views[boat]
    assert cruise_velocity(gains, seen(full_view), PARAMS) != (0.0, 0.0)   # a good fit: cruise
    patch = {j: full_view[j] for j in (2, 6)}                        # 2 of 5: below half
    assert shape_orientation(gains, seen(patch))[1] < 1e-9           # fits perfectly
    c = FormationController(gains, PARAMS)
    c.integral.value_m = 0.1 / PARAMS.integral_gain_per_s            # a push of 0.1 m/s north
    for k in range(30):
        command = c.step(patch, 0.1 * k, 0.0)
    assert command.mode in ("formation", "hold")
    assert math.hypot(*command.velocity_body) < 0.01                 # no cruise, no push
    assert abs(c.integral.value_m) == pytest.approx(0.1 / PARAMS.integral_gain_per_s)   # nor growth
    # the whole row back in view (within the window): cruise and push are back in full
    for k in range(30, 40):
        command = c.step(full_view, 0.1 * k, 0.0)
    assert math.hypot(*command.velocity_body) > PARAMS.cruise_speed_mps
    assert c.coverage_factor(3.9) == 1.0
    # half the row seen for longer than the window: nothing
    c.step(patch, 10.0, 0.0)
    assert c.coverage_factor(10.0) == 0.0


def test_cruising_boats_tilt_for_corrections_and_go_bow_first(design_for):
    design = design_for("raft-2x3")
    views = formed_views(design, 0.0, 0j, [0.0] * 6)           # all bows north, formed
    boat = 2
    off = dict(views[boat])
    # boat 2 sits 0.3 m east of its place: its neighbours appear 0.3 m to port
    off = {j: (x, y - 0.3) for j, (x, y) in off.items()}
    full = FormationController(agent_gains(design, boat), ControlParams(heading_correction_weight=1.0))
    tilt = FormationController(agent_gains(design, boat), PARAMS)
    a, b = full.step(off, 0.0, 0.0), tilt.step(off, 0.0, 0.0)
    assert a.mode == b.mode == "formation"
    assert a.velocity_body == pytest.approx(b.velocity_body)   # same demand...
    assert a.heading_rel_rad < b.heading_rel_rad < 0            # ... a gentler turn to port
    assert b.speed_mps == pytest.approx(b.velocity_body[0])     # surge takes it all along the bow
    # the cruise points astern (bows south): the boat turns round rather than back the voyage
    south = {j: (-x, -y) for j, (x, y) in views[boat].items()}
    c = FormationController(agent_gains(design, boat), PARAMS)
    command = c.step(south, 0.0, math.pi)
    assert not c.reversing and abs(command.heading_rel_rad) > 3.0
    still = FormationController(agent_gains(design, boat), ControlParams(cruise_speed_mps=0.0))
    nudged = {j: (x - 0.2, y) for j, (x, y) in south.items()}  # wants to go 0.2 m astern, slowly
    still.step(nudged, 0.0, math.pi)
    assert still.reversing


@pytest.mark.parametrize("seed", range(4))
def test_integral_push_lives_in_the_compass_frame(design_for, seed):
    """Two boats that see the same thing but whose compasses differ by phi make the
    same commands; their pushes differ by exactly phi."""
    design = design_for("x-5")
    rng = np.random.default_rng(seed)
    params = ControlParams(cruise_speed_mps=0.0)
    views = formed_views(design, 0.3, 0j, [0.0] * 5)[3]
    obs = {j: (x + 0.15, y - 0.1) for j, (x, y) in views.items()}   # a steady offset
    heading, phi = rng.uniform(-3, 3), rng.uniform(-3, 3)
    a = FormationController(agent_gains(design, 3), params)
    b = FormationController(agent_gains(design, 3), params)
    for k in range(50):
        ca, cb = a.step(obs, 0.1 * k, heading), b.step(obs, 0.1 * k, heading + phi)
        assert ca.velocity_body == pytest.approx(cb.velocity_body, abs=1e-12)
        assert ca.mode == cb.mode
    assert abs(a.integral_push_compass) > 0.0
    assert b.integral_push_compass == pytest.approx(a.integral_push_compass * np.exp(1j * phi))
    # ... against the plane's counter-clockwise sense: the compass turns clockwise
    assert body_to_compass((1.0, 0.0), 0.5) == pytest.approx(complex(math.cos(0.5), math.sin(0.5)))


def test_integral_action_removes_the_error_a_steady_drift_leaves(design_for):
    """The centre of the X, holonomic, pushed by a steady 5 cm/s drift, neighbours at
    their places: proportional alone it settles off its place by drift / stiffness;
    with the integral it comes back. Without a heading there is no integral."""
    design = design_for("x-5")
    shape = design.shape
    centre = shape.index_of(3)

    def settle(params, heading):
        controller = FormationController(agent_gains(design, 3), params)
        p = complex(shape.positions_m[centre])
        for k in range(3000):
            world = shape.positions_m.copy()
            world[centre] = p
            obs = body_view(shape, 3, world, 0.0)
            v = controller.step(obs, 0.1 * k, heading).velocity_body
            p += 0.1 * (to_world(v, 0.0) + 0.05)          # drift 5 cm/s east
        return abs(p - shape.positions_m[centre]), controller

    base = dict(cruise_speed_mps=0.0, deadband_mps=0.0)
    proportional, _ = settle(ControlParams(integral_gain_per_s=0.0, **base), 0.0)
    integral, controller = settle(ControlParams(**base), 0.0)
    no_heading, idle = settle(ControlParams(**base), None)
    assert proportional > 0.02 and integral < 0.1 * proportional
    assert no_heading == pytest.approx(proportional, rel=1e-6) and idle.integral_push_compass == 0
    assert abs(controller.integral_push_compass) == pytest.approx(0.05, rel=0.05)   # it learnt the drift
    capped, c = settle(ControlParams(integral_limit_mps=0.02, **base), 0.0)
    assert abs(c.integral_push_compass) == pytest.approx(0.02)


def test_whole_law_stays_rotation_equivariant_while_cruising(design_for):
    """Formed (cruise on), with a stranger close by and a compass heading: turning the
    boat's frame by phi turns every output by phi."""
    design = design_for("raft-2x3")
    views = formed_views(design, -0.4, 3 + 1j, [0.0] * 6)
    for phi in (0.3, -2.0, 3.0):
        obs = {j: (x + 0.1, y) for j, (x, y) in views[5].items()}
        obs[99] = (0.2, 1.5)
        a = FormationController(agent_gains(design, 5), PARAMS)
        b = FormationController(agent_gains(design, 5), PARAMS)
        for k in range(5):
            ca = a.step(obs, 0.1 * k, 1.0)
            cb = b.step({j: rotate(v, -phi) for j, v in obs.items()}, 0.1 * k, 1.0 + phi)
            assert ca.mode == cb.mode
            assert rotate(cb.velocity_body, phi) == pytest.approx(ca.velocity_body, abs=1e-9)


def test_a_boat_without_reverse_thrust_never_backs_or_counts_on_braking(design_for):
    """A speed map with no reverse (throttle_min 0) turns a negative speed into zero
    throttle: the mission then neither backs nor lets its surge model believe in
    braking it cannot do."""
    from onboard.control.own_state import AttitudeState
    from onboard.mission.formation_guidance import FormationGuidance
    design = design_for("raft-2x3")
    surge = dict(surge_drag_linear_per_s=0.18, surge_drag_quadratic_per_m=0.29)
    behind = {2: (-3.0, 0.0), 4: (-3.0, -3.0)}        # its neighbours are astern: back, if it can
    speeds = {}
    for reverse in (True, False):
        mission = FormationGuidance(design, 1, surge, reverse_thrust=reverse)
        attitude = AttitudeState(heading_rad=0.0, yaw_rate_radps=0.0, time_s=0.0)
        speeds[reverse] = [mission.step(attitude, behind, 0.1 * k).speed_cmd_mps for k in range(30)]
        assert (mission.params.reverse_speed_mps > 0) is reverse
    assert min(speeds[True]) < 0.0
    assert min(speeds[False]) >= 0.0


def test_a_wedged_boat_moves_away_from_a_boat_inside_its_keep_out(design_for):
    """A boat 1.2 m astern (inside the 1.4 m keep-out), another 1.9 m ahead (its cone
    covers the bow): the boat does not sit still for the wind to close the gap; it
    creeps ahead within the braking envelope. With the boat ahead inside the
    keep-out too, the envelope stops it."""
    from onboard.formation.avoidance import braking_speed_limit
    gains = agent_gains(design_for("grid-5x5"), 13)
    c = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    wedged = {101: (-1.2, 0.0), 102: (1.9, 0.05)}
    command = c.step(wedged, 0.0, 0.0, 0.0)
    assert command.speed_mps > 0.0
    assert command.speed_mps <= braking_speed_limit(0.0, around(wedged, c.params), c.params) + 1e-12
    assert abs(command.heading_rel_rad) < 0.1
    squeezed = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    assert squeezed.step({101: (-1.2, 0.0), 102: (1.35, 0.0)}, 0.0, 0.0, 0.0).speed_mps == 0.0


def test_a_tangled_boat_neither_winds_up_nor_applies_its_integral(design_for):
    """Two corners of the X in each other's places, every boat seeing its whole row:
    the law is near a standstill there, so an integral would wind up to its limit and
    hold the tangle. The push needs a good fit of the shape, like the cruise."""
    design = design_for("x-5")
    views = formed_views(design, 0.0, 0j, [0.0] * 5)
    boat = 3
    tangled = dict(views[boat])
    tangled[4], tangled[5] = tangled[5], tangled[4]          # the two corners swapped
    gains = agent_gains(design, boat)
    assert shape_orientation(gains, seen(tangled))[1] > PARAMS.cruise_fit_zero_m
    c = FormationController(gains, PARAMS)
    plain = FormationController(gains, ControlParams(integral_gain_per_s=0.0))
    c.integral.value_m = 0.15 / PARAMS.integral_gain_per_s
    for k in range(50):
        command, reference = c.step(tangled, 0.1 * k, 0.3), plain.step(tangled, 0.1 * k, 0.3)
        assert command.velocity_body == pytest.approx(reference.velocity_body, abs=1e-12)
    assert abs(c.integral.value_m) == pytest.approx(0.15 / PARAMS.integral_gain_per_s)   # no growth
    # the shape fits: the push is back in full
    formed = FormationController(gains, PARAMS)
    formed.integral.value_m = c.integral.value_m
    pushed = formed.step(views[boat], 0.0, 0.3)
    assert math.hypot(*pushed.velocity_body) > 0.1
