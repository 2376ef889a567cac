"""The dock mission's lost-fix events (onboard/mission/dock_events.py), pure:
fed a GPS that stops and comes back and a guidance that stops and drives on."""
from __future__ import annotations

import pytest

from onboard.mission.dock_events import DockFixWatch

DT = 0.1


def _run(watch, ticks):
    """ticks: (now_s, last_fix_s, phase_before, phase_after, sigma_m) -> [(t, event)]."""
    out = []
    for now_s, last_fix_s, before, after, sigma in ticks:
        out += [(now_s, e.event, e.fields) for e in watch.step(now_s, last_fix_s, before, after, sigma)]
    return out


def test_a_gap_in_the_fixes_coasts_holds_past_the_bound_and_resumes_when_they_return():
    watch = DockFixWatch(1.0)
    ticks = []
    phase = "approach"
    for k in range(600):
        t = round(k * DT, 1)
        last_fix = t if t < 10.0 or t >= 40.0 else 10.0 - DT     # the fixes stop from 10 s to 40 s
        sigma = 0.1 if last_fix == t else 0.1 + 0.25 * (t - last_fix)
        after = phase
        if sigma > 2.0 and phase == "approach":
            after = "reacquire"
        elif sigma <= 1.0 and phase == "reacquire":
            after = "approach"
        ticks.append((t, last_fix, phase, after, sigma))
        phase = after
    events = _run(watch, ticks)
    assert [(t, name) for t, name, _ in events] == [
        (11.0, "position_coasting"),             # more than 1 s after the last fix at 9.9 s
        (17.6, "position_uncertain_hold"),       # sigma 0.1 + 0.25 * 7.7 > 2
        (40.0, "position_regained"),
        (40.0, "dock_resumed")]
    assert events[2][2]["lost_s"] == pytest.approx(30.1)
    assert events[3][2]["held_s"] == pytest.approx(22.4)
    assert not watch.coasting


def test_no_gps_at_all_is_not_a_lost_fix_and_a_first_rough_fix_is_not_a_hold():
    watch = DockFixWatch(1.0)
    # the GPS-off dock: search, a first far cube fix (reacquire), then the approach
    ticks = [(0.1 * k, None, "search", "search", None) for k in range(10)]
    ticks += [(1.0, None, "search", "reacquire", 1.8), (1.1, None, "reacquire", "approach", 0.9)]
    assert _run(watch, ticks) == []


def test_a_hold_without_a_gps_gap_is_reported_and_its_end_too():
    # the cube out of every camera's view with GPS off: the bound is passed all the same
    watch = DockFixWatch(1.0)
    events = _run(watch, [(5.0, None, "hold", "reacquire", 2.1), (5.1, None, "reacquire", "reacquire", 2.2),
                          (9.0, None, "reacquire", "approach", 0.5)])
    assert [name for _, name, _ in events] == ["position_uncertain_hold", "dock_resumed"]


def test_the_wait_must_be_positive():
    with pytest.raises(ValueError, match="lost_after_s"):
        DockFixWatch(0.0)
