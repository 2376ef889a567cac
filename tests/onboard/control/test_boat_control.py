"""Heading and speed controllers (paper Figure 6) and the output modes, pure."""
from __future__ import annotations

import math

import pytest

from onboard.config import config_from_mapping
from onboard.control.heading import HeadingController
from onboard.control.output import GuidedOutput, SteerThrottleOutput, rc_command, to_pwm_us
from onboard.control.own_state import OwnState
from onboard.control.speed import SpeedController, interpolate_feedforward
from onboard.angles import wrap_pi

CFG = config_from_mapping({"boat_id": 1, "mission": {"waypoints_ned_m": [[0, 0], [100, 0]]}}, "t")


def _state(heading=0.0, rate=0.0, vn=0.0, ve=0.0):
    return OwnState(0.0, 0.0, vn, ve, heading, rate, 0.0, 0.0)


def test_wrap_pi_range_and_fixed_points():
    for a in [-10.0, -math.pi, -1.0, 0.0, 1.0, math.pi, 3 * math.pi, 7.5]:
        w = wrap_pi(a)
        assert -math.pi < w <= math.pi
        assert math.isclose(math.sin(w), math.sin(a), abs_tol=1e-12)
        assert math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)
    assert wrap_pi(-math.pi) == pytest.approx(math.pi)


def test_heading_error_takes_the_short_way_across_pi():
    hc = HeadingController(CFG.control.heading)
    # Commanded 170 deg, heading -170 deg: 20 deg to port, not 340 to starboard.
    steer = hc.step(math.radians(170), math.radians(-170), 0.0, 0.1)
    assert steer < 0
    hc.reset()
    assert hc.step(math.radians(-170), math.radians(170), 0.0, 0.1) > 0


def test_heading_rate_feedback_damps_and_output_is_limited():
    hc = HeadingController(CFG.control.heading)
    assert hc.step(0.0, 0.0, 0.5, 0.1) == pytest.approx(-CFG.control.heading.kd * 0.5)
    hc.reset()
    assert hc.step(3.0, 0.0, 0.0, 0.1) == CFG.control.heading.output_limit


def test_heading_integrator_does_not_wind_up_while_saturated():
    hc = HeadingController(CFG.control.heading)
    for _ in range(500):
        hc.step(math.radians(150), 0.0, 0.0, 0.1)     # saturated for 50 s
    assert hc.integrator.value < 0.02                  # integrated only before saturating
    assert abs(hc.integrator.value) <= CFG.control.heading.integral_limit


def _nomoto_turn(target_rad, start_rad=0.0, seconds=30.0):
    """First-order Nomoto yaw model T r' + r = K delta (K = 0.6 rad/s per full
    steering, T = 0.5 s: a small twin-thruster boat), 0.1 s control steps."""
    hc = HeadingController(CFG.control.heading)
    heading, rate = start_rad, 0.0
    K, T, dt = 0.6, 0.5, 0.01
    history = []
    for step in range(int(seconds / 0.1)):
        steer = hc.step(target_rad, heading, rate, 0.1)
        for _ in range(10):
            rate += dt * (K * steer - rate) / T
            heading = wrap_pi(heading + dt * rate)
        history.append(heading)
    return history


def test_heading_loop_settles_on_a_90_degree_step_without_much_overshoot():
    history = _nomoto_turn(math.radians(90))
    assert abs(wrap_pi(history[-1] - math.radians(90))) < math.radians(1)
    overshoot = max(wrap_pi(h - math.radians(90)) for h in history)
    assert overshoot < math.radians(10)


def test_heading_loop_turns_through_south():
    history = _nomoto_turn(math.radians(-160), start_rad=math.radians(160))
    assert abs(wrap_pi(history[-1] - math.radians(-160))) < math.radians(1)
    # it went the short way: never passed through north
    assert all(abs(h) > math.radians(90) for h in history)


def test_feedforward_interpolation():
    pts = ((0.0, 0.0), (1.0, 0.3), (2.0, 0.6))
    assert interpolate_feedforward(pts, 1.5) == pytest.approx(0.45)
    assert interpolate_feedforward(pts, -1.0) == 0.0
    assert interpolate_feedforward(pts, 5.0) == 0.6


def test_speed_controller_holds_speed_against_a_drag_disturbance():
    sc = SpeedController(CFG.control.speed)
    # First-order surge: v' = (2.0*throttle*gain - v)/tau, gain lower than the map assumes
    v, tau = 0.0, 2.0
    for _ in range(600):
        thr = sc.step(1.5, v, 0.1)
        for _ in range(10):
            v += 0.01 * (0.8 * 2.0 / 0.6 * thr - v) / tau
    assert v == pytest.approx(1.5, abs=0.02)
    assert CFG.control.speed.throttle_min <= thr <= CFG.control.speed.throttle_max


def test_speed_controller_clamps_and_does_not_wind_up():
    sc = SpeedController(CFG.control.speed)
    for _ in range(1000):
        thr = sc.step(10.0, 0.0, 0.1)
    assert thr == CFG.control.speed.throttle_max
    assert sc.integrator.value <= CFG.control.speed.integral_limit


def test_pwm_mapping_and_reversal():
    rc = CFG.control.rc
    assert to_pwm_us(0.0, rc) == 1500 and to_pwm_us(1.0, rc) == 1900 and to_pwm_us(-1.0, rc) == 1100
    assert to_pwm_us(2.0, rc) == 1900
    cmd = rc_command(0.5, 0.25, rc)
    assert (cmd.steering_pwm_us, cmd.throttle_pwm_us) == (1700, 1600)
    assert (cmd.steering_channel, cmd.throttle_channel) == (1, 3)
    import dataclasses
    rev = dataclasses.replace(rc, steering_reversed=True)
    assert rc_command(0.5, 0.0, rev).steering_pwm_us == 1300
    # negative throttle: ArduPilot's PILOT_STEER_TYPE 0 mirrors steering, so we pre-mirror it
    cmd = rc_command(0.5, -0.25, rc)
    assert (cmd.steering_pwm_us, cmd.throttle_pwm_us) == (1300, 1400)
    plain = dataclasses.replace(rc, steering_flips_in_reverse=False)
    assert rc_command(0.5, -0.25, plain).steering_pwm_us == 1700


def test_steer_throttle_output_neutral_and_release():
    out = SteerThrottleOutput(CFG.control)
    cmd = out.command(math.radians(30), 1.5, _state(), 0.1)
    assert cmd.steering > 0 and cmd.throttle > 0 and not cmd.released
    n = out.neutral()
    assert (n.steering_pwm_us, n.throttle_pwm_us) == (1500, 1500)
    assert out.heading.integrator.value == 0.0
    assert out.release().released


def test_guided_output_is_the_velocity_vector_along_the_heading():
    out = GuidedOutput(CFG.control)
    cmd = out.command(math.radians(90), 2.0, _state(), 0.1)
    assert cmd.vel_north_mps == pytest.approx(0.0, abs=1e-12)
    assert cmd.vel_east_mps == pytest.approx(2.0)
    cmd = out.command(math.radians(-135), 1.0, _state(), 0.1)
    assert cmd.vel_north_mps == pytest.approx(-math.sqrt(0.5))
    assert cmd.vel_east_mps == pytest.approx(-math.sqrt(0.5))
    assert (out.neutral().vel_north_mps, out.neutral().vel_east_mps) == (0.0, 0.0)


def test_own_state_surge_is_velocity_along_the_bow():
    s = _state(heading=math.radians(90), vn=0.3, ve=1.5)
    assert s.surge_over_ground_mps == pytest.approx(1.5)
    assert s.speed_over_ground_mps == pytest.approx(math.hypot(0.3, 1.5))


# ---------------------------------------------------------------- the surge model

from onboard.control.speed import SurgeModel  # noqa: E402

BAY_C1, BAY_C2 = 4.0 / 22.0, 6.4 / 22.0       # hil_sim/boats/bay.yaml: X_u, X_uu over m - X_udot


def test_surge_model_drag_and_its_inverse():
    m = SurgeModel(BAY_C1, BAY_C2, 0.5, 1.5)
    for v in (-2.0, -0.3, 0.0, 0.05, 1.0, 2.5):
        assert m.speed_for_drag(m.drag(v)) == pytest.approx(v, abs=1e-12)
        assert math.copysign(1, m.drag(v)) == math.copysign(1, v) or v == 0
    linear = SurgeModel(0.2, 0.0, 0.5, 1.5)
    assert linear.speed_for_drag(0.1) == pytest.approx(0.5)
    for bad in ((0.0, 0.0, 0.5, 1.5), (-0.1, 0.2, 0.5, 1.5), (0.1, 0.2, -1.0, 1.5), (0.1, 0.2, 0.5, 0.0)):
        with pytest.raises(ValueError, match="surge model"):
            SurgeModel(*bad)


def test_surge_model_follows_with_its_time_constant_and_brakes_astern():
    m = SurgeModel(BAY_C1, BAY_C2, 0.5, 1.5)
    demands, speeds = [], []
    for _ in range(10):                                 # 1 s towards 0.5 m/s from rest
        w = m.demand(0.5, 0.1)
        m.advance(w, 0.1)
        demands.append(w)
        speeds.append(m.speed_mps)
    assert demands[0] > 1.0                             # a hard start: far above the target
    assert speeds[4] == pytest.approx(0.5 * (1 - math.exp(-1)), abs=0.05)   # ~63 % after tau
    assert speeds[-1] == pytest.approx(0.5 * (1 - math.exp(-2)), abs=0.03)   # ~86 % after 2 tau
    for _ in range(100):
        m.advance(m.demand(0.5, 0.1), 0.1)
    assert m.demand(0.5, 0.1) == pytest.approx(0.5, abs=1e-6)   # steady: the map's own point
    brake = m.demand(0.0, 0.1)
    assert brake < 0.0                                  # reverse thrust to stop
    for _ in range(20):
        m.advance(m.demand(0.0, 0.1), 0.1)
    assert abs(m.speed_mps) < 0.01                      # stopped within 2 s
    coast = SurgeModel(BAY_C1, BAY_C2, 0.5, 1.5)
    coast.reset(0.5)
    coast.advance(0.0, 2.0)                             # drag alone over the same 2 s
    assert coast.speed_mps > 0.25
    limited = SurgeModel(BAY_C1, BAY_C2, 0.0, 0.3)
    assert limited.demand(2.0, 0.1) == 0.3 and limited.demand(-2.0, 0.1) == -0.3


def test_surge_model_integration_is_stable_for_long_steps():
    m = SurgeModel(BAY_C1, BAY_C2, 0.5, 1.5)
    m.reset(1.0)
    m.advance(0.0, 1000.0)
    assert 0.0 <= m.speed_mps < 1e-6
    m.advance(0.8, 1000.0)
    assert m.speed_mps == pytest.approx(0.8, abs=1e-6)
