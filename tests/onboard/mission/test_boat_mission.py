"""Waypoint mission and ILOS guidance on a kinematic boat, pure."""
from __future__ import annotations

import dataclasses
import math

import pytest

from onboard.config import config_from_mapping
from onboard.control.own_state import OwnState
from onboard.mission.geometry import path_frame_errors
from onboard.mission.los import IntegralLos
from onboard.mission.waypoint_guidance import WaypointGuidance, build_legs


def _cfg(**mission):
    base = {"waypoints_ned_m": [[0, 0], [200, 0]], "speed_mps": 1.5}
    base.update(mission)
    return config_from_mapping({"boat_id": 1, "mission": base}, "t").mission


def _state(n, e, heading, vn=0.0, ve=0.0, t=0.0):
    return OwnState(n, e, vn, ve, heading, 0.0, t, t)


def run_kinematic(mission, start=(0.0, 0.0, 0.0), current_ne=(0.0, 0.0), seconds=200.0,
                  heading_tau_s=1.0, max_rate_radps=0.5, dt=0.1):
    """Boat that holds the commanded speed through the water and turns its
    heading towards the command with a first-order lag and a rate limit, pushed
    by a steady current. Returns the list of (t, n, e, status)."""
    n, e, psi = start
    out = []
    for k in range(int(seconds / dt)):
        st = mission.step(_state(n, e, psi), dt)
        speed = st.speed_cmd_mps if st.active else 0.0
        if st.active:
            err = math.atan2(math.sin(st.heading_cmd_rad - psi), math.cos(st.heading_cmd_rad - psi))
            rate = max(-max_rate_radps, min(max_rate_radps, err / heading_tau_s))
            psi += rate * dt
        n += (speed * math.cos(psi) + current_ne[0]) * dt
        e += (speed * math.sin(psi) + current_ne[1]) * dt
        out.append((k * dt, n, e, st))
    return out


def test_path_frame_errors_sign_convention():
    # Path north from the origin: a point east of it is to starboard (+).
    assert path_frame_errors((0, 0), 0.0, (5, 2)) == pytest.approx((5, 2))
    # Path east: a point south of it is to starboard.
    along, cross = path_frame_errors((0, 0), math.pi / 2, (-2, 5))
    assert (along, cross) == pytest.approx((5, 2))


def test_los_points_back_to_the_line():
    los = IntegralLos(_cfg().guidance)
    # 6 m to starboard of a north-going line, lookahead 6 m: 45 deg to port.
    assert los.step(6.0, 0.0, 0.1) == pytest.approx(-math.pi / 4, abs=0.02)
    los.reset()
    assert los.step(-6.0, 0.0, 0.1) == pytest.approx(math.pi / 4, abs=0.02)


def test_los_heading_wraps_for_a_southbound_path():
    los = IntegralLos(dataclasses.replace(_cfg().guidance, integral_gain=0.0))
    cmd = los.step(-1.0, math.pi, 0.1)     # to port of a southbound line: turn to starboard -> west of south
    assert -math.pi < cmd <= math.pi
    assert cmd == pytest.approx(-math.pi + math.atan(1 / 6.0))


def test_converges_onto_the_line_from_an_offset_start():
    cfg = _cfg(start_from_current_position=False)
    trace = run_kinematic(WaypointGuidance(cfg), start=(0.0, 20.0, math.radians(90)), seconds=120)
    # Linearised ILOS + LOS has its slow mode at -U/(2*Delta) = -0.125 1/s at best
    # (critical sigma = U/4), so a 20 m offset takes about a minute to vanish.
    late = [abs(st.cross_track_m) for t, n, e, st in trace if 80 < t < 120]
    assert max(late) < 0.1
    assert abs(trace[-1][3].cross_track_m) < 0.03


@pytest.mark.parametrize("sigma, expect_small", [(0.3, True), (0.0, False)])
def test_integral_los_cancels_a_steady_cross_current(sigma, expect_small):
    """0.3 m/s current across a 1.5 m/s track. Plain LOS settles where
    sin(atan(e/Delta)) = Vc/U, i.e. e = 6 m * tan(asin(0.2)) = 1.22 m off the line;
    ILOS learns the crab angle and brings the error to zero."""
    cfg = _cfg(guidance={"integral_gain": sigma}, start_from_current_position=False)
    trace = run_kinematic(WaypointGuidance(cfg), current_ne=(0.0, 0.3), seconds=130)
    late = [st.cross_track_m for t, n, e, st in trace if 60 < t < 130]
    rms = math.sqrt(sum(x * x for x in late) / len(late))
    if expect_small:
        assert rms < 0.05
    else:
        assert rms == pytest.approx(6.0 * math.tan(math.asin(0.3 / 1.5)), rel=0.05)


def test_multi_leg_route_and_end_of_mission():
    cfg = _cfg(waypoints_ned_m=[[30, 0], [30, 30], [0, 30]], at_end="stop")
    mission = WaypointGuidance(cfg)
    trace = run_kinematic(mission, start=(0.0, 0.0, 0.0), seconds=150)
    legs_seen = [st.leg_index for *_, st in trace]
    assert sorted(set(legs_seen)) == [0, 1, 2]        # start->wp0, wp0->wp1, wp1->wp2
    assert legs_seen == sorted(legs_seen)             # legs only advance
    done = [i for i, (*_, st) in enumerate(trace) if st.complete]
    assert done, "mission never completed"
    t, n, e, st = trace[done[0]]
    assert math.hypot(n - 0, e - 30) <= cfg.guidance.acceptance_radius_m + 0.2
    assert all(not s.active and s.phase == "stopped" for *_, s in trace[done[0]:])


def test_hold_drives_back_when_drifted_out_of_the_radius():
    cfg = _cfg(waypoints_ned_m=[[20, 0]], at_end="hold")
    mission = WaypointGuidance(cfg)
    # Current pushes the boat 0.2 m/s east: it must keep coming back.
    trace = run_kinematic(mission, start=(0.0, 0.0, 0.0), current_ne=(0.0, 0.2), seconds=200)
    done = next(i for i, (*_, st) in enumerate(trace) if st.complete)
    after = trace[done + 100:]
    assert any(st.active for *_, st in after) and any(not st.active for *_, st in after)
    assert max(math.hypot(n - 20, e) for _, n, e, _ in after) < cfg.guidance.acceptance_radius_m + 0.5


def test_build_legs_skips_degenerate_start():
    assert build_legs((0.5, 0.0), ((0.0, 0.0), (10.0, 0.0)), 3.0) == [((0.0, 0.0), (10.0, 0.0))]
    assert build_legs((-10.0, 0.0), ((0.0, 0.0), (10.0, 0.0)), 3.0)[0] == ((-10.0, 0.0), (0.0, 0.0))
    assert build_legs(None, ((0.0, 0.0), (0.0, 0.0), (5.0, 0.0)), 1.0) == [((0.0, 0.0), (5.0, 0.0))]


def test_single_waypoint_already_reached_completes_immediately():
    mission = WaypointGuidance(_cfg(waypoints_ned_m=[[1, 0]]))
    st = mission.step(_state(0.0, 0.0, 0.0), 0.1)
    assert st.complete and st.phase == "hold" and not st.active


def test_resume_leg_finds_the_leg_the_boat_stands_alongside():
    from onboard.mission.waypoint_guidance import resume_leg
    path = ((0.0, 0.0), (50.0, 0.0), (50.0, 50.0), (50.0, 50.0), (0.0, 50.0))
    assert resume_leg((20.0, 2.0), path, 10.0) == 0
    assert resume_leg((48.0, 30.0), path, 10.0) == 1
    assert resume_leg((20.0, 47.0), path, 10.0) == 3              # a zero-length leg is skipped
    assert resume_leg((-5.0, 0.0), path, 10.0) is None           # behind the first waypoint
    assert resume_leg((20.0, 25.0), path, 10.0) is None          # off every leg
    assert resume_leg((45.0, 5.0), path, 10.0) == 0              # nearest of two: 5 m from leg 0, 5 m from 1


def test_a_restarted_boat_mid_leg_goes_on_and_does_not_turn_back():
    """Killed 22 m down the second leg and restarted: the mission follows the second
    leg on from there; it neither drives back to waypoint 0 nor turns round."""
    cfg = _cfg(waypoints_ned_m=[[0, 0], [60, 0], [60, 100]])
    guidance = WaypointGuidance(cfg)
    first = guidance.step(_state(60.5, 22.0, math.pi / 2), 0.1)
    assert guidance.resumed_leg == 1 and first.leg_count == 1
    track = run_kinematic(guidance, start=(60.5, 22.0, math.pi / 2), seconds=80.0)
    easts = [e for _, _, e, _ in track]
    assert min(easts) >= 21.0                                    # never went back along the leg
    assert track[-1][3].complete
    fresh = WaypointGuidance(_cfg(waypoints_ned_m=[[0, 0], [60, 0], [60, 100]], resume_cross_track_m=0))
    assert fresh.step(_state(60.5, 22.0, math.pi / 2), 0.1).leg_count == 3   # 0: back to waypoint 0 first


def test_a_boat_at_the_first_waypoint_starts_afresh():
    guidance = WaypointGuidance(_cfg())
    guidance.step(_state(0.12, 0.01, 0.0), 0.1)        # inside waypoint 0's radius, just down the leg
    assert guidance.resumed_leg is None and guidance.legs == [((0.0, 0.0), (200.0, 0.0))]
