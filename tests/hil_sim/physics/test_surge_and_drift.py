"""Against physics: steady surge speed = root of the damping equation; with
the thrusters off the boat drifts at exactly the current's velocity."""
from __future__ import annotations

import math

import pytest

from hil_sim.physics import Environment, EnvironmentConfig, Vessel, load_boat_model

DT = 0.02


def analytic_surge_mps(x_u: float, x_uu: float, thrust_n: float) -> float:
    """Root of X_u u + X_uu u|u| + T = 0 with the sign of T."""
    s = 1.0 if thrust_n >= 0.0 else -1.0
    # s X_uu u^2 + X_u u + T = 0 on the branch sign(u) = s
    a, b, c = s * x_uu, x_u, thrust_n
    if a == 0.0:
        return -c / b
    disc = math.sqrt(b * b - 4.0 * a * c)
    roots = [(-b + disc) / (2 * a), (-b - disc) / (2 * a)]
    return next(r for r in roots if r * s >= 0.0)


@pytest.mark.parametrize("name", ["bay", "otter"])
@pytest.mark.parametrize("command", [0.3, 0.7, 1.0, -0.6])
def test_steady_surge_matches_damping_root(name, command):
    model = load_boat_model(name)
    hull = model.hull
    vessel = Vessel(model)
    for k in range(int(120 / DT)):
        vessel.step(DT, [command, command], None, k * DT)
    thrust = sum(vessel.thrust_n)
    expected = analytic_surge_mps(hull.X_u, hull.X_uu, thrust)
    assert vessel.surge_mps == pytest.approx(expected, rel=0.01)
    assert abs(vessel.sway_mps) < 1e-9 and abs(vessel.yaw_rate_radps) < 1e-9
    if command == 1.0:   # the design top speeds of docs/physics.md
        assert vessel.surge_mps == pytest.approx({"bay": 2.5, "otter": 3.086}[name], rel=0.01)


@pytest.mark.parametrize("name", ["bay", "otter"])
@pytest.mark.parametrize("speed,towards_deg,heading_deg", [(0.3, 270.0, 0.0), (0.5, 45.0, 120.0),
                                                           (1.0, 180.0, -60.0)])
def test_drifts_with_uniform_current(name, speed, towards_deg, heading_deg):
    model = load_boat_model(name)
    env = Environment(EnvironmentConfig(current_speed_mps=speed, current_towards_deg=towards_deg),
                      seed=3)
    # start moving and turning, to show the transient dies out
    vessel = Vessel(model, heading_rad=math.radians(heading_deg), surge_mps=1.0, sway_mps=-0.3,
                    yaw_rate_radps=0.2)
    for k in range(int(120 / DT)):
        vessel.step(DT, [0.0, 0.0], env, k * DT)
    truth = vessel.truth(120.0)
    vn = speed * math.cos(math.radians(towards_deg))
    ve = speed * math.sin(math.radians(towards_deg))
    assert abs(truth.vel_north_mps - vn) < 1e-3
    assert abs(truth.vel_east_mps - ve) < 1e-3
    assert abs(truth.yaw_rate_radps) < 1e-3


def test_moving_boat_in_current_keeps_water_speed():
    """Galilean invariance: a boat that starts drifting with a uniform current and
    then runs its thrusters moves through the water exactly as in still water;
    the ground velocity adds the current."""
    model = load_boat_model("bay")
    env = Environment(EnvironmentConfig(current_speed_mps=0.4, current_towards_deg=90.0))
    vessel = Vessel(model, sway_mps=0.4)   # heading north, drifting east with the water
    for k in range(int(90 / DT)):
        vessel.step(DT, [0.8, 0.8], env, k * DT)
    hull = model.hull
    expected = analytic_surge_mps(hull.X_u, hull.X_uu, sum(vessel.thrust_n))
    t = vessel.truth(90.0)
    assert t.vel_north_mps == pytest.approx(expected, rel=1e-3)
    assert t.vel_east_mps == pytest.approx(0.4, abs=1e-3)
    assert abs(t.heading_rad) < 1e-9
