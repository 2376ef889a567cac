"""The paper's EWMA baseline, the OwnState adapter and the config checks."""
from __future__ import annotations

import math

import numpy as np
import pytest

from onboard.control.own_state import OwnState
from onboard.estimation import (CubeNoiseConfig, EkfConfig, EwmaBaseline, EwmaConfig,
                                GateConfig, GpsNoiseConfig, OwnStateEKF, ProcessNoiseConfig,
                                own_state_from_ekf)

# ----------------------------------------------------------------------------- EWMA


def test_ewma_weights_are_the_classic_recursion():
    """Normalised (1-alpha)^j weights over the buffer equal s <- alpha*x + (1-alpha)*s
    started at the oldest sample, up to normalisation."""
    ew = EwmaBaseline(EwmaConfig(buffer_length=5, alpha=0.4, max_age_s=10.0))
    values = [1.0, 4.0, 2.0, 8.0, 5.0]
    for k, v in enumerate(values):
        (ew.add_gps if k % 2 else ew.add_cube)(0.1 * k, v, -v)
    w = ew.weights(ew.buffer(1.0))
    raw = [0.6 ** 4, 0.6 ** 3, 0.6 ** 2, 0.6, 1.0]
    assert w == pytest.approx([r / sum(raw) for r in raw])
    est = ew.estimate(1.0)
    assert est.north_m == pytest.approx(sum(wi * v for wi, v in zip(w, values)))
    assert est.east_m == pytest.approx(-est.north_m)
    assert est.samples == 5 and est.newest_sample_s == pytest.approx(0.4)


def test_ewma_buffer_length_and_age():
    ew = EwmaBaseline(EwmaConfig(buffer_length=3, alpha=0.5, max_age_s=1.0))
    assert ew.estimate(0.0) is None
    for k in range(6):
        ew.add_gps(float(k) * 0.2, float(k), 0.0)
    assert [s.north_m for s in ew.buffer(1.0)] == [3.0, 4.0, 5.0]      # newest 3
    assert [s.north_m for s in ew.buffer(1.7)] == [4.0, 5.0]           # 0.6 s is too old at 1.7
    assert ew.estimate(10.0) is None                                   # all too old


def test_ewma_of_cube_fixes_known_answer_and_window():
    """Two cube fixes half a second apart, then one after the window: the default
    weights (alpha 0.3) average the two, the late one stands alone."""
    ew = EwmaBaseline()
    ew.add_cube(0.0, 0.0, 0.0)
    ew.add_cube(0.5, 1.0, 2.0)
    est = ew.estimate(0.5)
    assert est.north_m == pytest.approx(1.0 / 1.7, abs=1e-12)
    assert est.east_m == pytest.approx(2.0 / 1.7, abs=1e-12)
    assert est.samples == 2
    ew.add_cube(3.0, 5.0, 5.0)
    est = ew.estimate(3.0)
    assert est.samples == 1 and est.north_m == 5.0 and est.east_m == 5.0


def test_ewma_late_cube_sample_goes_in_at_its_capture_time():
    ew = EwmaBaseline(EwmaConfig(buffer_length=4, alpha=0.5, max_age_s=5.0))
    ew.add_gps(0.0, 0.0, 0.0)
    ew.add_gps(0.4, 4.0, 0.0)
    ew.add_cube(0.2, 2.0, 0.0)    # captured between the two GPS fixes, arrives last
    assert [(s.time_s, s.source) for s in ew.buffer(0.5)] == [(0.0, "gps"), (0.2, "cube"), (0.4, "gps")]


def test_ewma_cube_weight_and_noise_reduction():
    """cube_weight 3 pulls towards the cube samples; at rest the average of N
    white samples shrinks the noise by sqrt(sum w^2)."""
    ew = EwmaBaseline(EwmaConfig(buffer_length=4, alpha=0.5, max_age_s=5.0, cube_weight=3.0))
    ew.add_gps(0.0, 0.0, 0.0)
    ew.add_cube(0.1, 1.0, 0.0)
    w = ew.weights(ew.buffer(0.2))
    assert w == pytest.approx([0.5 / 3.5, 3.0 / 3.5])
    rng = np.random.default_rng(0)
    cfg = EwmaConfig()
    ew = EwmaBaseline(cfg)
    errors = []
    for k in range(4000):
        ew.add_gps(k * 0.1, rng.standard_normal(), 0.0)
        if k >= cfg.buffer_length:
            errors.append(ew.estimate(k * 0.1).north_m)
    w = np.array(ew.weights(ew.buffer(3999 * 0.1)))
    expected = math.sqrt(float(np.sum(w ** 2)))
    print(f"\nEWMA default (N={cfg.buffer_length}, alpha={cfg.alpha}): noise x{np.std(errors):.3f} "
          f"(expected x{expected:.3f})")
    assert np.std(errors) == pytest.approx(expected, rel=0.05)


def test_ewma_lags_a_moving_boat():
    """No motion model: at speed v the average sits v * (weighted mean age) behind."""
    cfg = EwmaConfig(buffer_length=10, alpha=0.3, max_age_s=5.0)
    ew = EwmaBaseline(cfg)
    for k in range(20):
        ew.add_gps(k * 0.1, 1.5 * k * 0.1, 0.0)         # 1.5 m/s north, 10 Hz, no noise
    now = 1.9
    samples = ew.buffer(now)
    w = ew.weights(samples)
    mean_age = sum(wi * (now - s.time_s) for wi, s in zip(w, samples))
    est = ew.estimate(now)
    assert 1.5 * now - est.north_m == pytest.approx(1.5 * mean_age)
    assert 1.5 * mean_age > 0.2


def test_ewma_rejects_nonsense():
    with pytest.raises(ValueError, match="EwmaConfig.alpha"):
        EwmaConfig(alpha=0.0)
    with pytest.raises(ValueError, match="EwmaConfig.buffer_length"):
        EwmaConfig(buffer_length=0)
    with pytest.raises(ValueError, match="gps north_m"):
        EwmaBaseline().add_gps(0.0, float("inf"), 0.0)


# ----------------------------------------------------------------------------- adapter


def _moving_filter():
    f = OwnStateEKF()
    f.initialize(10.0, 3.0, 4.0, math.radians(90.0), position_sigma_m=0.3, heading_sigma_rad=0.02,
                 surge_mps=1.0, yaw_rate_radps=0.05, current_north_mps=0.2, current_east_mps=0.0)
    return f


def test_own_state_from_ekf_maps_fields():
    f = _moving_filter()
    est = f.estimate(10.0)
    state = own_state_from_ekf(est)
    assert isinstance(state, OwnState)
    assert (state.north_m, state.east_m) == (3.0, 4.0)
    # over ground = R(psi) [1, 0] + current: east 1.0 plus 0.2 north
    assert state.vel_north_mps == pytest.approx(0.2, abs=1e-12)
    assert state.vel_east_mps == pytest.approx(1.0, abs=1e-12)
    assert state.heading_rad == pytest.approx(math.radians(90.0))
    assert state.yaw_rate_radps == pytest.approx(0.05)
    assert state.surge_over_ground_mps == pytest.approx(1.0, abs=1e-12)
    assert est.surge_mps == pytest.approx(1.0) and est.sway_mps == pytest.approx(-0.2)
    assert state.position_time_s == 10.0 and state.attitude_time_s == 10.0


def test_own_state_goes_stale_when_dead_reckoning_is_poor():
    """Dead reckoning is fresh while its sigma is small; beyond the bound the
    position time is that of the last fix, so the controllers' check trips."""
    f = _moving_filter()
    f.update_heading(10.4, math.radians(90.0) + 0.002)
    early = f.estimate(10.5)
    assert own_state_from_ekf(early, fresh_position_sigma_m=3.0).position_time_s == 10.5
    for k in range(5, 200):
        f.update_heading(10.0 + 0.1 * k, math.radians(90.0) + 0.005 * k)
    late = f.estimate(40.0)
    assert late.position_sigma_m > 3.0 > early.position_sigma_m
    state = own_state_from_ekf(late, fresh_position_sigma_m=3.0)
    assert state.position_time_s == 10.0
    assert state.attitude_time_s == pytest.approx(29.9)
    assert state.age_s(40.0) == pytest.approx(30.0)


# ----------------------------------------------------------------------------- config


def test_config_defaults_and_errors():
    cfg = EkfConfig()
    assert cfg.history_s == 2.0 and cfg.estimate_current and cfg.estimate_gyro_bias and cfg.estimate_gps_bias
    assert cfg.gates.probability["gps_position"] == 0.999
    assert GateConfig(probability={"heading": 0.99}).probability["cube_pose"] == 0.999
    with pytest.raises(ValueError, match="EkfConfig.history_s must be a finite number > 0"):
        EkfConfig(history_s=0.0)
    with pytest.raises(ValueError, match="ProcessNoiseConfig.surge_accel_noise_mps2_per_rthz"):
        ProcessNoiseConfig(surge_accel_noise_mps2_per_rthz=-1.0)
    with pytest.raises(ValueError, match="GpsNoiseConfig.position_sigma_m"):
        GpsNoiseConfig(position_sigma_m=0.0)
    with pytest.raises(ValueError, match="unknown measurement kind"):
        GateConfig(probability={"lidar": 0.99})
    with pytest.raises(ValueError, match=r"probability\['heading'\] must be in \(0, 1\]"):
        GateConfig(probability={"heading": 1.5})
    with pytest.raises(ValueError, match="CubeNoiseConfig.use_pose_heading"):
        CubeNoiseConfig(use_pose_heading="yes")
    with pytest.raises(ValueError, match="EkfConfig.gps must be a GpsNoiseConfig"):
        EkfConfig(gps={"position_sigma_m": 1.0})


def test_optional_states_change_the_layout():
    assert OwnStateEKF(EkfConfig()).layout.dim == 11
    assert OwnStateEKF(EkfConfig(estimate_current=False, estimate_gyro_bias=False,
                                 estimate_gps_bias=False)).layout.dim == 6
