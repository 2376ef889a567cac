"""Open-loop throttle of the formation mission (onboard/control/thrust.py and the
steer_throttle output): a turn in place must not drive the boat ahead, the
throttle a straight run needs is unchanged, the heading loop's output is a yaw
moment (the thrust curve inverted), and negative throttle is sent the way
ArduPilot's MANUAL mode reads it."""
from __future__ import annotations

import dataclasses
import math

import pytest

from onboard.config import config_from_mapping
from onboard.control.output import SteerThrottleOutput, rc_command, skid_steer_open_loop
from onboard.control.own_state import AttitudeState
from onboard.control.thrust import net_thrust, thruster_command, thruster_force, yaw_thrust

BAY = dict(exponent=2.0, reverse_ratio=19.0 / 25.0)    # hil_sim/boats/bay.yaml: 25 N fwd, 19 N rev


@pytest.mark.parametrize("straight", [0.0, 0.05, 0.2, 0.45])
@pytest.mark.parametrize("demand", [-1.0, -0.6, -0.2, 0.0, 0.3, 0.8, 1.0])
def test_the_net_thrust_of_a_turn_is_the_straight_run_thrust(straight, demand):
    s, t = skid_steer_open_loop(demand, straight, **BAY)
    assert abs(s) + abs(t) <= 1.0 + 1e-12                # the mixer will not rescale
    assert math.copysign(1, s) == math.copysign(1, demand) or demand == 0
    assert net_thrust(t, s, **BAY) == pytest.approx(net_thrust(straight, 0.0, **BAY), abs=1e-9)
    if demand == 0.0:
        assert s == 0.0 and t == pytest.approx(straight)


def test_a_turn_in_place_needs_a_little_reverse_and_what_uncorrected_would_do():
    # uncorrected, full steering at zero throttle pushes ahead with 25 - 19 = 6 N
    assert net_thrust(0.0, 1.0, **BAY) == pytest.approx(1.0 - 0.76)
    s, t = skid_steer_open_loop(1.0, 0.0, **BAY)
    # zero net thrust at full yaw: the ahead thruster at sqrt(r) of full, the astern
    # one at full astern, so t = -s (1 - sqrt r) / (1 + sqrt r)
    k = (1 - math.sqrt(0.76)) / (1 + math.sqrt(0.76))
    assert t == pytest.approx(-k * s, rel=1e-9) and s == pytest.approx(1 / (1 + k), rel=1e-9)


def test_linear_symmetric_thrusters_need_no_correction():
    for demand in (0.2, 0.5, 0.7):
        s, t = skid_steer_open_loop(demand, 0.25, 1.0, 1.0)
        assert t == pytest.approx(0.25) and s == pytest.approx(min(demand, 0.75))


def _rc(**rc):
    cfg = config_from_mapping({"boat_id": 1, "mission": {"waypoints_ned_m": [[0, 0]]},
                               "control": {"rc": rc}}, "b")
    return cfg.control.rc


def test_negative_throttle_is_sent_with_mirrored_steering_for_pilot_steer_type_0():
    rc = _rc()
    assert rc.steering_flips_in_reverse is True
    ahead = rc_command(0.5, 0.2, rc)
    astern = rc_command(0.5, -0.1, rc)
    assert ahead.steering_pwm_us == 1700 and astern.steering_pwm_us == 1300
    assert astern.steering == 0.5                      # the log keeps what we meant
    plain = rc_command(0.5, -0.1, _rc(steering_flips_in_reverse=False))
    assert plain.steering_pwm_us == 1700


def test_formation_output_uses_only_attitude_and_the_feedforward():
    cfg = config_from_mapping({"boat_id": 1, "mission": {"waypoints_ned_m": [[0, 0]]}}, "b")
    out = SteerThrottleOutput(cfg.control)
    attitude = AttitudeState(heading_rad=0.3, yaw_rate_radps=0.0, time_s=1.0)
    assert not {"north_m", "vel_north_mps"} & {f.name for f in dataclasses.fields(AttitudeState)}
    straight = out.command_open_loop_speed(0.3, 1.0, attitude, 0.1)
    # feed-forward [[0, 0], [2, 0.6]]: 1 m/s -> 0.3, no heading error -> no steering
    assert straight.steering == pytest.approx(0.0) and straight.throttle == pytest.approx(0.3)
    turning = out.command_open_loop_speed(0.3 + 2.5, 0.0, attitude, 0.1)
    assert turning.steering > 0.9 and turning.throttle < 0.0
    assert turning.steering_pwm_us < 1500              # mirrored for the autopilot (negative throttle)


@pytest.mark.parametrize("straight", [-0.2, 0.0, 0.1, 0.4])
@pytest.mark.parametrize("demand", [-1.0, -0.3, -0.01, 0.0, 0.02, 0.25, 0.7])
def test_steering_gives_the_yaw_moment_asked_for(straight, demand):
    s, t = skid_steer_open_loop(demand, straight, **BAY)
    full = yaw_thrust(0.0, 1.0, **BAY)                     # a turn in place at full steering
    assert abs(s) + abs(t) <= 1.0 + 1e-12
    assert net_thrust(t, s, **BAY) == pytest.approx(net_thrust(straight, 0.0, **BAY), abs=1e-9)
    if abs(yaw_thrust(t, s, **BAY)) < abs(demand) * full - 1e-9:
        # not enough room beside that net thrust: one thruster is at its end
        assert max(abs(t + s), abs(t - s)) == pytest.approx(1.0)
    else:
        assert yaw_thrust(t, s, **BAY) == pytest.approx(demand * full, abs=1e-9)
    assert s == 0.0 if demand == 0.0 else math.copysign(1, s) == math.copysign(1, demand)


def test_each_thruster_command_inverts_its_thrust_curve():
    for force in (-0.76, -0.3, -1e-6, 0.0, 0.2, 1.0):
        c = thruster_command(force, **BAY)
        assert thruster_force(c, **BAY) == pytest.approx(force, abs=1e-12)
    assert thruster_command(5.0, **BAY) == 1.0 and thruster_command(-5.0, **BAY) == -1.0


def test_small_turns_in_place_get_the_square_root_of_the_demand():
    """Thrust ~ command^2: at zero throttle a yaw demand x needs steering of order
    sqrt(x), so a 2 % demand is about 14 % steering, where linear steering had 0.04 %
    of the moment."""
    s, t = skid_steer_open_loop(0.02, 0.0, **BAY)
    assert 0.1 < s < 0.2 and abs(net_thrust(t, s, **BAY)) < 1e-12
    assert yaw_thrust(0.0, 0.02, **BAY) / yaw_thrust(0.0, 1.0, **BAY) == pytest.approx(0.0004)
    # at cruising throttle the differential is ~4 t s already: nearly linear
    s, t = skid_steer_open_loop(0.1, 0.4, **BAY)
    assert s == pytest.approx(0.1 * yaw_thrust(0, 1, **BAY) / (4 * 0.4), rel=0.05)


@pytest.mark.parametrize("straight", [0.0, 0.05, 0.3, -0.1])
@pytest.mark.parametrize("demand", [-0.8, -0.1, 0.05, 0.5, 1.0])
def test_open_loop_pair_keeps_the_net_thrust_and_the_yaw(straight, demand):
    s, t = skid_steer_open_loop(demand, straight, **BAY)
    assert abs(s) + abs(t) <= 1.0 + 1e-12
    assert net_thrust(t, s, **BAY) == pytest.approx(net_thrust(straight, 0.0, **BAY), abs=1e-6)
    full = yaw_thrust(0.0, 1.0, **BAY)
    if abs(demand) <= 0.5:                                 # fits beside the throttle
        assert yaw_thrust(t, s, **BAY) == pytest.approx(demand * full, rel=2e-3, abs=1e-4)
