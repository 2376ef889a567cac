"""The search: the memory of where the other boats were, the push toward the missing
ones alone, and the search as the controller makes it."""
import cmath
import math

import numpy as np
import pytest

from onboard.formation.controller import FormationController
from onboard.formation.law import formation_velocity
from onboard.formation.params import ControlParams, agent_gains
from onboard.formation.search import NeighbourMemory, Search, square_leg

from .views import formed_views, seen

PARAMS = ControlParams()


def test_memory_holds_sightings_in_the_compass_frame_and_moves_them_by_its_travel():
    memory = NeighbourMemory()
    heading = 0.5
    memory.travel(1.0, heading, 0.0)                          # first call: no time yet
    memory.observe(seen({7: (10.0, 0.0)}), heading, 0.0)
    memory.travel(1.0, heading, 0.2)                          # 0.2 m along the bow
    memory.travel(1.0, heading, 5.0)                          # a stalled tick counts 0.5 s
    missing = memory.missing(5.0, window_s=2.0, max_age_s=300.0)
    assert missing[7] == pytest.approx(9.3 * cmath.exp(1j * heading))
    memory.observe(seen({7: (1.0, 1.0)}), math.nan, 6.0)      # no heading: nothing learnt
    assert memory.missing(6.0, 2.0, 300.0)[7] == missing[7]
    assert memory.missing(4.0, 5.0, 300.0) == {}              # seen within the window: not missing
    assert memory.missing(301.0, 2.0, 300.0) == {}            # too old: forgotten
    assert memory.missing(1.0, 0.0, 1e6) == {}


def test_search_waits_while_the_row_is_in_view_then_heads_for_where_it_was():
    params = ControlParams(search_after_s=1.0)
    search = Search(params)
    row = (1, 2)
    far = seen({1: (20.0, 1.0), 2: (20.0, -1.0), 9: (-20.0, 0.0)})
    assert search.push(far, row, 1.0, 0.0, 0.0, 0.0) is None             # all in view
    pushes = [search.push({}, row, 0.0, t, 0.0, 0.0) for t in (2.5, 3.0, 3.4, 3.5)]
    assert pushes[:3] == [None, None, None]                                # lost for less than 1 s
    assert pushes[3] == pytest.approx((params.search_speed_mps, 0.0))      # the row's, not boat 9
    assert search.push({}, row, 0.0, 3.6, None, 0.0) is None               # no heading: no search
    assert Search(ControlParams(search_speed_mps=0.0)).push(far, row, 0.0, 0.0, 0.0, 0.0) is None


def test_search_gives_a_place_up_once_there_then_tries_the_others():
    params = ControlParams(search_after_s=0.0)
    search = Search(params)
    search.push(seen({1: (3.0, 0.0), 9: (-20.0, 0.0)}), (1,), 1.0, 0.0, 0.0, 0.0)
    # boat 1 was 3 m away, within search_arrive_m: given up; boat 9 is all that is left
    push = search.push({}, (1,), 0.0, 3.0, 0.0, 0.0)
    assert push == pytest.approx((-params.search_speed_mps, 0.0))
    assert list(search.memory.missing(3.0, 0.0, 1e6)) == [9]


def _far_row_view(design, boat, ahead_m):
    """boat's view of its formed row, all of it shifted ahead_m along the bow."""
    views = formed_views(design, 0.0, 0j, [0.0] * design.shape.n)[boat]
    row = agent_gains(design, boat).gains
    return {j: (x + ahead_m, y) for j, (x, y) in views.items() if j in row}


def test_a_boat_that_loses_its_row_searches_where_it_saw_it_and_gives_up_there(design_for):
    """Seen 20 m ahead, then lost: after search_after_s the boat heads for where the
    row was; its own travel (dead reckoned, speed along the bow at its heading) brings
    that place nearer, and once there with nobody in view it gives up and holds (the
    expanding square, which would follow, is off here)."""
    design = design_for("raft-2x3")
    boat, heading = 1, 0.7
    far = _far_row_view(design, boat, 20.0)
    centroid = complex(*np.mean(list(far.values()), axis=0))
    c = FormationController(agent_gains(design, boat), ControlParams(explore_after_s=0.0))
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
    law, used = formation_velocity(agent_gains(design, boat), seen(one), PARAMS)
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


def test_the_memory_names_the_boats_lost_near_in_a_window():
    from onboard.formation.observations import Observation
    memory = NeighbourMemory()
    memory.observe({1: Observation(1.5, 0.0), 2: Observation(10.0, 0.0)}, 0.0, 0.0)
    memory.observe({3: Observation(0.0, 1.0)}, 0.0, 1.0)
    assert memory.lost_near(1.2, 0.3, 3.0, 2.2) == {1: 1.5 + 0j}          # 2 too far, 3 too recent
    memory.travel(1.0, 0.0, 1.2)
    memory.travel(1.0, 0.0, 1.7)                                           # 0.5 m ahead since
    assert memory.lost_near(1.7, 0.3, 3.0, 2.2) == {1: pytest.approx(1.0 + 0j), 3: 0.0 + 1.0j - 0.5}
    assert memory.lost_near(3.5, 0.3, 3.0, 2.2) == {3: 1j - 0.5}           # 1 lost over 3 s ago


def test_a_lost_boat_that_remembers_none_of_its_row_heads_for_the_strangers_it_sees():
    """Coverage below search_coverage for search_after_s, the missing row never seen:
    the boats outside the row in view are where the rest of the swarm is."""
    params = ControlParams(search_after_s=1.0)
    search = Search(params)
    row = (1, 2, 3)
    view = seen({1: (-6.0, 0.0), 9: (0.0, 20.0)})           # row boat 1 astern, stranger 9 to starboard
    pushes = [search.push(view, row, 1 / 3, t, 0.0, 0.0) for t in (0.0, 0.5, 1.0)]
    assert pushes[:2] == [None, None]
    assert pushes[2] == pytest.approx((0.0, params.search_speed_mps))
    near = seen({1: (-6.0, 0.0), 9: (0.0, 4.0)})             # within search_arrive_m: nowhere to go
    assert search.push(near, row, 1 / 3, 1.1, 0.0, 0.0) is None
    alone_with_strangers = seen({9: (0.0, 20.0)})            # no row boat in view: join's job
    assert search.push(alone_with_strangers, row, 0.0, 1.2, 0.0, 0.0) is None
    assert search.push(view, row, 0.5, 1.3, 0.0, 0.0) is None   # half the row in view: not lost


def test_the_expanding_square_turns_to_starboard_and_its_legs_grow_every_second_leg():
    assert [square_leg(d, 20.0) for d in (0.0, 19.9, 20.0, 39.9, 40.0, 79.9, 80.0, 119.9, 120.0, 179.9, 180.0)] \
        == [0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5]
    params = ControlParams(search_after_s=1.0, explore_after_s=30.0)
    speed = params.search_speed_mps
    search = Search(params)
    heading = 0.4
    assert all(search.push({}, (1, 2), 0.0, t, heading, 0.0) is None for t in (0.0, 10.0, 29.9))
    first = search.push({}, (1, 2), 0.0, 30.0, heading, 0.0)
    assert first == pytest.approx((speed, 0.0))               # along the bow as it begins
    # the compass frame holds the square: the boat has turned, the leg has not
    assert search.push({}, (1, 2), 0.0, 31.0, heading + 0.5, 0.0) == \
        pytest.approx((speed * math.cos(0.5), -speed * math.sin(0.5)))
    leg_s = params.explore_leg_m / speed
    assert search.push({}, (1, 2), 0.0, 30.0 + leg_s + 0.1, heading, 0.0) == pytest.approx((0.0, speed))
    assert search.push({}, (1, 2), 0.0, 30.0 + 2 * leg_s + 0.1, heading, 0.0) == pytest.approx((-speed, 0.0))
    # someone in view ends it; alone again, the wait starts over
    search.push(seen({1: (25.0, 0.0)}), (1, 2), 0.5, 100.0, heading, 0.0)
    assert search.push({}, (1, 2), 0.0, 110.0, heading, 0.0) is None
    assert Search(ControlParams(explore_after_s=0.0)).push({}, (1, 2), 0.0, 100.0, heading, 0.0) is None


def test_a_boat_that_has_seen_nobody_sweeps_a_square_instead_of_holding(design_for):
    design = design_for("raft-2x3")
    c = FormationController(agent_gains(design, 4), PARAMS)
    modes = [c.step({}, 0.1 * k, 1.0, 0.0).mode for k in range(int(PARAMS.explore_after_s / 0.1) + 5)]
    assert modes[10] == "no_neighbours" and modes[-1] == "search"
    blind = FormationController(agent_gains(design, 4), PARAMS)      # no heading: no search
    assert blind.step({}, 100.0).mode == "no_neighbours"
