"""The motion and measurement models: Jacobians against finite differences,
prediction against closed forms, discrete noise against its definition."""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import expm

from onboard.estimation import (CubeFixMeasurement, CubeRelativeMeasurement, EkfConfig,
                                GpsPositionMeasurement, GpsVelocityMeasurement,
                                HeadingMeasurement, MotionInput, YawRateMeasurement)
from onboard.estimation.measurements import cube_relative_covariance_body
from onboard.estimation.motion_model import (NO_INPUT, StateLayout, continuous_noise,
                                             derivative, derivative_jacobian, discrete_transition,
                                             propagate, wrap_pi)

CFG = EkfConfig()
LAYOUT = StateLayout.from_config(CFG)
# north, east, heading, surge, sway, yaw rate, gyro bias, current n/e, gps bias n/e
X = np.array([3.0, -2.0, 2.4, 1.1, -0.2, 0.15, 0.004, 0.12, -0.15, 0.8, -0.3]).reshape(-1, 1)


def numeric_jacobian(fn, x, eps=1e-6):
    f0 = fn(x)
    J = np.zeros((f0.shape[0], x.shape[0]))
    for i in range(x.shape[0]):
        dx = np.zeros_like(x)
        dx[i, 0] = eps
        J[:, i] = ((fn(x + dx) - fn(x - dx)) / (2 * eps)).ravel()
    return J


MEASUREMENTS = [
    HeadingMeasurement(0.0, 2.4),
    YawRateMeasurement(0.0, 0.1),
    GpsPositionMeasurement(0.0, 3.0, -2.0),
    GpsVelocityMeasurement(0.0, 0.5, 0.5),
    CubeFixMeasurement(0.0, 3.0, -2.0, range_m=6.0, heading_rad=2.4),
    CubeRelativeMeasurement(0.0, -4.0, 2.0, cube_north_m=0.0, cube_east_m=0.0),
]


@pytest.mark.parametrize("m", MEASUREMENTS, ids=lambda m: m.kind)
def test_measurement_jacobians(m):
    lin = m.linearize(X, LAYOUT, CFG)
    H_num = numeric_jacobian(lambda x: m.linearize(x, LAYOUT, CFG).hx, X)
    assert lin.H == pytest.approx(H_num, abs=1e-7)
    assert lin.R.shape == (lin.z.shape[0], lin.z.shape[0])


def test_motion_jacobian_and_step():
    for command in (NO_INPUT, MotionInput(1.5, -0.2)):
        A = derivative_jacobian(X, LAYOUT, CFG, command)
        A_num = numeric_jacobian(lambda x: derivative(x, LAYOUT, CFG, command), X)
        assert A == pytest.approx(A_num, abs=1e-8)
        # the discrete step is the same model: (x(h) - x) / h -> f(x)
        h = 1e-5
        step = (propagate(X, h, LAYOUT, CFG, command) - X) / h
        assert step == pytest.approx(derivative(X, LAYOUT, CFG, command), abs=1e-4)


def test_steady_turn_is_a_circle():
    """Constant speed and yaw rate, no current: the position after many small
    steps lies on the circle of radius u/r."""
    cfg = EkfConfig(estimate_current=False, estimate_gyro_bias=False, estimate_gps_bias=False)
    lay = StateLayout.from_config(cfg)
    x = np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.2]).reshape(-1, 1)
    steps = 300
    for _ in range(steps):                                  # half a turn
        x = propagate(x, math.pi / 0.2 / steps, lay, cfg, NO_INPUT)
    # half a starboard turn from heading north: 2R east of the start, heading south
    assert x[0, 0] == pytest.approx(0.0, abs=1e-3)
    assert x[1, 0] == pytest.approx(2 * 1.0 / 0.2, abs=1e-3)
    assert abs(wrap_pi(x[2, 0] - math.pi)) < 1e-9


def test_command_lag_is_exact():
    x = X.copy()
    x1 = propagate(x, 1.0, LAYOUT, CFG, MotionInput(2.0, None))
    tau = CFG.motion.surge_time_constant_s
    assert x1[3, 0] == pytest.approx(2.0 + (1.1 - 2.0) * math.exp(-1.0 / tau))
    assert x1[5, 0] == x[5, 0]


def test_discrete_noise_matches_van_loan():
    """Q of one step against the exact integral (Van Loan's block exponential):
    equal to a small fraction of each entry's scale sqrt(Q_ii Q_jj) (the series
    stops at dt^3; the first missing terms are the dt^4 ones)."""
    dt = 0.05
    F, Q = discrete_transition(X, dt, LAYOUT, CFG, NO_INPUT, continuous_noise(LAYOUT, CFG))
    A = derivative_jacobian(X, LAYOUT, CFG, NO_INPUT)
    n = LAYOUT.dim
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = continuous_noise(LAYOUT, CFG)
    M[n:, n:] = A.T
    E = expm(M * dt)
    Phi = E[n:, n:].T
    Q_exact = Phi @ E[:n, n:]
    assert F == pytest.approx(expm(A * dt), abs=1e-6)
    scale = np.sqrt(np.outer(np.diag(Q_exact), np.diag(Q_exact)))
    assert np.max(np.abs(Q - Q_exact) / scale) < 0.01


def test_relative_cube_covariance_is_along_and_across_the_line_of_sight():
    cube = CFG.cube
    cov = cube_relative_covariance_body(10.0, 0.0, cube)      # dead ahead at 10 m
    along = cube.relative_range_sigma_base_m + cube.relative_range_sigma_quadratic_per_m * 100
    across = 10.0 * cube.relative_bearing_sigma_rad
    assert cov == pytest.approx(np.diag([along ** 2, across ** 2]))
    rotated = cube_relative_covariance_body(0.0, 10.0, cube)   # abeam to starboard
    assert rotated == pytest.approx(np.diag([across ** 2, along ** 2]))
