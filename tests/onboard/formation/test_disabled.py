"""Telling a disabled bay from what one boat sees (onboard/formation/disabled.py)."""
import math

import pytest

from onboard.config_reader import FieldError
from types import SimpleNamespace

from onboard.formation.disabled import (DisabledConfig, DisabledWatch, asked_speeds_mps, least_asked_speeds_mps,
                                       off_place_m, row_coverage, under_own_power)
from onboard.formation.gain_design import design_gains
from onboard.formation.params import ControlParams, agent_gains
from onboard.formation.shapes import load_shape

CFG = DisabledConfig(calm_after_s=0.5)     # armed within the 1 s the tests give it (the default is checked below)


def test_under_own_power_is_moving_through_the_water_or_having_nothing_to_answer():
    assert under_own_power(0.3, 0.8, CFG)            # asked to move, moving
    assert under_own_power(0.0, 0.05, CFG)           # nothing asked of it
    assert not under_own_power(0.05, 0.6, CFG)       # asked to move, only drifting
    assert under_own_power(None, None, CFG) is None  # nothing known this tick
    assert under_own_power(None, 0.1, CFG) and under_own_power(0.1, None, CFG) is None
    assert under_own_power(0.2, None, CFG)           # moving through the water tells alone


def _records(offsets, turn=1 + 0j, moved=None):
    """Bays seen at turn * their offsets (shape plane, m) from this boat, some moved."""
    out = {}
    for j, b in offsets.items():
        c = turn * (b + (moved or {}).get(j, 0j))
        out[j] = SimpleNamespace(x_fwd_m=c.real, y_stbd_m=-c.imag)
    return out


@pytest.fixture(scope="module")
def raft():
    return design_gains(load_shape("raft-2x3"))


def test_the_law_asks_nothing_of_a_bay_in_its_place_whatever_this_boats_frame(raft):
    params = ControlParams()
    rows = {b: agent_gains(raft, b) for b in raft.shape.ids if b != 1}
    z = raft.shape.positions_m
    offsets = {b: complex(z[k] - z[0]) for k, b in enumerate(raft.shape.ids)}
    turn = complex(math.cos(2.1), math.sin(2.1))
    asked = asked_speeds_mps(rows, _records(offsets, turn), params)
    assert set(asked) == {2, 3, 4, 5, 6} and max(asked.values()) < 1e-9
    # bay 5 a metre off its place: the law asks it to go back, the same in any frame
    off = asked_speeds_mps(rows, _records(offsets, turn, {5: 1.0}), params)
    straight = asked_speeds_mps(rows, _records(offsets, 1 + 0j, {5: 1.0}), params)
    assert off[5] > 0.3 and off[5] == pytest.approx(straight[5], rel=1e-9)
    # fewer than two of its neighbours in view from here: not known
    assert asked_speeds_mps(rows, {k: v for k, v in _records(offsets).items() if k in (1, 3)}, params)[3] is None


def test_a_bay_is_judged_only_on_most_of_its_row(raft):
    """A neighbour missing from this boat's view may be the one the bay answers: a
    bay that follows a neighbour this boat does not see is asked, from here, to go
    back; below the coverage it is not judged at all."""
    params = ControlParams()
    rows = {b: agent_gains(raft, b) for b in raft.shape.ids if b != 1}
    z = raft.shape.positions_m
    offsets = {b: complex(z[k] - z[0]) for k, b in enumerate(raft.shape.ids)}
    row = rows[5]
    heavy = max(row.gains, key=lambda k: abs(row.gains[k]))
    assert row_coverage(row, row.gains) == pytest.approx(1.0)
    assert row_coverage(row, set(row.gains) - {heavy}) < CFG.judged_coverage
    # bay 5 and the neighbour it follows (its heaviest) both 1 m off; that neighbour hidden from here
    moved = {5: 1.0 + 0j, heavy: 1.0 + 0j}
    records = {k: v for k, v in _records(offsets, moved=moved).items() if k != heavy}
    assert asked_speeds_mps(rows, records, params, coverage=0.0)[5] > 0.2      # "go back", wrongly
    assert asked_speeds_mps(rows, records, params, coverage=CFG.judged_coverage)[5] is None
    assert asked_speeds_mps(rows, _records(offsets, moved=moved), params)[5] is not None


def test_a_bay_is_judged_on_the_design_it_answers_best():
    """While the fleet's views differ a live bay runs a design this boat does not:
    the least of the asks over the designs it may be running is what counts."""
    shape = load_shape("raft-2x3-spares")
    full = design_gains(shape)
    params = ControlParams()
    without_3 = full.with_out({3})                     # spare 7 in place 3
    z = without_3.shape.positions_m
    at = {b: complex(z[k]) for k, b in enumerate(without_3.shape.ids)}
    at[3] = complex(full.shape.positions_m[full.shape.index_of(3)]) + 2.0   # the hull drifted off
    at[8] = complex(full.shape.positions_m[full.shape.index_of(8)])
    me = at[1]
    seen = {b: SimpleNamespace(x_fwd_m=(c - me).real, y_stbd_m=-(c - me).imag) for b, c in at.items() if b != 1}
    seen[1] = SimpleNamespace(x_fwd_m=0.0, y_stbd_m=0.0)
    rows_full = {b: agent_gains(full, b) for b in full.shape.ids if b != 1}
    rows_out = {b: agent_gains(without_3, b) for b in without_3.shape.ids if b != 1}
    on_full = asked_speeds_mps(rows_full, seen, params, coverage=0.0)
    on_out = asked_speeds_mps(rows_out, seen, params, coverage=0.0)
    least = least_asked_speeds_mps([rows_full, rows_out], seen, params, coverage=0.0)
    assert on_full[7] > 0.3 and on_out[7] < 1e-6          # spare 7 in place 3 answers the design without 3
    assert least[7] == on_out[7]
    assert least[3] == on_full[3] > 0.3                    # the hull has no row without 3: judged on the full


def _run(watch, seconds, at, position, heading=0.0, speed=0.0, asked=None, neighbours=(2,), t0=0.0):
    """Tick at 10 Hz; position(t) -> the bays seen, compass frame."""
    changes = []
    for k in range(int(seconds * 10)):
        t = t0 + k / 10
        seen = position(t)
        changes += [(t, *c) for c in watch.update(t, seen, heading, speed, asked or {2: None}, [1, 2], neighbours)]
    return changes


def test_a_bay_that_drifts_with_the_water_is_declared_after_the_time_but_not_before_it_was_settled():
    watch = DisabledWatch(CFG, own_id=1)
    # both drift with the same current: the bay seen still, this boat not moving through the water
    assert _run(watch, 30, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}) == []    # always asked to move
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})                 # nothing asked: armed
    changes = _run(watch, CFG.declare_after_s + 5, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=1.0)
    assert [c[1:3] for c in changes] == [("disabled", 2)]
    assert changes[0][0] == pytest.approx(1.0 + CFG.declare_after_s, abs=0.15)
    assert watch.disabled == {2}


def test_this_boats_own_motion_through_the_water_is_allowed_for():
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    # this boat goes north at 0.4 m/s through the water; the bay seen falling behind at
    # 0.4 m/s is still in the water: not under power
    changes = _run(watch, CFG.declare_after_s + 2, 0, lambda t: {2: 3 - 0.4 * (t - 1.0)}, speed=0.4,
                   asked={2: 1.0}, t0=1.0)
    assert [c[1:3] for c in changes] == [("disabled", 2)]
    # the bay seen keeping pace with it is moving through the water: in service
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    assert _run(watch, 20, 0, lambda t: {2: 3 + 0j}, speed=0.4, asked={2: 1.0}, t0=1.0) == []


def test_a_bay_in_view_whose_ask_is_not_known_waits():
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    _run(watch, 6, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=1.0)              # counting
    assert watch.suspects() == [2]
    assert _run(watch, 60, 0, lambda t: {2: 3 + 0j}, asked={2: None}, t0=7.0) == []  # not judged: waits
    changes = _run(watch, CFG.declare_after_s, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=67.0)
    assert [c[1:3] for c in changes] == [("disabled", 2)]
    assert changes[0][0] == pytest.approx(67.0 + CFG.declare_after_s - 6.0, abs=0.25)
    assert watch.suspects() == []


def test_a_neighbour_out_of_sight_is_declared_another_bay_waits():
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    assert _run(watch, 60, 0, lambda t: {}, neighbours=(), t0=1.0) == []       # maybe hidden
    changes = _run(watch, CFG.unseen_after_s + 2, 0, lambda t: {}, neighbours=(2,), t0=61.0)
    assert [c[1:] for c in changes] == [("disabled", 2, f"not seen for {CFG.unseen_after_s:.1f} s")]
    # declared out of sight, it is back once it has been seen for the recovery time
    t0 = 63.0 + CFG.unseen_after_s
    changes = _run(watch, CFG.recover_after_s + 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=t0)
    assert [c[1:] for c in changes] == [("back", 2, "seen again")]


def test_a_declared_bay_that_moves_again_is_back():
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    _run(watch, CFG.declare_after_s + 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=1.0)
    assert watch.disabled == {2}
    t0 = CFG.declare_after_s + 2
    changes = _run(watch, 10, 0, lambda t: {2: 3 + 0.4j * (t - t0)}, asked={2: 1.0}, t0=t0)
    assert [c[1:3] for c in changes] == [("back", 2)] and watch.disabled == set()


def test_the_config_needs_the_declaration_to_outlast_the_window():
    with pytest.raises(FieldError):
        DisabledConfig(window_s=5.0, declare_after_s=4.0)


def test_nothing_counts_while_the_bays_out_settle():
    watch = DisabledWatch(CFG, own_id=1)
    _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05})
    watch.settle(1.0)
    changes = _run(watch, CFG.settle_s + CFG.declare_after_s + 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=1.0)
    assert [c[1:3] for c in changes] == [("disabled", 2)]
    assert changes[0][0] == pytest.approx(1.0 + CFG.settle_s + CFG.declare_after_s, abs=0.15)


def test_a_bay_is_watched_only_once_it_had_nothing_to_answer_for_a_while():
    """A gathering formation: a bay's ask dips below the threshold now and then, which
    does not make it watched; calm_after_s of nothing to answer does."""
    cfg = DisabledConfig()
    watch = DisabledWatch(cfg, own_id=1)
    t = 0.0
    for _ in range(20):                  # 3 s calm, 1 s asked, over and over: never armed
        _run(watch, 3, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05}, t0=t)
        assert _run(watch, 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=t + 3) == []
        t += 4
    assert watch.suspects() == []
    _run(watch, cfg.calm_after_s + 0.5, 0, lambda t: {2: 3 + 0j}, asked={2: 0.05}, t0=t)
    t += cfg.calm_after_s + 0.5
    changes = _run(watch, cfg.declare_after_s + 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=t)
    assert [c[1:3] for c in changes] == [("disabled", 2)]


def test_a_bay_seen_calm_from_one_side_is_watched_though_not_yet_judged():
    watch = DisabledWatch(CFG, own_id=1)
    for k in range(20):          # its ask on the part of its row in view is nothing; not judgeable
        watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: None}, [1, 2], (2,), asked_any={2: 0.02})
    changes = _run(watch, CFG.declare_after_s + 1, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=2.0)
    assert [c[1:3] for c in changes] == [("disabled", 2)]


def test_a_bay_off_its_place_is_told_by_the_others_fit_of_the_shape(raft):
    """The shape laid on the others seen (turned and shifted as they are) puts each bay
    at its place; one that drifted off it is that far off, whatever this boat's frame,
    and the others say nothing while they do not fit the shape themselves."""
    z = raft.shape.positions_m
    places = {b: complex(z[k]) for k, b in enumerate(raft.shape.ids)}
    turn = complex(math.cos(0.7), math.sin(0.7))
    here = places[2]
    seen = {b: turn * (p - here) for b, p in places.items() if b != 4}     # bay 4 not in view
    assert set(off_place_m(places, seen, 0.4)) == {1, 2, 3, 5, 6}
    assert max(off_place_m(places, seen, 0.4).values()) < 1e-9
    every = {b: turn * (p - here) for b, p in places.items()}            # all six in view
    drifted = {**every, 3: every[3] + turn * 1.5j}
    off = off_place_m(places, drifted, 0.4)
    assert off[3] == pytest.approx(1.5, rel=1e-9)
    # the others in their places: bay 3, farthest off, is left out of their fits
    assert set(off) == set(places) and max(v for k, v in off.items() if k != 3) < 1e-9
    # two off at once (a hull and the spare coming to its place): each still told
    two = {**drifted, 6: every[6] - turn * 1.2}
    off = off_place_m(places, two, 0.4)
    assert off[3] == pytest.approx(1.5, rel=1e-9) and off[6] == pytest.approx(1.2, rel=1e-9)
    # without the second pass, only a bay off its place alone is told
    assert set(off_place_m(places, two, 0.4, trim=False)) == set()
    assert off_place_m(places, drifted, 0.4, trim=False) == {3: pytest.approx(1.5, rel=1e-9)}
    # one off among five seen: the fit of the three left is not trusted, nothing said of the rest
    assert set(off_place_m(places, {**seen, 3: seen[3] + turn * 1.5j}, 0.4)) == {3}
    assert off_place_m(places, {b: seen[b] for b in (1, 2, 3)}, 0.4) == {}   # three bays tell nothing


def test_a_bay_off_its_place_counts_where_its_ask_is_not_known():
    assert under_own_power(0.05, None, CFG, off_place_m=1.2) is False
    assert under_own_power(0.05, None, CFG, off_place_m=0.6) is None
    # in its place among others that fit the shape: answering, whatever a partial row asks
    assert under_own_power(0.05, 0.8, CFG, off_place_m=0.2)
    assert not under_own_power(0.05, 0.8, CFG, off_place_m=0.6)
    # off its place with another (a hull and a bay that follows it): not told by that
    assert under_own_power(0.05, None, CFG, off_place_m=1.2, off_alone=False) is None
    assert under_own_power(0.3, None, CFG, off_place_m=1.2)           # moving through the water tells alone
    watch = DisabledWatch(CFG, own_id=1)
    for k in range(10):              # calm and in its place among the others: watched
        watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: None}, [1, 2], (), asked_any={2: 0.02},
                     off_place={2: 0.1})
    changes = []
    for k in range(10, 10 + int(CFG.declare_after_s * 10) + 5):
        changes += watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: None}, [1, 2], (),
                                asked_any={2: 0.02}, off_place={2: 1.5})
    assert [c[:2] for c in changes] == [("disabled", 2)]
    # off its place together with another bay (off_alone has no entry for it): not counted
    watch = DisabledWatch(CFG, own_id=1)
    for k in range(10):
        watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: None}, [1, 2], (), asked_any={2: 0.02},
                     off_place={2: 0.1})
    for k in range(10, 10 + int(CFG.declare_after_s * 30)):
        assert watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: None}, [1, 2], (), asked_any={2: 0.02},
                            off_place={2: 1.5}, off_alone={}) == []


def test_a_bay_the_others_seen_place_nowhere_waits():
    """While the bays seen do not fit the shape (off_place has no entry for it) a bay
    asked to move that does not neither counts nor breaks the time."""
    watch = DisabledWatch(CFG, own_id=1)
    for k in range(10):
        watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: 0.02}, [1, 2], (), off_place={2: 0.1})
    changes = []
    for k in range(10, 10 + int(CFG.declare_after_s * 30)):
        changes += watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: 1.0}, [1, 2], (), off_place={})
    assert changes == [] and watch.suspects() == []


def test_a_bay_is_watched_only_while_in_its_place_among_the_others_seen():
    """Calm is not enough while the bays seen do not fit the shape (a raft still
    gathering): the bay must be seen in its place among them."""
    watch = DisabledWatch(CFG, own_id=1)
    for k in range(50):
        watch.update(k / 10, {2: 3 + 0j}, 0.0, 0.0, {2: 1.0}, [1, 2], (2,), asked_any={2: 0.02},
                     off_place={})
    assert _run(watch, CFG.declare_after_s + 2, 0, lambda t: {2: 3 + 0j}, asked={2: 1.0}, t0=5.0) == []
