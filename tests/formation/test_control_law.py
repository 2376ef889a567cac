import math

import numpy as np
import pytest

from onboard.formation.control_law import (
    AgentGains, ControlParams, FormationController, agent_gains, avoid_collisions,
    body_to_compass, boat_command, braking_speed_limit, collision_cones, cruise_velocity,
    formation_velocity, join_velocity, params_for_shape, rebalanced_row, separation_velocity,
    shape_orientation, wants_reverse)
from onboard.formation.shapes import load_shape

PARAMS = ControlParams()


def rotate(xy, angle):
    c, s = math.cos(angle), math.sin(angle)
    return (xy[0] * c - xy[1] * s, xy[0] * s + xy[1] * c)


def body_view(shape, boat_id, world_plane, heading_rad):
    """What boat_id measures (x fwd, y stbd) when the swarm sits at world_plane
    (complex, east + i north) and its bow points heading_rad (from north, clockwise)."""
    i = shape.index_of(boat_id)
    out = {}
    for j, other in enumerate(shape.ids):
        if j == i:
            continue
        d = world_plane[j] - world_plane[i]
        north, east = d.imag, d.real
        out[other] = (north * math.cos(heading_rad) + east * math.sin(heading_rad),
                      -north * math.sin(heading_rad) + east * math.cos(heading_rad))
    return out


def test_complex_gain_is_the_scaled_rotation_block(design_for):
    """u_i = sum A_ij (q_j - q_i) with the 2x2 block [[Re, -Im], [Im, Re]] in the
    counter-clockwise plane, i.e. [[Re, Im], [-Im, Re]] on (x fwd, y stbd)."""
    design = design_for("raft-2x3")
    gains = agent_gains(design, 2)
    rng = np.random.default_rng(3)
    obs = {j: tuple(rng.normal(0, 4, 2)) for j in gains.gains}
    params = ControlParams(distance_gain_mps=0.0, max_speed_mps=1e9)
    u, used = formation_velocity(gains, obs, params)
    expected = np.zeros(2)
    for j, a in gains.gains.items():
        block = np.array([[a.real, a.imag], [-a.imag, a.real]])
        expected += params.gain_per_s * block @ np.array(obs[j])
    assert used == len(gains.gains)
    assert np.allclose(u, expected, atol=1e-12)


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


def test_desired_shape_is_an_equilibrium_at_any_rotation(design_for):
    design = design_for("raft-2x3")
    shape = design.shape
    world = shape.positions_m * np.exp(1.1j) + (40 - 7j)
    for boat in shape.ids:
        for heading in (0.0, 2.0, -2.9):
            u, used = formation_velocity(agent_gains(design, boat),
                                         body_view(shape, boat, world, heading), PARAMS)
            assert used == len(shape.neighbours(boat))
            assert math.hypot(*u) < 1e-9


def test_scaled_shape_is_a_barycentric_equilibrium_that_the_distance_term_corrects(design_for):
    design = design_for("x-5")
    shape = design.shape
    world = 1.5 * shape.positions_m
    centre = shape.index_of(3)
    no_distance = ControlParams(distance_gain_mps=0.0)
    for boat in shape.ids:
        obs = body_view(shape, boat, world, 0.3)
        u, _ = formation_velocity(agent_gains(design, boat), obs, no_distance)
        assert math.hypot(*u) < 1e-9                      # A (a z) = 0 for any a
        u, _ = formation_velocity(agent_gains(design, boat), obs, PARAMS)
        if boat != shape.ids[centre]:
            # too big: a corner is pulled towards the centre boat
            towards = obs[3]
            assert u[0] * towards[0] + u[1] * towards[1] > 0


def test_saturation():
    gains = AgentGains(1, {2: -1.0 + 0j, 3: -1.0 + 0j}, {2: 3.0, 3: 3.0})
    u, _ = formation_velocity(gains, {2: (300.0, 0.0), 3: (0.0, 300.0)}, PARAMS)
    assert math.hypot(*u) == pytest.approx(PARAMS.max_speed_mps)


def test_missing_and_broken_measurements_are_absent_terms(design_for):
    design = design_for("grid-3x3")
    controller = FormationController(agent_gains(design, 5), PARAMS)
    assert controller.step({}, 0.0).mode == "no_neighbours"
    assert controller.step({}, 0.0).speed_mps == 0.0
    obs = {1: (3.0, -3.0), 2: (float("nan"), 1.0), 3: None, 4: ("a", 2), 6: (0.1,), 42: (5.0, 5.0)}
    command = controller.step(obs, 0.1)
    assert math.isfinite(command.heading_rel_rad) and command.speed_mps >= 0
    _, used = formation_velocity(agent_gains(design, 5), obs, PARAMS)
    assert used == 1                                        # only boat 1 was usable
    # a neighbour dropping out changes the command but never raises
    full = {j: (float(k), float(-k)) for k, j in enumerate((1, 2, 3, 4, 6, 7, 8, 9), start=2)}
    for drop in full:
        partial = {k: v for k, v in full.items() if k != drop}
        assert controller.step(partial, 0.2).speed_mps >= 0


def test_speed_is_the_bow_component_and_never_astern_when_backing_is_off():
    obs = {}
    ahead = boat_command((1.0, 0.0), obs, PARAMS, "formation")
    assert ahead.heading_rel_rad == 0.0 and ahead.speed_mps == pytest.approx(1.0)
    stbd = boat_command((0.5, 0.5 * math.sqrt(3)), obs, PARAMS, "formation")
    assert stbd.heading_rel_rad == pytest.approx(math.radians(60))      # to starboard: +
    assert stbd.speed_mps == pytest.approx(0.5)
    no_backing = ControlParams(reverse_speed_mps=0.0)
    astern = boat_command((-1.0, 0.1), obs, no_backing, "formation")
    assert astern.speed_mps == 0.0 and abs(astern.heading_rel_rad) > 3.0


def test_backing_points_the_stern_at_the_velocity_slowly():
    obs = {}
    v = (-0.2, 0.05)                                    # behind, a little to starboard
    back = boat_command(v, obs, PARAMS, "formation", reversing=True)
    # the stern turns towards the velocity: the bow swings to port
    assert back.heading_rel_rad == pytest.approx(math.atan2(0.05, -0.2) - math.pi)
    assert back.speed_mps == pytest.approx(-0.2)       # the component along the bow, astern
    fast = boat_command((-1.0, 0.0), obs, PARAMS, "formation", reversing=True)
    assert fast.speed_mps == pytest.approx(-PARAMS.reverse_speed_mps)
    # turning round (not backing) with backing allowed: it already moves the right way
    turning = boat_command((-1.0, 0.1), obs, PARAMS, "formation")
    assert abs(turning.heading_rel_rad) > 3.0 and turning.speed_mps == pytest.approx(-PARAMS.reverse_speed_mps)
    # a boat close astern: the stern must not drive into it
    assert boat_command(v, {7: (-1.8, 0.0)}, PARAMS, "formation", reversing=True).speed_mps == 0.0
    # ... and the braking envelope holds astern too
    quick = ControlParams(reverse_speed_mps=1.0)
    assert boat_command((-1.0, 0.0), {7: (-2.4, 0.0)}, quick, "formation", reversing=True).speed_mps \
        == pytest.approx(-math.sqrt(0.25 * 1.0))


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


def test_cone_deflects_keeping_speed_and_ties_go_to_starboard():
    obs = {7: (2.0, 0.0)}                                   # dead ahead, 2 m
    cones = collision_cones(obs, PARAMS)
    assert cones[0][1] == pytest.approx(math.asin(1.4 / 2.0))
    out = avoid_collisions((1.0, 0.0), obs, PARAMS)
    assert out.mode == "deflected"
    angle = math.atan2(out.velocity_body[1], out.velocity_body[0])
    assert angle > 0                                        # starboard
    assert angle > cones[0][1] and math.hypot(*out.velocity_body) == pytest.approx(1.0)
    # a boat beyond the detection radius does not matter
    assert avoid_collisions((1.0, 0.0), {7: (2.3, 0.0)}, PARAMS).mode == "clear"


def test_blocked_then_gridlock_escape():
    obs = {7: (1.5, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}  # close ahead and on both beams
    assert avoid_collisions((1.0, 0.0), obs, PARAMS).mode == "blocked"
    escape = avoid_collisions((1.0, 0.0), obs, PARAMS, escape=True)
    assert escape.mode == "escape"
    assert math.hypot(*escape.velocity_body) == pytest.approx(PARAMS.escape_speed_mps)
    assert escape.velocity_body[0] < 0                      # astern is the only way out
    gains = AgentGains(3, {7: 0.5 + 0j}, {7: 0.5})        # attracted straight at boat 7
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    wait = controller.escape_wait_s()
    assert wait == pytest.approx(PARAMS.gridlock_wait_s + 3 * PARAMS.gridlock_stagger_s)
    modes = [controller.step(obs, 0.1 * k).mode for k in range(int((wait + 1.0) / 0.1))]
    first_escape = modes.index("escape")
    assert set(modes[:first_escape]) == {"blocked"}
    assert first_escape * 0.1 == pytest.approx(wait, abs=0.11)


def test_surrounded_boat_stops_even_when_escaping():
    ring = {k: (1.3 * math.cos(a), 1.3 * math.sin(a))
            for k, a in enumerate(np.linspace(0, 2 * math.pi, 4, endpoint=False))}
    assert avoid_collisions((1.0, 0.3), ring, PARAMS, escape=True).mode == "blocked"


@pytest.mark.parametrize("seed", range(20))
def test_avoidance_never_turns_ninety_degrees_or_more(seed):
    """The stability condition Re(d_i) >= 0: the output has a non-negative component
    along the law's velocity (zero when stopped)."""
    rng = np.random.default_rng(seed)
    obs = {k: tuple(rng.uniform(-3, 3, 2)) for k in range(rng.integers(1, 6))}
    u = tuple(rng.normal(0, 1, 2))
    out = avoid_collisions(u, obs, PARAMS)
    assert out.velocity_body[0] * u[0] + out.velocity_body[1] * u[1] >= -1e-12
    if out.mode in ("clear", "deflected"):
        v = out.velocity_body
        assert not any(abs(math.atan2(math.sin(math.atan2(v[1], v[0]) - c),
                                      math.cos(math.atan2(v[1], v[0]) - c))) < h
                       for c, h in collision_cones(obs, PARAMS))


def test_braking_envelope_and_bow_in_cone():
    obs = {7: (2.4, 0.0)}                                   # 1 m beyond the keep-out radius
    assert braking_speed_limit(0.0, obs, PARAMS) == pytest.approx(math.sqrt(0.25 * 1.0))
    assert braking_speed_limit(math.pi, obs, PARAMS) == math.inf
    # the law wants to go to starboard, but the bow points at a close boat: turn first
    command = boat_command((0.3, 0.8), {7: (1.8, 0.0)}, PARAMS, "deflected")
    assert command.speed_mps == 0.0 and command.heading_rel_rad > 0


def test_params_are_checked():
    with pytest.raises(ValueError, match="gain_per_s must be > 0"):
        ControlParams(gain_per_s=0)
    with pytest.raises(ValueError, match="detect_radius_m must exceed"):
        ControlParams(avoid_radius_m=2.0, detect_radius_m=1.0)
    with pytest.raises(ValueError, match="below half the nearest desired distance"):
        params_for_shape(load_shape("raft-2x3"), avoid_radius_m=1.5, detect_radius_m=2.0)
    loose = params_for_shape(load_shape("grid-5x5"))
    assert loose.loose_scale == 1.5 and params_for_shape(load_shape("x-5")).loose_scale == 1.0


def test_loose_start_schedule(design_for):
    design = design_for("grid-5x5")
    controller = FormationController(agent_gains(design, 13), params_for_shape(design.shape))
    controller.step({}, 10.0)                               # starts the clock
    hold, ramp = design.shape.loose_start["hold_s"], design.shape.loose_start["ramp_s"]
    assert controller.scale(10.0) == 1.5 and controller.scale(10.0 + hold - 1.0) == 1.5
    assert controller.scale(10.0 + hold + ramp / 2) == pytest.approx(1.25)
    assert controller.scale(10.0 + hold + ramp) == 1.0 and controller.scale(1e6) == 1.0


def test_rebalanced_row_keeps_every_scaled_turned_shape_an_equilibrium(design_for):
    design = design_for("grid-3x3")
    shape = design.shape
    world = 1.3 * shape.positions_m * np.exp(-0.4j) + (5 + 5j)
    rng = np.random.default_rng(0)
    no_distance = ControlParams(distance_gain_mps=0.0)
    for boat in shape.ids:
        gains = agent_gains(design, boat)
        full = body_view(shape, boat, world, 1.0)
        visible = {j: v for j, v in full.items() if j in gains.gains and rng.random() < 0.6}
        u, used = formation_velocity(gains, visible, no_distance)
        assert used == len(visible)
        assert math.hypot(*u) < 1e-9
        plain, _ = formation_velocity(gains, visible, ControlParams(distance_gain_mps=0.0,
                                                                    rebalance_missing=False))
        if 0 < len(visible) < len(gains.gains):
            assert math.hypot(*plain) > 1e-3            # dropping terms alone is biased
    # with everything in view the row is left alone
    gains = agent_gains(design, 5)
    seen = {j: 1.0 + 0j for j in gains.gains}
    assert rebalanced_row(gains.gains, gains.desired_offset, seen) == pytest.approx(gains.gains)


def test_join_when_no_neighbour_is_in_view(design_for):
    controller = FormationController(agent_gains(design_for("x-5"), 1), PARAMS)
    command = controller.step({77: (0.0, 20.0), 78: (-30.0, 0.0)}, 0.0)   # strangers only
    assert command.mode == "join"
    assert command.heading_rel_rad == pytest.approx(math.pi / 2)          # nearest: starboard
    assert join_velocity({}, PARAMS) is None


def test_joining_waits_beside_a_stranger_instead_of_pressing_into_it():
    speeds = [math.hypot(*join_velocity({77: (d, 0.0)}, PARAMS)) for d in (20.0, 5.0, 4.0, 3.0, 1.5)]
    assert speeds[0] == speeds[1] == pytest.approx(PARAMS.join_speed_mps)      # full beyond 5 m
    assert speeds[2] == pytest.approx(PARAMS.join_speed_mps / 2)               # ramps in the last 2 m
    assert speeds[3] == speeds[4] == 0.0                                        # waits at 3 m and inside
    assert join_velocity({77: (1.5, 0.0)}, PARAMS) == (0.0, 0.0)               # still "join", not None


def test_a_boat_that_blinks_out_still_blocks(design_for):
    gains = AgentGains(3, {7: 0.5 + 0j}, {7: 0.5})            # attracted at boat 7
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    close = {7: (2.0, 0.0), 8: (0.0, 1.5), 9: (0.0, -1.5)}
    assert controller.step(close, 0.0).mode == "blocked"
    assert controller.step({7: (2.0, 0.0)}, 0.1).mode == "blocked"       # 8, 9 blinked
    assert controller.step({7: (2.0, 0.0)}, 0.1 + PARAMS.obstacle_hold_s + 0.05).mode \
        == "deflected"


# ---------------------------------------------------------------- additions for the hull

def test_distance_term_keeps_its_slope_but_is_capped():
    gains = AgentGains(1, {2: 0j}, {2: 3.0})              # distance term only
    p = ControlParams(distance_gain_mps=0.3, distance_saturation_m=0.5)
    near, _ = formation_velocity(gains, {2: (3.01, 0.0)}, p)
    assert near[0] == pytest.approx(0.3 * 0.01, rel=1e-3)          # slope g at d*
    far, _ = formation_velocity(gains, {2: (30.0, 0.0)}, p)
    close, _ = formation_velocity(gains, {2: (1.5, 0.0)}, p)
    cap = 0.3 * 0.5 * math.pi / 2
    assert cap * 0.97 < far[0] < cap and -cap < close[0] < -cap * 0.75
    # the authors' form is e0 = 1 m
    authors, _ = formation_velocity(gains, {2: (4.0, 0.0)}, ControlParams(distance_saturation_m=1.0))
    assert authors[0] == pytest.approx(0.3 * math.atan(1.0))


def test_a_boat_with_many_neighbours_gets_a_gentler_slope_but_the_same_cap():
    p = ControlParams(distance_gain_mps=0.3, distance_saturation_m=0.5, distance_neighbours_ref=8.0)
    cap = 0.3 * 0.5 * math.pi / 2
    for n_row, slope in ((4, 0.3), (8, 0.3), (16, 0.15)):
        # distance term only; one neighbour in view (no offsets: nothing to re-balance)
        gains = AgentGains(1, {j: 0j for j in range(2, 2 + n_row)}, {j: 3.0 for j in range(2, 2 + n_row)})
        near, _ = formation_velocity(gains, {2: (3.01, 0.0)}, p)
        assert near[0] == pytest.approx(slope * 0.01, rel=1e-3), n_row
        far, _ = formation_velocity(gains, {2: (300.0, 0.0)}, p)
        assert far[0] == pytest.approx(cap, rel=0.01), n_row        # gathering pull unchanged
    off = ControlParams(distance_neighbours_ref=0.0)
    gains = AgentGains(1, {j: 0j for j in range(2, 18)}, {j: 3.0 for j in range(2, 18)})
    assert formation_velocity(gains, {2: (3.01, 0.0)}, off)[0][0] == pytest.approx(0.3 * 0.01, rel=1e-3)


def test_the_mirror_image_is_not_held_by_the_distance_term(design_for):
    """Mirrored (rows swapped), squashed to half height, the raft is pushed on through
    the squash by the barycentric term: a capped distance term cannot hold it there
    (with the uncapped atan(d - d*) it does, and swarms stayed stuck mirrored)."""
    design = design_for("raft-2x3")
    shape = design.shape
    squashed_mirror = shape.positions_m.real - 0.5j * shape.positions_m.imag
    for params, through in ((PARAMS, True), (ControlParams(distance_saturation_m=1.0), False)):
        north = 0.0                                        # heading 0: x fwd is north
        for boat in (1, 2, 3):                             # the row that must go up
            obs = body_view(shape, boat, squashed_mirror, 0.0)
            north += formation_velocity(agent_gains(design, boat), obs, params)[0][0] / 3
        assert (north > 0.02) == through and (north < -0.02) != through, (params, north)


def test_separation_backs_away_from_a_boat_inside_the_keep_out():
    assert separation_velocity({7: (2.0, 0.0)}, PARAMS) == (0.0, 0.0)
    sx, sy = separation_velocity({7: (1.2, 0.0)}, PARAMS)
    assert sx == pytest.approx(-PARAMS.separation_gain_per_s * 0.2) and sy == 0.0
    assert math.hypot(*separation_velocity({7: (0.1, 0.1)}, PARAMS)) == pytest.approx(PARAMS.escape_speed_mps)
    both = separation_velocity({7: (1.0, 0.0), 8: (-1.0, 0.0)}, PARAMS)
    assert math.hypot(*both) < 1e-12                       # squeezed evenly: no way out
    assert separation_velocity({7: (1.0, 0.0)}, ControlParams(separation_gain_per_s=0.0)) == (0.0, 0.0)
    # a boat holding still with an intruder alongside moves off instead of drifting into it
    gains = AgentGains(3, {8: 0j, 9: 0j}, {8: 3.0, 9: 3.0})
    controller = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    command = controller.step({8: (0.0, 1.1), 9: (0.0, 5.0)}, 0.0)
    assert command.mode == "separating" and command.velocity_body[1] < 0     # away to port


def test_braking_envelope_allows_for_the_surge_models_lag():
    obs = {7: (2.4, 0.0)}
    modelled = ControlParams(surge_drag_linear_per_s=0.18, surge_drag_quadratic_per_m=0.29,
                             speed_time_constant_s=0.5)
    assert modelled.surge_model and not PARAMS.surge_model
    assert braking_speed_limit(0.0, obs, modelled) == pytest.approx(math.sqrt(0.25) - 0.25 * 0.5)
    assert braking_speed_limit(0.0, {7: (1.45, 0.0)}, modelled) == 0.0


def _formed_views(design, rotation, offset, headings):
    shape = design.shape
    world = shape.positions_m * np.exp(1j * rotation) + offset
    return {b: body_view(shape, b, world, headings[k]) for k, b in enumerate(shape.ids)}


def _to_world(xy, heading):
    """Body (x fwd, y stbd) -> world NED as a complex east + i north (the plane)."""
    north = xy[0] * math.cos(heading) - xy[1] * math.sin(heading)
    east = xy[0] * math.sin(heading) + xy[1] * math.cos(heading)
    return complex(east, north)


def test_every_boat_finds_the_same_cruise_direction_from_its_own_view(design_for):
    design = design_for("raft-2x3")
    rng = np.random.default_rng(4)
    headings = rng.uniform(-math.pi, math.pi, design.shape.n)
    rotation = 0.7
    views = _formed_views(design, rotation, 12 - 30j, headings)
    want = PARAMS.cruise_speed_mps * np.exp(1j * (rotation + math.radians(PARAMS.cruise_direction_deg)))
    for k, boat in enumerate(design.shape.ids):
        gains = agent_gains(design, boat)
        rot, residual, used = shape_orientation(gains, views[boat])
        assert residual < 1e-9 and used == len(gains.gains)
        assert _to_world(cruise_velocity(gains, views[boat], PARAMS), headings[k]) == \
            pytest.approx(want, abs=1e-9)
    assert shape_orientation(agent_gains(design, 1), {2: views[1][2]}) is None     # one neighbour: no fit


def test_cruise_fades_out_while_the_view_does_not_fit_the_shape(design_for):
    design = design_for("x-5")
    gains = agent_gains(design, 3)
    views = _formed_views(design, 0.0, 0j, [0.0] * 5)[3]
    speeds = []
    for shift in (0.0, 0.3, 0.65, 1.0, 3.0):
        # neighbour 1 moved off its place: the fit's rms residual grows
        bent = {**views, 1: (views[1][0] + 2 * shift, views[1][1])}
        speeds.append(math.hypot(*cruise_velocity(gains, bent, PARAMS)))
    assert speeds[0] == pytest.approx(PARAMS.cruise_speed_mps)
    assert speeds == sorted(speeds, reverse=True) and speeds[-1] == 0.0
    assert 0.0 < speeds[2] < PARAMS.cruise_speed_mps
    assert cruise_velocity(gains, views, ControlParams(cruise_speed_mps=0.0)) == (0.0, 0.0)


def test_a_few_boats_that_see_only_each_other_neither_cruise_nor_push_off(design_for):
    """Cut off from the rest of a grid, a corner patch that fits the shape well must
    not cruise (or push with its integral) away from the others."""
    design = design_for("grid-5x5")
    views = _formed_views(design, 0.0, 0j, [0.0] * 25)
    boat = 1                                     # a corner: 5 neighbours in its row
    gains = agent_gains(design, boat)
    full_view = views[boat]
    assert cruise_velocity(gains, full_view, PARAMS) != (0.0, 0.0)   # a good fit: cruise
    patch = {j: full_view[j] for j in (2, 6)}                        # 2 of 5: below half
    assert shape_orientation(gains, patch)[1] < 1e-9                 # fits perfectly
    c = FormationController(gains, PARAMS)
    c._integral = 0.1 / PARAMS.integral_gain_per_s                   # a push of 0.1 m/s north
    for k in range(30):
        command = c.step(patch, 0.1 * k, 0.0)
    assert command.mode in ("formation", "hold")
    assert math.hypot(*command.velocity_body) < 0.01                 # no cruise, no push
    assert abs(c._integral) == pytest.approx(0.1 / PARAMS.integral_gain_per_s)   # nor growth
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
    views = _formed_views(design, 0.0, 0j, [0.0] * 6)          # all bows north, formed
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
    views = _formed_views(design, 0.3, 0j, [0.0] * 5)[3]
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
            p += 0.1 * (_to_world(v, 0.0) + 0.05)          # drift 5 cm/s east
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
    views = _formed_views(design, -0.4, 3 + 1j, [0.0] * 6)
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



def _far_row_view(design, boat, ahead_m):
    """boat's view of its formed row, all of it shifted ahead_m along the bow."""
    views = _formed_views(design, 0.0, 0j, [0.0] * design.shape.n)[boat]
    row = agent_gains(design, boat).gains
    return {j: (x + ahead_m, y) for j, (x, y) in views.items() if j in row}


def test_a_boat_that_loses_its_row_searches_where_it_saw_it_and_gives_up_there(design_for):
    """Seen 20 m ahead, then lost: after search_after_s the boat heads for where the
    row was; its own travel (dead reckoned, speed along the bow at its heading) brings
    that place nearer, and once there with nobody in view it gives up and holds."""
    design = design_for("raft-2x3")
    boat, heading = 1, 0.7
    far = _far_row_view(design, boat, 20.0)
    centroid = complex(*np.mean(list(far.values()), axis=0))
    c = FormationController(agent_gains(design, boat), PARAMS)
    for k in range(5):
        c.step(far, 0.1 * k, heading, 0.0)
    t, commands = 0.5, []
    while t < 0.5 + PARAMS.coverage_window_s + PARAMS.search_after_s + 1.0:
        commands.append(c.step({}, t, heading, 0.0))
        t += 0.1
    assert commands[5].mode == "no_neighbours"        # lost, but not for long yet
    search = commands[-1]
    assert search.mode == "search"
    v = complex(*search.velocity_body)
    assert abs(v) == pytest.approx(PARAMS.search_speed_mps)
    assert np.angle(v / centroid) == pytest.approx(0.0, abs=1e-9)
    # the boat turns at once to where the search points and goes at 1 m/s: the
    # remembered places come nearer, and once there it gives them up and holds
    modes, travelled, command = [], 0.0, search
    for k in range(400):
        heading += command.heading_rel_rad
        speed = 1.0 if command.mode == "search" else 0.0
        travelled += speed * 0.1
        command = c.step({}, t + 0.1 * k, heading, speed)
        modes.append(command.mode)
    assert modes[0] == "search" and modes[-1] == "no_neighbours"
    # ... after about the distance to the row's centroid less search_arrive_m
    assert abs(centroid) - PARAMS.search_arrive_m - 1.0 < travelled < abs(centroid) + 3.0


def test_search_is_the_same_whatever_the_compass_offset_and_turns_with_the_bow(design_for):
    design = design_for("x-5")
    boat = 3
    far = _far_row_view(design, boat, 15.0)
    a = FormationController(agent_gains(design, boat), PARAMS)
    b = FormationController(agent_gains(design, boat), PARAMS)
    heading, phi = 0.3, 2.1
    t = 0.0
    for k in range(5):
        a.step(far, t, heading, 0.5), b.step(far, t, heading + phi, 0.5)
        t += 0.1
    while t < PARAMS.coverage_window_s + PARAMS.search_after_s + 2.0:
        ca, cb = a.step({}, t, heading, 0.5), b.step({}, t, heading + phi, 0.5)
        assert ca.velocity_body == pytest.approx(cb.velocity_body, abs=1e-12)
        t += 0.1
    assert ca.mode == "search"
    # the boat turns 0.5 rad to starboard in place: the same place is 0.5 rad further to port
    turned = a.step({}, t, heading + 0.5, 0.0)
    assert np.angle(complex(*turned.velocity_body) / complex(*ca.velocity_body)) == \
        pytest.approx(-0.5, abs=0.02)


def test_a_boat_short_of_its_row_adds_the_search_to_the_law(design_for):
    """One row neighbour in view of the 5x5 corner's seven: the law keeps the boat by
    it, the search pulls it toward the others. Without a heading there is no search."""
    design = design_for("grid-5x5")
    boat = 1
    far = _far_row_view(design, boat, 25.0)
    one = {2: far[2]}
    law, used = formation_velocity(agent_gains(design, boat), one, PARAMS)
    assert used == 1
    c = FormationController(agent_gains(design, boat), PARAMS)
    blind = FormationController(agent_gains(design, boat), PARAMS)
    for k in range(5):
        c.step(far, 0.1 * k, 0.0, 0.0), blind.step(far, 0.1 * k)
    for k in range(5, 5 + int(PARAMS.search_after_s / 0.1) + 30):
        command, plain = c.step(one, 0.1 * k, 0.0, 0.0), blind.step(one, 0.1 * k)
    assert command.mode == "search" and plain.mode != "search"
    assert math.hypot(command.velocity_body[0] - plain.velocity_body[0],
                      command.velocity_body[1] - plain.velocity_body[1]) > 0.3
    # off: the same as without a heading
    off = FormationController(agent_gains(design, boat), ControlParams(search_speed_mps=0.0))
    for k in range(5, 5 + int(PARAMS.search_after_s / 0.1) + 30):
        assert off.step(one, 0.1 * k, 0.0, 0.0).mode != "search"


def test_a_boat_that_never_saw_its_row_searches_for_the_boats_it_lost(design_for):
    design = design_for("grid-5x5")
    boat = 1                                  # corner: 13 and 25 are not in its row
    assert 13 not in agent_gains(design, boat).gains and 25 not in agent_gains(design, boat).gains
    strangers = {13: (20.0, -4.0), 25: (24.0, 4.0)}
    c = FormationController(agent_gains(design, boat), PARAMS)
    for k in range(5):
        assert c.step(strangers, 0.1 * k, 0.0, 0.0).mode == "join"
    t = 0.5
    while t < 0.5 + PARAMS.coverage_window_s + PARAMS.search_after_s + 1.0:
        command = c.step({}, t, 0.0, 0.0)
        t += 0.1
    assert command.mode == "search"
    assert np.angle(complex(*command.velocity_body) / complex(22.0, 0.0)) == pytest.approx(0.0, abs=1e-9)


def test_a_wedged_boat_moves_away_from_a_boat_inside_its_keep_out(design_for):
    """A boat 1.2 m astern (inside the 1.4 m keep-out), another 1.9 m ahead (its cone
    covers the bow): the boat does not sit still for the wind to close the gap; it
    creeps ahead within the braking envelope. With the boat ahead inside the
    keep-out too, the envelope stops it."""
    gains = agent_gains(design_for("grid-5x5"), 13)
    c = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    wedged = {101: (-1.2, 0.0), 102: (1.9, 0.05)}
    command = c.step(wedged, 0.0, 0.0, 0.0)
    assert command.speed_mps > 0.0
    assert command.speed_mps <= braking_speed_limit(0.0, wedged, c.params, 13) + 1e-12
    assert abs(command.heading_rel_rad) < 0.1
    squeezed = FormationController(gains, ControlParams(distance_gain_mps=0.0))
    assert squeezed.step({101: (-1.2, 0.0), 102: (1.35, 0.0)}, 0.0, 0.0, 0.0).speed_mps == 0.0


def test_a_tangled_boat_neither_winds_up_nor_applies_its_integral(design_for):
    """x-5 seed 29: two corners in each other's places, every boat seeing its whole
    row. The law is near a standstill there, so the integral wound up to its limit and
    held the tangle for good. The push needs a good fit of the shape, like the cruise."""
    design = design_for("x-5")
    views = _formed_views(design, 0.0, 0j, [0.0] * 5)
    boat = 3
    tangled = dict(views[boat])
    tangled[4], tangled[5] = tangled[5], tangled[4]          # the two corners swapped
    gains = agent_gains(design, boat)
    assert shape_orientation(gains, tangled)[1] > PARAMS.cruise_fit_zero_m
    c = FormationController(gains, PARAMS)
    plain = FormationController(gains, ControlParams(integral_gain_per_s=0.0))
    c._integral = 0.15 / PARAMS.integral_gain_per_s
    for k in range(50):
        command, reference = c.step(tangled, 0.1 * k, 0.3), plain.step(tangled, 0.1 * k, 0.3)
        assert command.velocity_body == pytest.approx(reference.velocity_body, abs=1e-12)
    assert abs(c._integral) == pytest.approx(0.15 / PARAMS.integral_gain_per_s)   # no growth
    # the shape fits: the push is back in full
    formed = FormationController(gains, PARAMS)
    formed._integral = c._integral
    pushed = formed.step(views[boat], 0.0, 0.3)
    assert math.hypot(*pushed.velocity_body) > 0.1
