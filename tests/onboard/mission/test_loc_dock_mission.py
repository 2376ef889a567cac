"""The dock mission (onboard/mission/dock.py), pure: its phases, and its hold
against a current on a kinematic boat (heading and speed lags, no sway), with
the estimate = truth. The closed loop with the camera, the EKF and the
simulator is tests/onboard/test_boat_dock_e2e.py."""
from __future__ import annotations

import math

import pytest

from onboard.control.own_state import AttitudeState, OwnState
from onboard.mission.dock_guidance import CubePose, DockConfig, DockGuidance, standoff_point_ned

CUBE = CubePose(0.0, 0.0, math.pi)            # tag 0 looks south
CURRENT = (0.2 * math.cos(math.radians(100)), 0.2 * math.sin(math.radians(100)))
DT = 0.1


def _mission(**kw) -> DockGuidance:
    return DockGuidance(DockConfig(**{"standoff_cube_m": (5.0, 0.0), "cube": CUBE, "hold_s": 30.0, **kw}))


def _state(n, e, h, t=0.0) -> OwnState:
    return OwnState(n, e, 0.0, 0.0, h, 0.0, t, t)


def _att(h, t=0.0) -> AttitudeState:
    return AttitudeState(h, 0.0, t)


def test_standoff_point_is_in_front_of_tag_0():
    assert standoff_point_ned(CUBE, (5.0, 0.0)) == pytest.approx((-5.0, 0.0))
    # y is to the right of the face, looking out of it: the cube's starboard (west here)
    assert standoff_point_ned(CUBE, (5.0, 2.0)) == pytest.approx((-5.0, -2.0))
    assert standoff_point_ned(CubePose(10.0, 20.0, math.pi / 2), (3.0, 1.0)) == pytest.approx((9.0, 23.0))


def test_search_turns_in_place_at_the_sweep_rate_until_a_fix():
    m = _mission()
    heading = 1.0
    cmds = []
    for k in range(20):
        s = m.step(k * DT, _att(heading), None, None, None, DT)
        assert s.phase == "search" and s.speed_cmd_mps == 0.0 and s.active
        cmds.append(s.heading_cmd_rad)
    steps = [math.remainder(b - a, math.tau) for a, b in zip(cmds, cmds[1:])]
    assert steps == pytest.approx([0.25 * DT] * 19)
    # a first rough fix stops the sweep and looks where the cube should be
    s = m.step(2.0, _att(heading), _state(-30.0, 10.0, heading), 1.5, None, DT)
    assert s.phase == "reacquire" and s.speed_cmd_mps == 0.0
    assert s.heading_cmd_rad == pytest.approx(math.atan2(-10.0, 30.0))
    # a good one starts the approach, towards the stand-off point
    s = m.step(2.1, _att(heading), _state(-30.0, 10.0, heading), 0.3, None, DT)
    assert s.phase == "approach" and s.distance_m == pytest.approx(math.hypot(25.0, 10.0))


def test_heading_commands_go_out_in_the_autopilots_frame_and_are_slewed():
    m = _mission()
    m.step(0.0, _att(0.0), _state(-30.0, 10.0, 0.0), 0.2, None, DT)
    wanted = math.atan2(-10.0, 25.0)
    # the compass reads 0.3 rad more than the estimate: the command carries the same offset
    cmd = [m.step(k * DT, _att(0.3), _state(-30.0, 10.0, 0.0), 0.2, None, DT).heading_cmd_rad
           for k in range(1, 40)]
    assert cmd[0] == pytest.approx(0.3 - 2 * 0.4 * DT)              # slewed at 0.4 rad/s (2nd tick)
    assert cmd[-1] == pytest.approx(0.3 + wanted)


def _simulate(m: DockGuidance, start, heading, seconds, current=CURRENT, compass_offset=0.0):
    """Kinematic boat: heading lag 0.7 s (<= 1 rad/s), water speed lag 2.5 s, no sway."""
    n, e = start
    u = 0.0
    track = []
    t = 0.0
    for k in range(int(seconds / DT)):
        t = k * DT
        s = m.step(t, _att(heading + compass_offset, t), _state(n, e, heading, t), 0.03, None, DT)
        target = s.heading_cmd_rad - compass_offset
        rate = max(-1.0, min(1.0, math.remainder(target - heading, math.tau) / 0.7))
        for _ in range(5):
            heading += rate * DT / 5
            u += (s.speed_cmd_mps - u) / 2.5 * DT / 5
            n += (u * math.cos(heading) + current[0]) * DT / 5
            e += (u * math.sin(heading) + current[1]) * DT / 5
        track.append((t, n, e, heading, s))
    return track


def test_holds_the_point_against_the_current_and_completes():
    m = _mission()
    track = _simulate(m, (-20.0, 12.0), 0.5, 200.0, compass_offset=0.4)
    phases = [s.phase for *_, s in track]
    assert phases[0] == "approach" and "hold" in phases
    first_hold = phases.index("hold")
    assert all(p == "hold" for p in phases[first_hold:])           # never thrown out again
    target = m.target_ne
    last = [math.hypot(n - target[0], e - target[1]) for _, n, e, _, _ in track[-600:]]
    assert math.sqrt(sum(d * d for d in last) / len(last)) < 0.05
    assert track[-1][4].complete
    # weathervaning: the bow points into the current
    upstream = math.atan2(-CURRENT[1], -CURRENT[0])
    assert abs(math.remainder(track[-1][3] - upstream, math.tau)) < math.radians(10)
    assert track[-1][4].hold_time_s >= 30.0


def test_up_stream_of_the_point_it_drifts_back_bow_up_rather_than_turning_round():
    m = _mission()
    track = _simulate(m, (-20.0, 12.0), 0.5, 150.0)
    t, n, e, heading, status = track[-1]
    assert status.phase == "hold"
    # put the boat 0.8 m up-stream of the point: the wanted velocity is down-stream
    up = (-CURRENT[0] / 0.2, -CURRENT[1] / 0.2)
    s = m.step(t + DT, _att(heading), _state(m.target_ne[0] + 0.8 * up[0], m.target_ne[1] + 0.8 * up[1],
                                             heading), 0.03, None, DT)
    assert s.speed_cmd_mps == 0.0
    assert abs(math.remainder(s.heading_cmd_rad - heading, math.tau)) < 0.05     # no turn round


def test_a_stale_estimate_stops_and_looks_for_the_cube_and_no_estimate_searches():
    m = _mission()
    m.step(0.0, _att(0.0), _state(-8.0, 2.0, 0.0), 0.1, None, DT)
    s = m.step(0.1, _att(0.0), _state(-8.0, 2.0, 0.0), 1.5, None, DT)
    assert s.phase == "approach"                                   # between the two sigmas: keep going
    s = m.step(0.2, _att(0.0), _state(-8.0, 2.0, 0.0), 2.5, None, DT)
    assert s.phase == "reacquire" and s.speed_cmd_mps == 0.0
    assert s.heading_cmd_rad == pytest.approx(math.atan2(-2.0, 8.0))
    s = m.step(0.3, _att(0.0), None, None, None, DT)
    assert s.phase == "search"


@pytest.mark.parametrize("kw, name", [
    ({"hold_s": -1.0}, "hold_s"), ({"lost_sigma_m": 0.5}, "lost_sigma_m"),
    ({"max_turn_rate_radps": 0.0}, "max_turn_rate_radps"), ({"use_current_estimate": 1}, "use_current_estimate")])
def test_bad_config_names_the_field(kw, name):
    with pytest.raises(ValueError, match=name):
        _mission(**kw)
