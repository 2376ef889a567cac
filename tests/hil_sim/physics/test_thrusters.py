"""Thruster curve, shaft dynamics, pods, generalized force and ESC PWM mapping."""
from __future__ import annotations

import math

import pytest

from hil_sim.physics import Vessel, load_boat_model, pwm_to_command
from hil_sim.physics.thrusters import (ThrusterSpec, generalized_force, shaft_setpoint_rev_s,
                                       step_pod_angle_rad, thrust_n)

SPEC = ThrusterSpec(name="t", servo_channel=1, x_m=-0.5, y_m=0.2, k_fwd=0.01, k_rev=0.006,
                    n_max_rev_s=50.0, time_constant_s=0.2)


def test_thrust_curve_is_asymmetric_k_n_abs_n():
    assert thrust_n(SPEC, 30.0) == pytest.approx(0.01 * 900)
    assert thrust_n(SPEC, -30.0) == pytest.approx(-0.006 * 900)
    assert abs(thrust_n(SPEC, -30.0)) < thrust_n(SPEC, 30.0)
    assert thrust_n(SPEC, 0.0) == 0.0


def test_command_saturates_at_n_max():
    assert shaft_setpoint_rev_s(SPEC, 2.0) == 50.0
    assert shaft_setpoint_rev_s(SPEC, -3.0) == -50.0
    assert shaft_setpoint_rev_s(SPEC, 0.5) == 25.0
    assert shaft_setpoint_rev_s(SPEC, float("nan")) == 0.0


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_shaft_first_order_63_percent_at_one_time_constant(name):
    model = load_boat_model(name)
    vessel = Vessel(model)
    tau = model.thrusters[0].time_constant_s
    dt = 0.005
    steps = round(tau / dt)
    assert math.isclose(steps * dt, tau)
    for k in range(steps):
        vessel.step(dt, [1.0, 0.0], None, k * dt)
    n_max = model.thrusters[0].n_max_rev_s
    assert vessel.thruster_rev_s[0] / n_max == pytest.approx(1.0 - math.exp(-1.0), abs=1e-9)
    assert vessel.thruster_rev_s[1] == 0.0
    for k in range(steps * 20):
        vessel.step(dt, [1.0, -1.0], None, k * dt)
    rev = vessel.thruster_rev_s
    assert rev[0] == pytest.approx(n_max, rel=1e-6)
    assert rev[1] == pytest.approx(-model.thrusters[1].n_reverse_rev_s, rel=1e-6)
    thrust = vessel.thrust_n
    assert thrust[0] == pytest.approx(model.thrusters[0].max_thrust_fwd_n, rel=1e-6)
    assert thrust[1] == pytest.approx(-model.thrusters[1].max_thrust_rev_n, rel=1e-6)
    assert abs(thrust[1]) < thrust[0]


def test_generalized_force_lever_arms():
    left = ThrusterSpec("l", 1, -0.5, -0.2, 0.01, 0.01, 50.0, 0.1)
    right = ThrusterSpec("r", 3, -0.5, 0.2, 0.01, 0.01, 50.0, 0.1)
    # more thrust on the port side turns the bow to starboard (positive yaw)
    x, y, n = generalized_force([left, right], [10.0, 4.0])
    assert (x, y) == (14.0, 0.0)
    assert n == pytest.approx(0.2 * 10.0 - 0.2 * 4.0)
    # a pod at the stern deflected to starboard pushes the stern to starboard -> bow to port
    x, y, n = generalized_force([left], [10.0], [math.radians(90)])
    assert x == pytest.approx(0.0, abs=1e-12) and y == pytest.approx(10.0)
    assert n == pytest.approx(-0.5 * 10.0)


def test_pod_angle_rate_and_angle_limits():
    pod = ThrusterSpec("p", 1, -0.5, 0.0, 0.01, 0.01, 50.0, 0.1, steerable=True,
                       max_angle_rad=math.radians(30), max_rate_radps=math.radians(60))
    a = 0.0
    a = step_pod_angle_rad(pod, a, math.radians(90), 0.1)
    assert a == pytest.approx(math.radians(6))
    for _ in range(20):
        a = step_pod_angle_rad(pod, a, math.radians(90), 0.1)
    assert a == pytest.approx(math.radians(30))
    assert step_pod_angle_rad(SPEC, 0.0, 1.0, 0.1) == 0.0   # fixed thruster never moves


def test_pwm_to_command_piecewise_about_trim():
    assert pwm_to_command(1500, 1100, 1500, 1900) == 0.0
    assert pwm_to_command(1900, 1100, 1500, 1900) == 1.0
    assert pwm_to_command(1100, 1100, 1500, 1900) == -1.0
    assert pwm_to_command(1700, 1100, 1500, 1900) == pytest.approx(0.5)
    # asymmetric trim: each side scales on its own half-range
    assert pwm_to_command(1300, 1000, 1400, 2000) == pytest.approx(-0.25)
    assert pwm_to_command(1700, 1000, 1400, 2000) == pytest.approx(0.5)
    assert pwm_to_command(2100, 1100, 1500, 1900) == 1.0        # clipped
    assert pwm_to_command(900, 1100, 1500, 1900) == -1.0
    assert pwm_to_command(0, 1100, 1500, 1900) == 0.0           # no pulse: ESC stops
    assert pwm_to_command(1700, 1100, 1500, 1900, reversed_output=True) == pytest.approx(-0.5)
    assert pwm_to_command(1520, 1100, 1500, 1900, deadband_us=25) == 0.0
    with pytest.raises(ValueError, match="min_us < trim_us < max_us"):
        pwm_to_command(1500, 1900, 1500, 1100)
