"""Environment: current field, wind and gusts, waves; seeded and deterministic."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hil_sim.physics import EddyConfig, Environment, EnvironmentConfig, Vessel, load_boat_model
from hil_sim.physics.environment import (EnvironmentConfigError, environment_config_from_mapping,
                                         jonswap_spectrum)

DT = 0.02


def test_uniform_current_direction_is_towards():
    env = Environment(EnvironmentConfig(current_speed_mps=0.3, current_towards_deg=270.0))
    vn, ve = env.current_ned(12.0, -40.0)
    assert vn == pytest.approx(0.0, abs=1e-12) and ve == pytest.approx(-0.3)


def test_current_field_gradient_matches_finite_differences_and_eddy_is_divergence_free():
    cfg = EnvironmentConfig(current_speed_mps=0.4, current_towards_deg=30.0, current_shear_1ps=0.01,
                            current_shear_origin_ned_m=(5.0, -3.0),
                            eddies=(EddyConfig(20.0, 10.0, 8.0, 0.5),))
    env = Environment(cfg)
    h = 1e-5
    for n, e in [(0.0, 0.0), (25.0, 14.0), (12.0, 3.0), (-30.0, 60.0)]:
        vn, ve, gnn, gne, gen, gee = env.current_ned_and_gradient(n, e)
        fd = [(env.current_ned(n + h, e)[0] - env.current_ned(n - h, e)[0]) / (2 * h),
              (env.current_ned(n, e + h)[0] - env.current_ned(n, e - h)[0]) / (2 * h),
              (env.current_ned(n + h, e)[1] - env.current_ned(n - h, e)[1]) / (2 * h),
              (env.current_ned(n, e + h)[1] - env.current_ned(n, e - h)[1]) / (2 * h)]
        assert [gnn, gne, gen, gee] == pytest.approx(fd, abs=1e-7)
        assert gnn + gee == pytest.approx(0.0, abs=1e-12)
    # eddy: peak tangential speed at its radius, clockwise seen from above
    eddy_only = Environment(EnvironmentConfig(eddies=(EddyConfig(0.0, 0.0, 8.0, 0.5),)))
    vn, ve = eddy_only.current_ned(8.0, 0.0)          # north of the centre -> flows east
    assert vn == pytest.approx(0.0, abs=1e-12) and ve == pytest.approx(0.5)
    # shear: along-flow speed grows to the right of the flow direction
    shear = Environment(EnvironmentConfig(current_speed_mps=0.2, current_towards_deg=0.0,
                                          current_shear_1ps=0.01))
    assert shear.current_ned(0.0, 10.0) == pytest.approx((0.3, 0.0))
    assert shear.current_ned(50.0, -10.0) == pytest.approx((0.1, 0.0))


@pytest.mark.parametrize("name", ["bay", "otter"])
@pytest.mark.parametrize("heading_deg", [0.0, 45.0, 90.0, 200.0])
def test_wind_alone_pushes_downwind(name, heading_deg):
    model = load_boat_model(name)
    # wind FROM the east blows the boat west
    env = Environment(EnvironmentConfig(wind_speed_mps=8.0, wind_from_deg=90.0))
    vessel = Vessel(model, heading_rad=math.radians(heading_deg))
    fx, fy, _ = env.wind_force(model.hull, 0.0, vessel.heading_rad, 0.0, 0.0)
    c, s = math.cos(vessel.heading_rad), math.sin(vessel.heading_rad)
    force_east = fx * s + fy * c
    assert force_east < 0.0
    for k in range(int(30 / DT)):
        vessel.step(DT, [0.0, 0.0], env, k * DT)
    assert vessel.east_m < -1.0
    assert vessel.truth(30.0).vel_east_mps < 0.0


def test_wind_force_is_relative_wind():
    model = load_boat_model("bay")
    env = Environment(EnvironmentConfig(wind_speed_mps=3.0, wind_from_deg=0.0))
    # heading north into a 3 m/s headwind at 3 m/s ground speed: 6 m/s apparent
    fx_moving, fy, _ = env.wind_force(model.hull, 0.0, 0.0, 3.0, 0.0)
    fx_still, _, _ = env.wind_force(model.hull, 0.0, 0.0, 0.0, 0.0)
    assert fx_moving == pytest.approx(4.0 * fx_still) and fx_still < 0.0
    assert fy == pytest.approx(0.0, abs=1e-12)
    # running downwind at wind speed: no apparent wind, no force
    assert env.wind_force(model.hull, 0.0, math.pi, 3.0, 0.0) == (0.0, 0.0, 0.0)


def test_gusts_are_seeded_stationary_gauss_markov_and_query_independent():
    cfg = EnvironmentConfig(wind_speed_mps=10.0, wind_from_deg=0.0, gust_std_mps=1.5,
                            gust_time_constant_s=4.0)
    a = Environment(cfg, seed=7)
    b = Environment(cfg, seed=7)
    c = Environment(cfg, seed=8)
    times = np.arange(0.0, 4000.0, DT)
    sa = np.array([a.wind_speed_from(t)[0] for t in times])
    # b is queried only every 5th step and backwards once: same values
    sb = np.array([b.wind_speed_from(t)[0] for t in times[::5]])
    assert np.array_equal(sa[::5], sb)
    assert b.wind_speed_from(1.0)[0] == sa[50]
    sc = np.array([c.wind_speed_from(t)[0] for t in times[:1000]])
    assert not np.array_equal(sa[:1000], sc)
    g = sa - 10.0
    assert abs(g.mean()) < 0.2
    assert g.std() == pytest.approx(1.5, rel=0.15)
    lag = round(4.0 / DT)
    rho = np.corrcoef(g[:-lag], g[lag:])[0, 1]
    assert rho == pytest.approx(math.exp(-1.0), abs=0.1)
    assert a.wind_speed_from(3.0)[1] == pytest.approx(0.0)   # from north, no direction gusts


def test_jonswap_spectrum_integrates_to_hs():
    w = np.linspace(0.05, 30.0, 200_000)
    for gamma in (1.0, 3.3):
        m0 = np.trapezoid(jonswap_spectrum(w, 0.5, 3.0, gamma), w)
        assert 4.0 * math.sqrt(m0) == pytest.approx(0.5, rel=0.02)


def wave_series(seed: int, name: str = "bay") -> np.ndarray:
    model = load_boat_model(name)
    env = Environment(EnvironmentConfig(wave_hs_m=0.3, wave_tp_s=2.5, wave_from_deg=120.0), seed=seed)
    bound = env.bind(model.hull)
    return np.array([bound.wave_force(t, 3.0, -2.0, 0.4) for t in np.arange(0.0, 3000.0, 0.05)])


def test_wave_forces_zero_mean_seeded_and_sized():
    f1 = wave_series(5)
    f2 = wave_series(5)
    f3 = wave_series(6)
    assert np.array_equal(f1, f2)
    assert not np.allclose(f1, f3)
    std = f1.std(axis=0)
    assert np.all(std > 0.0)
    assert np.all(np.abs(f1.mean(axis=0)) < 0.05 * std)
    # order of magnitude: (m - Y_vdot) x surface acceleration ~ 30 kg x 0.5 m/s^2
    assert 1.0 < std[1] < 60.0


def test_wave_elevation_has_the_requested_hs():
    env = Environment(EnvironmentConfig(wave_hs_m=0.4, wave_tp_s=3.0), seed=2)
    assert 4.0 * math.sqrt(0.5 * float(np.sum(env.wave_amplitude_m ** 2))) == pytest.approx(0.4)
    eta = np.array([env.wave_elevation_m(t, 0.0, 0.0) for t in np.arange(0.0, 3000.0, 0.1)])
    assert 4.0 * eta.std() == pytest.approx(0.4, rel=0.1)


def test_waves_make_the_boat_oscillate_not_drift():
    model = load_boat_model("bay")
    env = Environment(EnvironmentConfig(wave_hs_m=0.3, wave_tp_s=2.5, wave_from_deg=90.0), seed=1)
    vessel = Vessel(model)
    sway = []
    for k in range(int(300 / DT)):
        vessel.step(DT, [0.0, 0.0], env, k * DT)
        sway.append(vessel.truth(0).vel_east_mps)
    sway = np.array(sway)
    assert sway.std() > 0.01                     # it does move with the waves
    # first-order loads have zero mean: what remains is a slow second-order
    # drift (the boat rides the orbital motion, whose phase depends on where it
    # is: a Stokes-drift-like effect of about omega k a^2 ~ 2 cm/s here)
    assert abs(sway.mean()) < 0.1 * sway.std()
    assert math.hypot(vessel.north_m, vessel.east_m) / 300.0 < 0.03


def test_config_from_mapping_errors_name_the_key():
    cfg = environment_config_from_mapping({"current_speed_mps": 0.3, "wind_from_deg": 90,
                                           "eddies": [{"north_m": 1, "east_m": 2, "radius_m": 5,
                                                       "peak_speed_mps": 0.2}]})
    assert cfg.current_speed_mps == 0.3 and cfg.eddies[0].radius_m == 5.0
    with pytest.raises(EnvironmentConfigError, match="environment.wind_speed_mps: expected >= 0"):
        environment_config_from_mapping({"wind_speed_mps": -1})
    with pytest.raises(EnvironmentConfigError, match="unknown key 'wind_speed'"):
        environment_config_from_mapping({"wind_speed": 3})
    with pytest.raises(EnvironmentConfigError, match="wave_tp_s: expected a finite number"):
        environment_config_from_mapping({"wave_tp_s": "long"})
