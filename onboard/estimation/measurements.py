"""Measurements the own-state EKF takes, their models h(x), Jacobians H and
noise R (pure numpy, no I/O).

Each measurement is a value object stamped with the time it was *taken*
(`time_s`, boat clock = autopilot time, seconds): the time the autopilot
stamped it, or the camera's capture time. The boat process converts MAVLink
messages and perception output into these; this module never sees a message.

Frames: world = local NED (north, east), body = x forward, y starboard;
headings from north, clockwise, radians, any wrapping (they are wrapped here).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from onboard.angles import wrap_pi

from .config import CubeNoiseConfig, EkfConfig
from .motion_model import E, N, PSI, R, U, V, StateLayout


def _finite(owner: str, **values) -> None:
    for name, value in values.items():
        if not (isinstance(value, (int, float)) and not isinstance(value, bool)
                and math.isfinite(value)):
            raise ValueError(f"{owner}.{name} must be a finite number (got {value!r})")


def _sigma(owner: str, name: str, value) -> None:
    if value is not None:
        _finite(owner, **{name: value})
        if value <= 0.0:
            raise ValueError(f"{owner}.{name} must be > 0 (got {value!r})")


def _covariance(owner: str, name: str, cov, dim: int) -> np.ndarray | None:
    if cov is None:
        return None
    try:
        c = np.asarray(cov, dtype=float).reshape(dim, dim)
    except (TypeError, ValueError):
        raise ValueError(f"{owner}.{name} must be a {dim}x{dim} matrix (got {cov!r})") from None
    if not np.all(np.isfinite(c)):
        raise ValueError(f"{owner}.{name} has non-finite entries")
    if not np.allclose(c, c.T, rtol=1e-9, atol=1e-12):
        raise ValueError(f"{owner}.{name} is not symmetric")
    if np.min(np.linalg.eigvalsh(c)) <= 0.0:
        raise ValueError(f"{owner}.{name} is not positive definite")
    return c


@dataclass(frozen=True)
class Linearized:
    """One measurement linearised at a state: z, h(x), H = dh/dx, R, and which
    components of z are angles (their innovation is wrapped to (-pi, pi])."""
    z: np.ndarray
    hx: np.ndarray
    H: np.ndarray
    R: np.ndarray
    angle_rows: tuple[int, ...] = ()

    def innovation(self) -> np.ndarray:
        y = self.z - self.hx
        for i in self.angle_rows:
            y[i, 0] = wrap_pi(y[i, 0])
        return y

    def residual(self, z: np.ndarray, hx: np.ndarray) -> np.ndarray:
        """filterpy's `residual` hook: the same wrapped difference."""
        y = np.asarray(z, dtype=float) - np.asarray(hx, dtype=float)
        for i in self.angle_rows:
            y[i, 0] = wrap_pi(y[i, 0])
        return y


def _col(*values: float) -> np.ndarray:
    return np.array(values, dtype=float).reshape(-1, 1)


# ----------------------------------------------------------------------------- IMU


@dataclass(frozen=True)
class HeadingMeasurement:
    """Compass/AHRS heading (e.g. ATTITUDE.yaw)."""
    time_s: float
    heading_rad: float
    sigma_rad: float | None = None     # None: EkfConfig.imu.heading_sigma_rad
    kind = "heading"

    def __post_init__(self):
        _finite("HeadingMeasurement", time_s=self.time_s, heading_rad=self.heading_rad)
        _sigma("HeadingMeasurement", "sigma_rad", self.sigma_rad)

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        H = np.zeros((1, layout.dim))
        H[0, PSI] = 1.0
        sigma = self.sigma_rad or cfg.imu.heading_sigma_rad
        return Linearized(_col(self.heading_rad), _col(x[PSI, 0]), H,
                          np.array([[sigma ** 2]]), (0,))

    def reseed(self, x, P, layout: StateLayout, cfg: EkfConfig):
        sigma = self.sigma_rad or cfg.imu.heading_sigma_rad
        return _reseed(x, P, [PSI], _col(wrap_pi(self.heading_rad)),
                       np.array([[sigma ** 2]]))


@dataclass(frozen=True)
class YawRateMeasurement:
    """Gyro z rate (ATTITUDE.yawspeed, or RAW_IMU/SCALED_IMU zgyro): yaw rate + bias."""
    time_s: float
    yaw_rate_radps: float
    sigma_radps: float | None = None   # None: EkfConfig.imu.yaw_rate_sigma_radps
    kind = "yaw_rate"

    def __post_init__(self):
        _finite("YawRateMeasurement", time_s=self.time_s, yaw_rate_radps=self.yaw_rate_radps)
        _sigma("YawRateMeasurement", "sigma_radps", self.sigma_radps)

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        H = np.zeros((1, layout.dim))
        H[0, R] = 1.0
        hx = float(x[R, 0])
        if layout.bias is not None:
            H[0, layout.bias] = 1.0
            hx += float(x[layout.bias, 0])
        sigma = self.sigma_radps or cfg.imu.yaw_rate_sigma_radps
        return Linearized(_col(self.yaw_rate_radps), _col(hx), H, np.array([[sigma ** 2]]))

    def reseed(self, x, P, layout: StateLayout, cfg: EkfConfig):
        """The yaw rate from the gyro less the filter's bias (the bias is kept)."""
        sigma = self.sigma_radps or cfg.imu.yaw_rate_sigma_radps
        bias = 0.0 if layout.bias is None else float(x[layout.bias, 0])
        return _reseed(x, P, [R], _col(self.yaw_rate_radps - bias), np.array([[sigma ** 2]]))


# ----------------------------------------------------------------------------- GNSS


@dataclass(frozen=True)
class GpsPositionMeasurement:
    """GNSS position in the local NED frame (from GPS_RAW_INT / GLOBAL_POSITION_INT
    converted by the caller, or LOCAL_POSITION_NED). Feed each fix once (a new
    GPS_RAW_INT), not the autopilot's 20 Hz re-publication of the same fix.

    `sigma_m`: the receiver's own 1-sigma per axis (e.g. GPS_RAW_INT.h_acc / 1000
    / sqrt(2)), the *total* error. With the GPS bias state the white part is
    taken as sqrt(sigma^2 - bias_sigma^2), at least sigma/2; None: GpsNoiseConfig."""
    time_s: float
    north_m: float
    east_m: float
    sigma_m: float | None = None       # None: EkfConfig.gps.position_sigma_m
    kind = "gps_position"

    def __post_init__(self):
        _finite("GpsPositionMeasurement", time_s=self.time_s, north_m=self.north_m,
                east_m=self.east_m)
        _sigma("GpsPositionMeasurement", "sigma_m", self.sigma_m)

    def white_variance(self, cfg: EkfConfig) -> float:
        gps = cfg.gps
        if cfg.estimate_gps_bias:
            if self.sigma_m is None:
                return gps.position_sigma_m ** 2
            return max(self.sigma_m ** 2 - gps.bias_sigma_m ** 2, 0.25 * self.sigma_m ** 2)
        return (self.sigma_m or gps.total_position_sigma_m) ** 2

    def _R(self, cfg: EkfConfig) -> np.ndarray:
        return np.eye(2) * self.white_variance(cfg)

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        H = np.zeros((2, layout.dim))
        H[0, N] = H[1, E] = 1.0
        hn, he = float(x[N, 0]), float(x[E, 0])
        if layout.gps_bias is not None:
            H[0, layout.gps_bias] = H[1, layout.gps_bias + 1] = 1.0
            hn += float(x[layout.gps_bias, 0])
            he += float(x[layout.gps_bias + 1, 0])
        return Linearized(_col(self.north_m, self.east_m), _col(hn, he), H, self._R(cfg))

    def reseed(self, x, P, layout: StateLayout, cfg: EkfConfig):
        """The GPS jumped for good (or the filter is lost): position from the fix,
        its bias back to the prior."""
        if layout.gps_bias is None:
            return _reseed(x, P, [N, E], _col(self.north_m, self.east_m), self._R(cfg))
        b = layout.gps_bias
        cov = np.zeros((4, 4))
        cov[:2, :2] = np.eye(2) * cfg.gps.total_position_sigma_m ** 2
        cov[2:, 2:] = np.eye(2) * cfg.gps.bias_sigma_m ** 2
        return _reseed(x, P, [N, E, b, b + 1], _col(self.north_m, self.east_m, 0.0, 0.0), cov)


@dataclass(frozen=True)
class GpsVelocityMeasurement:
    """GNSS velocity over ground, NED (GPS_RAW_INT vel/cog, GLOBAL_POSITION_INT vx/vy)."""
    time_s: float
    vel_north_mps: float
    vel_east_mps: float
    sigma_mps: float | None = None     # None: EkfConfig.gps.velocity_sigma_mps
    kind = "gps_velocity"

    def __post_init__(self):
        _finite("GpsVelocityMeasurement", time_s=self.time_s, vel_north_mps=self.vel_north_mps,
                vel_east_mps=self.vel_east_mps)
        _sigma("GpsVelocityMeasurement", "sigma_mps", self.sigma_mps)

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        psi, u, v = float(x[PSI, 0]), float(x[U, 0]), float(x[V, 0])
        c, s = math.cos(psi), math.sin(psi)
        H = np.zeros((2, layout.dim))
        H[0, PSI], H[0, U], H[0, V] = -u * s - v * c, c, -s
        H[1, PSI], H[1, U], H[1, V] = u * c - v * s, s, c
        hn, he = u * c - v * s, u * s + v * c
        if layout.current is not None:
            H[0, layout.current] = H[1, layout.current + 1] = 1.0
            hn += float(x[layout.current, 0])
            he += float(x[layout.current + 1, 0])
        sigma = self.sigma_mps or cfg.gps.velocity_sigma_mps
        return Linearized(_col(self.vel_north_mps, self.vel_east_mps), _col(hn, he), H,
                          np.eye(2) * sigma ** 2)

    reseed = None


# ----------------------------------------------------------------------------- camera


def cube_position_sigma_m(range_m: float, cube: CubeNoiseConfig) -> float:
    """1-sigma per axis of a cube pose's position at range_m (range-dependent model)."""
    return (cube.pose_position_sigma_base_m + cube.pose_position_sigma_linear * range_m
            + cube.pose_position_sigma_quadratic_per_m * range_m ** 2)


def cube_heading_sigma_rad(range_m: float, cube: CubeNoiseConfig) -> float:
    return cube.pose_heading_sigma_base_rad + cube.pose_heading_sigma_per_m_rad * range_m


def cube_relative_covariance_body(fwd_m: float, stbd_m: float,
                                  cube: CubeNoiseConfig) -> np.ndarray:
    """Covariance (body frame, m^2) of a body-frame vector to the cube centre:
    range sigma base + quadratic*d^2 along the line of sight, d*bearing sigma across."""
    d = math.hypot(fwd_m, stbd_m)
    along = cube.relative_range_sigma_base_m + cube.relative_range_sigma_quadratic_per_m * d ** 2
    across = max(d * cube.relative_bearing_sigma_rad, cube.relative_range_sigma_base_m)
    if d < 1e-9:
        return np.eye(2) * along ** 2
    los = np.array([[fwd_m / d, -stbd_m / d], [stbd_m / d, fwd_m / d]])   # columns: along, across
    return los @ np.diag([along ** 2, across ** 2]) @ los.T


@dataclass(frozen=True)
class CubeFixMeasurement:
    """The boat's pose in the world from a camera fix on the docking cube: the
    camera->cube transform inverted and applied to the cube's known world pose,
    then taken from the camera to the body origin by the caller.

    `range_m` (camera to cube centre) drives the noise model when no covariance
    is given. `heading_rad` only if it comes from the tags' rotation: if the
    position was built from range, bearing and the *compass* heading, leave the
    heading out (the compass would count twice) - better, send a
    CubeRelativeMeasurement, which lets the filter carry that correlation."""
    time_s: float
    north_m: float
    east_m: float
    range_m: float
    heading_rad: float | None = None
    position_cov_m2: tuple | np.ndarray | None = None   # 2x2, world frame; None: range model
    heading_sigma_rad: float | None = None              # None: range model
    kind = "cube_pose"

    def __post_init__(self):
        _finite("CubeFixMeasurement", time_s=self.time_s, north_m=self.north_m,
                east_m=self.east_m, range_m=self.range_m)
        if self.range_m < 0.0:
            raise ValueError(f"CubeFixMeasurement.range_m must be >= 0 (got {self.range_m!r})")
        if self.heading_rad is not None:
            _finite("CubeFixMeasurement", heading_rad=self.heading_rad)
        _sigma("CubeFixMeasurement", "heading_sigma_rad", self.heading_sigma_rad)
        object.__setattr__(self, "position_cov_m2",
                           _covariance("CubeFixMeasurement", "position_cov_m2",
                                       self.position_cov_m2, 2))

    def uses_heading(self, cfg: EkfConfig) -> bool:
        return (self.heading_rad is not None and cfg.cube.use_pose_heading
                and self.range_m <= cfg.cube.pose_heading_max_range_m)

    @property
    def dof(self) -> int:
        return 3 if self.heading_rad is not None else 2

    def _R(self, cfg: EkfConfig, with_heading: bool) -> np.ndarray:
        if self.position_cov_m2 is not None:
            pos = np.asarray(self.position_cov_m2)
        else:
            pos = np.eye(2) * cube_position_sigma_m(self.range_m, cfg.cube) ** 2
        if not with_heading:
            return pos.copy()
        sigma_h = self.heading_sigma_rad or cube_heading_sigma_rad(self.range_m, cfg.cube)
        Rm = np.zeros((3, 3))
        Rm[:2, :2] = pos
        Rm[2, 2] = sigma_h ** 2
        return Rm

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        with_heading = self.uses_heading(cfg)
        rows = 3 if with_heading else 2
        H = np.zeros((rows, layout.dim))
        H[0, N] = H[1, E] = 1.0
        if with_heading:
            H[2, PSI] = 1.0
            return Linearized(_col(self.north_m, self.east_m, self.heading_rad),
                              _col(x[N, 0], x[E, 0], x[PSI, 0]), H, self._R(cfg, True), (2,))
        return Linearized(_col(self.north_m, self.east_m), _col(x[N, 0], x[E, 0]), H,
                          self._R(cfg, False))

    def reseed(self, x, P, layout: StateLayout, cfg: EkfConfig):
        if self.uses_heading(cfg):
            return _reseed(x, P, [N, E, PSI], _col(self.north_m, self.east_m,
                           wrap_pi(self.heading_rad)), self._R(cfg, True))
        return _reseed(x, P, [N, E], _col(self.north_m, self.east_m), self._R(cfg, False))


@dataclass(frozen=True)
class CubeRelativeMeasurement:
    """Where a known world point of the cube (its centre, or the centre of the tags
    a bearing fix saw) is seen from the boat: a vector in the level body frame (x
    forward, y starboard, horizontal, from the body origin; the caller removes the
    camera mount offset and the tilt), against that point's world position
    (cube_north_m, cube_east_m). The model is h(x) = R(psi)^T (p_cube - p_boat),
    the one place the vector meets a heading: range and bearing together with the
    filter's own heading, which keeps a far fix's compass-free accuracy."""
    time_s: float
    fwd_m: float
    stbd_m: float
    cube_north_m: float
    cube_east_m: float
    cov_body_m2: tuple | np.ndarray | None = None     # 2x2, body frame; None: range model
    kind = "cube_relative"

    def __post_init__(self):
        _finite("CubeRelativeMeasurement", time_s=self.time_s, fwd_m=self.fwd_m,
                stbd_m=self.stbd_m, cube_north_m=self.cube_north_m, cube_east_m=self.cube_east_m)
        object.__setattr__(self, "cov_body_m2",
                           _covariance("CubeRelativeMeasurement", "cov_body_m2", self.cov_body_m2, 2))

    @property
    def range_m(self) -> float:
        return math.hypot(self.fwd_m, self.stbd_m)

    def _R(self, cfg: EkfConfig) -> np.ndarray:
        if self.cov_body_m2 is not None:
            return np.asarray(self.cov_body_m2).copy()
        return cube_relative_covariance_body(self.fwd_m, self.stbd_m, cfg.cube)

    def linearize(self, x, layout: StateLayout, cfg: EkfConfig) -> Linearized:
        psi = float(x[PSI, 0])
        c, s = math.cos(psi), math.sin(psi)
        dn = self.cube_north_m - float(x[N, 0])
        de = self.cube_east_m - float(x[E, 0])
        # body = R(psi)^T world: fwd = c*dn + s*de, stbd = -s*dn + c*de
        hx = _col(c * dn + s * de, -s * dn + c * de)
        H = np.zeros((2, layout.dim))
        H[0, N], H[0, E], H[0, PSI] = -c, -s, -s * dn + c * de
        H[1, N], H[1, E], H[1, PSI] = s, -c, -c * dn - s * de
        return Linearized(_col(self.fwd_m, self.stbd_m), hx, H, self._R(cfg))

    def reseed(self, x, P, layout: StateLayout, cfg: EkfConfig):
        """Position from the filter's heading: p = p_cube - R(psi) * body vector."""
        psi = float(x[PSI, 0])
        c, s = math.cos(psi), math.sin(psi)
        rot = np.array([[c, -s], [s, c]])
        pos = np.array([self.cube_north_m, self.cube_east_m]) - rot @ np.array([self.fwd_m, self.stbd_m])
        return _reseed(x, P, [N, E], pos.reshape(2, 1), rot @ self._R(cfg) @ rot.T)


Measurement = (HeadingMeasurement | YawRateMeasurement | GpsPositionMeasurement
               | GpsVelocityMeasurement | CubeFixMeasurement | CubeRelativeMeasurement)


def _reseed(x, P, idx: list[int], value: np.ndarray, cov: np.ndarray):
    """Set states idx to value with covariance cov, uncorrelated with the rest
    (the filter gave up on its own estimate of them)."""
    x = x.copy()
    P = P.copy()
    x[idx, :] = value
    P[idx, :] = 0.0
    P[:, idx] = 0.0
    P[np.ix_(idx, idx)] = cov
    return x, P
