"""The formation law alone: barycentric and distance terms, saturation, the re-balanced
row, the shape fit and the cruise, the loose start's scale, the compass-frame integral."""
import cmath
import math

import numpy as np
import pytest
from dataclasses import replace

from onboard.formation.frames import body_to_compass
from onboard.formation.law import (CompassIntegral, cruise_velocity, formation_velocity, linear_fade,
                                   loose_scale, rebalanced_row, saturate, shape_orientation)
from onboard.formation.params import AgentGains, ControlParams, agent_gains

from .views import body_view, formed_views, seen, to_world

PARAMS = ControlParams()


def law(gains, pairs, params=PARAMS, scale=1.0):
    return formation_velocity(gains, seen(pairs), params, scale)


def test_complex_gain_is_the_scaled_rotation_block(design_for):
    """u_i = sum A_ij (q_j - q_i) with the 2x2 block [[Re, -Im], [Im, Re]] in the
    counter-clockwise plane, i.e. [[Re, Im], [-Im, Re]] on (x fwd, y stbd)."""
    design = design_for("raft-2x3")
    gains = agent_gains(design, 2)
    rng = np.random.default_rng(3)
    obs = {j: tuple(rng.normal(0, 4, 2)) for j in gains.gains}
    params = ControlParams(distance_gain_mps=0.0, max_speed_mps=1e9)
    u, used = law(gains, obs, params)
    expected = np.zeros(2)
    for j, a in gains.gains.items():
        block = np.array([[a.real, a.imag], [-a.imag, a.real]])
        expected += params.gain_per_s * block @ np.array(obs[j])
    assert used == len(gains.gains)
    assert np.allclose(u, expected, atol=1e-12)


def test_desired_shape_is_an_equilibrium_at_any_rotation(design_for):
    design = design_for("raft-2x3")
    shape = design.shape
    world = shape.positions_m * np.exp(1.1j) + (40 - 7j)
    for boat in shape.ids:
        for heading in (0.0, 2.0, -2.9):
            u, used = law(agent_gains(design, boat), body_view(shape, boat, world, heading))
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
        u, _ = law(agent_gains(design, boat), obs, no_distance)
        assert math.hypot(*u) < 1e-9                      # A (a z) = 0 for any a
        u, _ = law(agent_gains(design, boat), obs)
        if boat != shape.ids[centre]:
            # too big: a corner is pulled towards the centre boat
            towards = obs[3]
            assert u[0] * towards[0] + u[1] * towards[1] > 0
    # the loose start's scale moves the equilibrium: at 1.5 the enlarged shape holds
    for boat in shape.ids:
        u, _ = law(agent_gains(design, boat), body_view(shape, boat, world, 0.3), scale=1.5)
        assert math.hypot(*u) < 1e-9


def test_saturation():
    gains = AgentGains(1, {2: -1.0 + 0j, 3: -1.0 + 0j}, {2: 3.0, 3: 3.0})
    u, _ = law(gains, {2: (300.0, 0.0), 3: (0.0, 300.0)})
    assert math.hypot(*u) == pytest.approx(PARAMS.max_speed_mps)
    assert saturate((3.0, 4.0), 1.0) == pytest.approx((0.6, 0.8))
    assert saturate((0.3, 0.4), 1.0) == (0.3, 0.4)


def test_only_row_neighbours_in_view_are_terms(design_for):
    gains = agent_gains(design_for("grid-3x3"), 5)
    u, used = law(gains, {1: (3.0, -3.0), 42: (5.0, 5.0)})
    assert used == 1                                        # 42 is not in the row
    assert law(gains, {})[1] == 0 and law(gains, {})[0] == (0.0, 0.0)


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
        u, used = law(gains, visible, no_distance)
        assert used == len(visible)
        assert math.hypot(*u) < 1e-9
        plain, _ = law(gains, visible, ControlParams(distance_gain_mps=0.0, rebalance_missing=False))
        if 0 < len(visible) < len(gains.gains):
            assert math.hypot(*plain) > 1e-3            # dropping terms alone is biased
    # with everything in view the row is left alone
    gains = agent_gains(design, 5)
    seen_all = {j: 1.0 + 0j for j in gains.gains}
    assert rebalanced_row(gains.gains, gains.desired_offset, seen_all) == pytest.approx(gains.gains)


def test_distance_term_keeps_its_slope_but_is_capped():
    gains = AgentGains(1, {2: 0j}, {2: 3.0})              # distance term only
    p = ControlParams(distance_gain_mps=0.3, distance_saturation_m=0.5)
    near, _ = law(gains, {2: (3.01, 0.0)}, p)
    assert near[0] == pytest.approx(0.3 * 0.01, rel=1e-3)          # slope g at d*
    far, _ = law(gains, {2: (30.0, 0.0)}, p)
    close, _ = law(gains, {2: (1.5, 0.0)}, p)
    cap = 0.3 * 0.5 * math.pi / 2
    assert cap * 0.97 < far[0] < cap and -cap < close[0] < -cap * 0.75
    # the authors' form is e0 = 1 m
    authors, _ = law(gains, {2: (4.0, 0.0)}, ControlParams(distance_saturation_m=1.0))
    assert authors[0] == pytest.approx(0.3 * math.atan(1.0))


def test_a_boat_with_many_neighbours_gets_a_gentler_slope_but_the_same_cap():
    p = ControlParams(distance_gain_mps=0.3, distance_saturation_m=0.5, distance_neighbours_ref=8.0)
    cap = 0.3 * 0.5 * math.pi / 2
    for n_row, slope in ((4, 0.3), (8, 0.3), (16, 0.15)):
        # distance term only; one neighbour in view (no offsets: nothing to re-balance)
        gains = AgentGains(1, {j: 0j for j in range(2, 2 + n_row)}, {j: 3.0 for j in range(2, 2 + n_row)})
        near, _ = law(gains, {2: (3.01, 0.0)}, p)
        assert near[0] == pytest.approx(slope * 0.01, rel=1e-3), n_row
        far, _ = law(gains, {2: (300.0, 0.0)}, p)
        assert far[0] == pytest.approx(cap, rel=0.01), n_row        # gathering pull unchanged
    off = ControlParams(distance_neighbours_ref=0.0)
    gains = AgentGains(1, {j: 0j for j in range(2, 18)}, {j: 3.0 for j in range(2, 18)})
    assert law(gains, {2: (3.01, 0.0)}, off)[0][0] == pytest.approx(0.3 * 0.01, rel=1e-3)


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
            north += law(agent_gains(design, boat), obs, params)[0][0] / 3
        assert (north > 0.02) == through and (north < -0.02) != through, (params, north)


def test_every_boat_finds_the_same_cruise_direction_from_its_own_view(design_for):
    design = design_for("raft-2x3")
    rng = np.random.default_rng(4)
    headings = rng.uniform(-math.pi, math.pi, design.shape.n)
    rotation = 0.7
    views = formed_views(design, rotation, 12 - 30j, headings)
    want = PARAMS.cruise_speed_mps * np.exp(1j * (rotation + math.radians(PARAMS.cruise_direction_deg)))
    for k, boat in enumerate(design.shape.ids):
        gains = agent_gains(design, boat)
        rot, residual, used = shape_orientation(gains, seen(views[boat]))
        assert residual < 1e-9 and used == len(gains.gains)
        assert to_world(cruise_velocity(gains, seen(views[boat]), PARAMS), headings[k]) == \
            pytest.approx(want, abs=1e-9)
    assert shape_orientation(agent_gains(design, 1), seen({2: views[1][2]})) is None   # one neighbour: no fit


def test_cruise_fades_out_while_the_view_does_not_fit_the_shape(design_for):
    design = design_for("x-5")
    gains = agent_gains(design, 3)
    views = formed_views(design, 0.0, 0j, [0.0] * 5)[3]
    speeds = []
    for shift in (0.0, 0.3, 0.65, 1.0, 3.0):
        # neighbour 1 moved off its place: the fit's rms residual grows
        bent = {**views, 1: (views[1][0] + 2 * shift, views[1][1])}
        speeds.append(math.hypot(*cruise_velocity(gains, seen(bent), PARAMS)))
    assert speeds[0] == pytest.approx(PARAMS.cruise_speed_mps)
    assert speeds == sorted(speeds, reverse=True) and speeds[-1] == 0.0
    assert 0.0 < speeds[2] < PARAMS.cruise_speed_mps
    assert cruise_velocity(gains, seen(views), ControlParams(cruise_speed_mps=0.0)) == (0.0, 0.0)


def test_linear_fade_works_either_way_round():
    assert [linear_fade(v, zero_at=1.0, full_at=0.3) for v in (0.1, 0.3, 0.65, 1.0, 2.0)] == \
        pytest.approx([1.0, 1.0, 0.5, 0.0, 0.0])
    assert [linear_fade(v, zero_at=0.75, full_at=1.0) for v in (0.5, 0.75, 0.875, 1.0)] == \
        pytest.approx([0.0, 0.0, 0.5, 1.0])


def test_loose_scale_holds_then_shrinks_linearly():
    p = ControlParams(loose_scale=1.5, loose_hold_s=60.0, loose_ramp_s=40.0)
    assert loose_scale(p, None, 1e6) == 1.5                  # not started: loose
    assert loose_scale(p, 10.0, 10.0) == 1.5 and loose_scale(p, 10.0, 69.9) == 1.5
    assert loose_scale(p, 10.0, 90.0) == pytest.approx(1.25)
    assert loose_scale(p, 10.0, 110.0) == 1.0 and loose_scale(p, 10.0, 1e6) == 1.0
    assert loose_scale(ControlParams(loose_scale=1.5, loose_ramp_s=0.0), 0.0, 60.1) == 1.0
    assert loose_scale(PARAMS, None, 0.0) == 1.0             # off


def test_compass_integral_integrates_in_the_compass_frame_within_its_zone_and_cap():
    p = ControlParams(integral_gain_per_s=0.1, integral_limit_mps=0.2, integral_zone_mps=0.3)
    heading = 0.8
    integral = CompassIntegral(p)
    integral.accumulate((0.1, 0.0), heading, 0.0, active=True)       # first call: no time yet
    assert integral.value_m == 0j
    integral.accumulate((0.1, 0.0), heading, 0.1, active=True)
    assert integral.value_m == pytest.approx(0.01 * cmath.exp(1j * heading))   # the bow's bearing
    assert integral.value_m == pytest.approx(body_to_compass((0.01, 0.0), heading))
    # the push comes back through the heading: at any heading it is the same compass vector
    assert to_world(integral.push_body(heading), heading) == \
        pytest.approx(to_world(integral.push_body(heading - 1.0), heading - 1.0))
    assert integral.push_compass == pytest.approx(0.1 * integral.value_m)
    before = integral.value_m
    integral.accumulate((0.1, 0.0), heading, 0.2, active=False)     # inactive: no growth
    integral.accumulate((0.5, 0.0), heading, 0.3, active=True)      # outside the zone: none
    assert integral.value_m == before
    integral.accumulate((0.1, 0.0), heading, 10.0, active=True)     # a long gap counts 0.5 s
    assert abs(integral.value_m - before) == pytest.approx(0.05)
    for k in range(1000):
        integral.accumulate((0.2, 0.1), heading, 10.0 + 0.1 * k, active=True)
    assert abs(integral.push_compass) == pytest.approx(0.2)           # capped


def test_compass_integral_is_off_without_a_heading_or_a_gain():
    for params, heading in ((ControlParams(), None), (ControlParams(), math.nan),
                            (ControlParams(integral_gain_per_s=0.0), 0.3)):
        integral = CompassIntegral(params)
        for k in range(10):
            integral.accumulate((0.1, 0.0), heading, 0.1 * k, active=True)
        assert integral.value_m == 0j
        integral.value_m = 1.0 + 0j
        assert integral.push_body(heading) == (0.0, 0.0)


def test_a_folded_x_is_pushed_open_by_the_corners_that_are_not_neighbours(design_for):
    """x-5 folded as a sweep run ended (diagonal corners 1 and 5 side by side, 2.4 m
    apart where the shape puts them 8.49 m apart): no edge of the design joins them,
    so only the push off a too-near non-neighbour opens the fold."""
    design = design_for("x-5")
    shape = design.shape
    north_east = {1: (3.13, 0.02), 2: (-3.3, -0.2), 3: (0.17, 0.44), 4: (-2.3, 2.0), 5: (2.3, -2.26)}
    world = np.array([complex(north_east[b][1], north_east[b][0]) for b in shape.ids])
    view = body_view(shape, 1, world, 0.0)
    gains = agent_gains(design, 1)
    assert 5 in gains.apart_m and 5 not in gains.gains
    with_push, _ = law(gains, view)
    without, _ = law(gains, view, ControlParams(apart_non_neighbours=False))
    towards_5 = np.array(view[5]) / math.hypot(*view[5])
    extra = np.array(with_push) - np.array(without)
    assert float(extra @ towards_5) < -0.1          # away from boat 5, a clear share of the speed
    # formed, every non-neighbour is as far as the shape puts it: nothing added
    formed = formed_views(design, 0.4, 10 + 5j, [0.3] * len(shape.ids))[1]
    assert np.allclose(law(gains, formed)[0], law(gains, formed, ControlParams(apart_non_neighbours=False))[0],
                       atol=1e-9)


def test_only_non_neighbours_beyond_the_longest_edge_are_pushed_off(design_for):
    """x-5's diagonal corners (8.49 m; edges up to 6 m) and the 3x3 grid's opposite
    corners are pushed off up to their distance; a pair left out because a boat sits
    between them (a raft's row ends, 6 m, edges up to 6.7 m; the grid's row ends) is
    not: with its row ends 2.5 m apart a raft boat's velocity is the law's without
    the push."""
    assert agent_gains(design_for("x-5"), 1).apart_m == {5: pytest.approx(6.0 * math.sqrt(2))}
    grid = design_for("grid-3x3")
    assert agent_gains(grid, 1).apart_m == {}       # the grid's shape file does not ask for it
    folding_grid = replace(grid, shape=replace(grid.shape, push_off_folds=True))
    assert agent_gains(folding_grid, 1).apart_m == {9: pytest.approx(6.0 * math.sqrt(2))}
    gains = agent_gains(design_for("raft-2x3"), 1)
    assert gains.apart_m == {}
    view = {2: (0.0, 3.0), 4: (-3.0, 0.0), 5: (-3.0, 3.0), 6: (-3.0, 6.0), 3: (0.8, 2.5)}
    assert law(gains, view) == law(gains, view, ControlParams(apart_non_neighbours=False))
