"""State layout and motion model of the own-state EKF (pure numpy, no I/O).

State (column vector), frames: position in local NED (world), velocities in
the body frame (x forward, y starboard), heading from north clockwise:

    0 north_m   1 east_m   2 heading_rad   3 surge_mps   4 sway_mps   5 yaw_rate_radps
    [6 gyro_bias_radps]                       if estimate_gyro_bias
    [.. current_north_mps, current_east_mps]  if estimate_current
    [.. gps_bias_north_m, gps_bias_east_m]    if estimate_gps_bias

With the current states, surge/sway are the velocity *through the water* and
the velocity over ground is R(heading) [surge, sway] + current; without them,
surge/sway are over ground. A boat's velocity through the water is (nearly)
fixed to its hull while a current is fixed to the world, so when the boat turns
the two separate (docs/estimation.md shows when that pays).

Continuous model: the 3-DOF kinematics eta' = R(psi) nu of Fossen, "Handbook of
Marine Craft Hydrodynamics and Motion Control" (2nd ed., Wiley 2021, ch. 2), with
the velocity through the water and an irrotational current, nu_r = nu - nu_c (as
docs/physics.md), and constant-velocity or first-order-command kinetics:

    north'   = u cos(psi) - v sin(psi) [+ c_n]
    east'    = u sin(psi) + v cos(psi) [+ c_e]
    psi'     = r
    u'       = 0   or (u_cmd - u) / T_u     (MotionInput.surge_cmd_mps)
    v'       = 0
    r'       = 0   or (r_cmd - r) / T_r     (MotionInput.yaw_rate_cmd_radps)
    bias', c' = 0
    gps_bias' = -gps_bias / T_gps           (first-order Gauss-Markov)
  each driven by white noise (ProcessNoiseConfig; GpsNoiseConfig for the GPS bias).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from onboard.angles import wrap_pi

from .config import EkfConfig

N, E, PSI, U, V, R = range(6)


@dataclass(frozen=True, slots=True)
class StateLayout:
    """Which optional states exist and where they are."""
    dim: int
    bias: int | None      # index of the gyro bias, or None
    current: int | None   # index of current_north (current_east follows), or None
    gps_bias: int | None = None   # index of gps_bias_north (east follows), or None

    @staticmethod
    def from_config(cfg: EkfConfig) -> "StateLayout":
        dim = 6
        bias = current = gps_bias = None
        if cfg.estimate_gyro_bias:
            bias, dim = dim, dim + 1
        if cfg.estimate_current:
            current, dim = dim, dim + 2
        if cfg.estimate_gps_bias:
            gps_bias, dim = dim, dim + 2
        return StateLayout(dim, bias, current, gps_bias)


@dataclass(frozen=True, slots=True)
class MotionInput:
    """What the boat was told to do, from time `time_s` on (held until the next).
    None = no command for that axis (constant-velocity there). The surge command
    is a speed through the water (over ground if the current is not estimated):
    e.g. the speed controller's target in `guided`, or the speed a throttle
    command settles at from the feed-forward table in `steer_throttle`."""
    surge_cmd_mps: float | None = None
    yaw_rate_cmd_radps: float | None = None

    def __post_init__(self):
        for name in ("surge_cmd_mps", "yaw_rate_cmd_radps"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"MotionInput.{name} must be a finite number or None (got {value!r})")


NO_INPUT = MotionInput()


def velocity_over_ground(x: np.ndarray, layout: StateLayout) -> tuple[float, float]:
    """(vel_north_mps, vel_east_mps) over ground of state x."""
    psi, u, v = float(x[PSI, 0]), float(x[U, 0]), float(x[V, 0])
    c, s = math.cos(psi), math.sin(psi)
    vn, ve = u * c - v * s, u * s + v * c
    if layout.current is not None:
        vn += float(x[layout.current, 0])
        ve += float(x[layout.current + 1, 0])
    return vn, ve


def derivative(x: np.ndarray, layout: StateLayout, cfg: EkfConfig,
               command: MotionInput) -> np.ndarray:
    """f(x): the continuous model's time derivative (module doc), noise-free."""
    dx = np.zeros_like(x, dtype=float)
    vn, ve = velocity_over_ground(x, layout)
    dx[N, 0], dx[E, 0], dx[PSI, 0] = vn, ve, x[R, 0]
    if command.surge_cmd_mps is not None:
        dx[U, 0] = (command.surge_cmd_mps - x[U, 0]) / cfg.motion.surge_time_constant_s
    if command.yaw_rate_cmd_radps is not None:
        dx[R, 0] = (command.yaw_rate_cmd_radps - x[R, 0]) / cfg.motion.yaw_rate_time_constant_s
    if layout.gps_bias is not None:
        dx[layout.gps_bias:layout.gps_bias + 2, 0] = (-x[layout.gps_bias:layout.gps_bias + 2, 0]
                                                      / cfg.gps.bias_time_constant_s)
    return dx


def derivative_jacobian(x: np.ndarray, layout: StateLayout, cfg: EkfConfig,
                        command: MotionInput) -> np.ndarray:
    """A = df/dx of the continuous model at x."""
    A = np.zeros((layout.dim, layout.dim))
    psi, u, v = float(x[PSI, 0]), float(x[U, 0]), float(x[V, 0])
    c, s = math.cos(psi), math.sin(psi)
    A[N, PSI] = -u * s - v * c
    A[N, U] = c
    A[N, V] = -s
    A[E, PSI] = u * c - v * s
    A[E, U] = s
    A[E, V] = c
    A[PSI, R] = 1.0
    if command.surge_cmd_mps is not None:
        A[U, U] = -1.0 / cfg.motion.surge_time_constant_s
    if command.yaw_rate_cmd_radps is not None:
        A[R, R] = -1.0 / cfg.motion.yaw_rate_time_constant_s
    if layout.current is not None:
        A[N, layout.current] = 1.0
        A[E, layout.current + 1] = 1.0
    if layout.gps_bias is not None:
        A[layout.gps_bias, layout.gps_bias] = -1.0 / cfg.gps.bias_time_constant_s
        A[layout.gps_bias + 1, layout.gps_bias + 1] = -1.0 / cfg.gps.bias_time_constant_s
    return A


def propagate(x: np.ndarray, dt_s: float, layout: StateLayout, cfg: EkfConfig,
              command: MotionInput) -> np.ndarray:
    """State after dt_s. Position is advanced with the velocity at the mid-step
    heading and speeds (second order: exact for a steady turn at constant speed
    to O(dt^3)); first-order command lags are integrated exactly."""
    x1 = x.copy()
    u0, r0 = float(x[U, 0]), float(x[R, 0])
    if command.surge_cmd_mps is not None:
        a = math.exp(-dt_s / cfg.motion.surge_time_constant_s)
        x1[U, 0] = command.surge_cmd_mps + (u0 - command.surge_cmd_mps) * a
    if command.yaw_rate_cmd_radps is not None:
        a = math.exp(-dt_s / cfg.motion.yaw_rate_time_constant_s)
        x1[R, 0] = command.yaw_rate_cmd_radps + (r0 - command.yaw_rate_cmd_radps) * a
    r_mid = 0.5 * (r0 + float(x1[R, 0]))
    u_mid = 0.5 * (u0 + float(x1[U, 0]))
    v = float(x[V, 0])
    psi_mid = float(x[PSI, 0]) + 0.5 * r_mid * dt_s
    c, s = math.cos(psi_mid), math.sin(psi_mid)
    vn, ve = u_mid * c - v * s, u_mid * s + v * c
    if layout.current is not None:
        vn += float(x[layout.current, 0])
        ve += float(x[layout.current + 1, 0])
    x1[N, 0] += vn * dt_s
    x1[E, 0] += ve * dt_s
    x1[PSI, 0] = wrap_pi(float(x[PSI, 0]) + r_mid * dt_s)
    if layout.gps_bias is not None:
        x1[layout.gps_bias:layout.gps_bias + 2, 0] *= math.exp(-dt_s / cfg.gps.bias_time_constant_s)
    return x1


def continuous_noise(layout: StateLayout, cfg: EkfConfig) -> np.ndarray:
    """Qc: power spectral densities of the white noise driving each state."""
    p = cfg.process
    q = np.zeros(layout.dim)
    q[N] = q[E] = p.position_noise_m_per_rthz ** 2
    q[PSI] = p.heading_noise_rad_per_rthz ** 2
    q[U] = p.surge_accel_noise_mps2_per_rthz ** 2
    q[V] = p.sway_accel_noise_mps2_per_rthz ** 2
    q[R] = p.yaw_accel_noise_radps2_per_rthz ** 2
    if layout.bias is not None:
        q[layout.bias] = p.gyro_bias_noise_radps_per_rthz ** 2
    if layout.current is not None:
        q[layout.current] = q[layout.current + 1] = p.current_noise_mps_per_rthz ** 2
    if layout.gps_bias is not None:
        # stationary variance sigma^2 of b' = -b/T + w needs a density of 2 sigma^2 / T
        q[layout.gps_bias] = q[layout.gps_bias + 1] = (2.0 * cfg.gps.bias_sigma_m ** 2
                                                        / cfg.gps.bias_time_constant_s)
    return np.diag(q)


def discrete_transition(x: np.ndarray, dt_s: float, layout: StateLayout, cfg: EkfConfig,
                        command: MotionInput, qc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(F, Q) of one step: F = I + A dt + A^2 dt^2/2 and the discrete process
    noise to third order, Q = Qc dt + (A Qc + Qc A') dt^2/2
    + (A^2 Qc + 2 A Qc A' + Qc A'^2) dt^3/6
    (the series of integral_0^dt e^{A s} Qc e^{A' s} ds with A held over the step;
    C. Van Loan, "Computing integrals involving the matrix exponential", IEEE
    Trans. Automatic Control 23(3), 1978). The third-order term is what puts the
    velocity noise into the position covariance within one step."""
    A = derivative_jacobian(x, layout, cfg, command)
    Adt = A * dt_s
    F = np.eye(layout.dim) + Adt + 0.5 * Adt @ Adt
    AQ = A @ qc
    AAQ = A @ AQ
    Q = (qc * dt_s + (AQ + AQ.T) * (0.5 * dt_s ** 2)
         + (AAQ + AAQ.T + 2.0 * AQ @ A.T) * (dt_s ** 3 / 6.0))
    return F, 0.5 * (Q + Q.T)
