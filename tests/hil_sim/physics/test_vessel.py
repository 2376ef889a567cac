"""Vessel integration: frames, truth, energy, determinism, pods, bad calls."""
from __future__ import annotations

import math
import textwrap

import pytest

from hil_sim.physics import Environment, EnvironmentConfig, Vessel, load_boat_model
from hil_sim.physics.hull import boat_model_from_mapping
from hil_sim.physics.manoeuvres import skid_steer_commands
from hil_sim.truth import VehicleTruth

import yaml

DT = 0.02
FULL_ENV = EnvironmentConfig(current_speed_mps=0.3, current_towards_deg=270.0, current_shear_1ps=0.002,
                             wind_speed_mps=5.0, wind_from_deg=90.0, gust_std_mps=1.0,
                             gust_time_constant_s=4.0, wave_hs_m=0.25, wave_tp_s=2.5,
                             wave_from_deg=120.0)


def kinetic_energy(model, vessel) -> float:
    h = model.hull
    u, v, r = vessel.nu
    m11 = h.mass_kg - h.X_udot
    m22 = h.mass_kg - h.Y_vdot
    m23 = h.mass_kg * h.x_g_m - h.Y_rdot
    m33 = h.Iz_kgm2 - h.N_rdot
    return 0.5 * (m11 * u * u + m22 * v * v + 2.0 * m23 * v * r + m33 * r * r)


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_energy_only_decreases_when_coasting(name):
    """Coriolis matrices do no work and damping only dissipates (Fossen 2021,
    passivity of the maneuvering model), so a coasting boat loses energy."""
    model = load_boat_model(name)
    vessel = Vessel(model, surge_mps=2.0, sway_mps=0.5, yaw_rate_radps=0.8)
    e_prev = kinetic_energy(model, vessel)
    for k in range(2000):
        vessel.step(DT, [0.0, 0.0], None, k * DT)
        e = kinetic_energy(model, vessel)
        assert e <= e_prev + 1e-9
        e_prev = e
    assert e_prev < 1e-3


def test_truth_frames_and_heading_wrap():
    model = load_boat_model("bay")
    vessel = Vessel(model, north_m=5.0, east_m=-3.0, heading_rad=math.radians(179.0))
    turn = skid_steer_commands(model, 0.5, 0.3)       # starboard turn: heading grows past 180
    for k in range(int(3 / DT)):
        vessel.step(DT, turn, None, k * DT)
    t = vessel.truth(3.0)
    assert isinstance(t, VehicleTruth) and t.time_s == 3.0
    assert -math.pi < t.heading_rad <= math.pi
    assert t.heading_rad < 0.0      # wrapped from +179 deg through 180
    c, s = math.cos(t.heading_rad), math.sin(t.heading_rad)
    assert t.vel_north_mps == pytest.approx(t.surge_mps * c - t.sway_mps * s)
    assert t.vel_east_mps == pytest.approx(t.surge_mps * s + t.sway_mps * c)
    assert Vessel(model, heading_rad=-math.pi).heading_rad == math.pi


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_accelerometer_reads_centripetal_in_steady_turn(name):
    model = load_boat_model(name)
    vessel = Vessel(model)
    turn = skid_steer_commands(model, 0.6, 0.4)
    for k in range(int(60 / DT)):
        vessel.step(DT, turn, None, k * DT)
    u, v, r = vessel.nu
    t = vessel.truth(60.0)
    # steady: nu_dot = 0, so the specific force is omega x v
    assert t.accel_body_x_mps2 == pytest.approx(-r * v, rel=1e-3, abs=1e-6)
    assert t.accel_body_y_mps2 == pytest.approx(r * u, rel=1e-3)
    assert t.accel_body_y_mps2 > 0.0   # starboard turn pulls to starboard


def test_accelerometer_reads_surge_acceleration():
    model = load_boat_model("bay")
    vessel = Vessel(model)
    for k in range(10):
        u0 = vessel.surge_mps
        vessel.step(DT, [1.0, 1.0], None, k * DT)
        assert vessel.truth(0).accel_body_x_mps2 == pytest.approx((vessel.surge_mps - u0) / DT)
        assert vessel.truth(0).accel_body_y_mps2 == 0.0
    assert Vessel(model).truth(0.0).accel_body_x_mps2 == 0.0


def test_same_seed_same_run_even_with_boats_sharing_the_environment():
    model = load_boat_model("bay")

    def run(interleave: bool):
        env = Environment(FULL_ENV, seed=11)
        a = Vessel(model)
        b = Vessel(model, north_m=10.0)
        for k in range(1500):
            t = k * DT
            a.step(DT, [0.7, 0.5], env, t)
            if interleave:
                b.step(DT, [0.3, 0.3], env, t)
        return a.truth(30.0)

    assert run(False) == run(True)
    other = Vessel(model)
    env = Environment(FULL_ENV, seed=12)
    for k in range(1500):
        other.step(DT, [0.7, 0.5], env, k * DT)
    assert other.truth(30.0) != run(False)


POD_BOAT = textwrap.dedent("""\
    name: pod
    hull:
      length_m: 1.2
      beam_m: 0.5
      draft_m: 0.07
      mass_kg: 20.0
      Iz_kgm2: 1.8
      added_mass: {X_udot: -2.0, Y_vdot: -10.0, N_rdot: -1.2}
      linear_damping: {X_u: -4.0, Y_v: -30.0, N_r: -3.0}
      quadratic_damping: {X_uu: -6.4, N_rr: -3.0, Y_uv: -20.0, Y_ur: 9.0, N_uv: 9.0, N_ur: -4.0}
      crossflow: {cd_2d: 0.6}
    thrusters:
      - {name: pod, servo_channel: 1, x_m: -0.5, y_m: 0.0, k_fwd: 0.01, k_rev: 0.008,
         n_max_rev_s: 50, time_constant_s: 0.1, pod: {max_angle_deg: 35, max_rate_deg_s: 90}}
    """)


def test_steerable_pod_turns_the_boat_with_rate_limit():
    model = boat_model_from_mapping(yaml.safe_load(POD_BOAT), "pod.yaml")
    vessel = Vessel(model)
    vessel.step(DT, [1.0], None, 0.0, pod_angles_rad=[math.radians(60)])
    assert vessel.pod_angles_rad[0] == pytest.approx(math.radians(90) * DT)
    for k in range(1, int(20 / DT)):
        vessel.step(DT, [1.0], None, k * DT, pod_angles_rad=[math.radians(60)])
    assert vessel.pod_angles_rad[0] == pytest.approx(math.radians(35))    # angle limit
    # stern pod pushing to starboard swings the bow to port
    assert vessel.yaw_rate_radps < -0.05
    assert vessel.surge_mps > 0.5


def test_bad_calls_are_clear_errors():
    model = load_boat_model("bay")
    vessel = Vessel(model)
    with pytest.raises(ValueError, match="2 thrusters, got 1 commands"):
        vessel.step(DT, [0.5], None, 0.0)
    with pytest.raises(ValueError, match="dt_s must be > 0"):
        vessel.step(0.0, [0.5, 0.5], None, 0.0)
    with pytest.raises(ValueError, match="must have 2 entries"):
        Vessel(model, rev_s=[1.0])
    vessel.step(DT, [float("nan"), 2.0], None, 0.0)     # NaN stops, 2 clips to 1
    assert vessel.thruster_rev_s[0] == 0.0 and vessel.thruster_rev_s[1] > 0.0
