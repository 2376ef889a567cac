"""Simulated sensors and the emulated AHRS/EKF estimate, from the simulator's truth.

Noise is drawn from one seeded numpy Generator and the number of draws per update
does not depend on MAVLink traffic, so a run is repeatable for a seed.

Model (a simplification of what ArduPilot's SITL + EKF3 would give, see
docs/autopilot-emulator.md):
- IMU: specific force (truth body accel, z = -g) + white noise SIM_ACC1_RND;
  gyro (0, 0, yaw rate) + white noise SIM_GYR1_RND (deg/s). Roll/pitch are zero
  (3-DOF physics).
- GPS at SIM_GPS_HZ: position = truth + slow Gauss-Markov error (EMU_GPS_DRIFT,
  EMU_GPS_DRIFT_TC) + white noise SIM_GPS_NOISE; velocity = truth + white noise
  EMU_GPS_VNOISE. SIM_GPS_DISABLE=1 means no GPS at all.
- AHRS estimate: heading = truth + white EMU_HDG_NOISE (a compass-aided attitude),
  yaw rate = gyro z, position = truth + the slow GPS error (an EKF removes the
  white part), velocity = truth. Without a GPS fix there is no position and no
  velocity estimate.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from onboard.angles import wrap_pi

from ..truth import VehicleTruth
from .params import ParamTable

GRAVITY_MSS = 9.80665


@dataclass(frozen=True, slots=True)
class GpsFix:
    time_s: float
    north_m: float
    east_m: float
    vel_north_mps: float
    vel_east_mps: float


@dataclass(frozen=True, slots=True)
class Estimate:
    """What the autopilot believes at time_s (the AHRS/EKF output)."""
    time_s: float
    yaw_rad: float
    yaw_rate_radps: float
    gyro_radps: tuple[float, float, float]
    accel_mps2: tuple[float, float, float]
    north_m: float | None       # None: no position estimate
    east_m: float | None
    vel_north_mps: float | None  # None: no velocity estimate
    vel_east_mps: float | None
    gps_fix: GpsFix | None      # latest GPS fix (None: no GPS)
    position_from_extnav: bool = False   # the position is ExternalNav's (no EKF origin needed)

    @property
    def has_position(self) -> bool:
        return self.north_m is not None

    def forward_speed(self) -> float | None:
        """AR_AttitudeControl::get_forward_speed: NED velocity along the heading."""
        if self.vel_north_mps is None:
            return None
        return self.vel_north_mps * math.cos(self.yaw_rad) + self.vel_east_mps * math.sin(self.yaw_rad)

    def ground_speed(self) -> float:
        if self.vel_north_mps is None:
            return 0.0
        return math.hypot(self.vel_north_mps, self.vel_east_mps)


class Sensors:
    def __init__(self, seed: int) -> None:
        self.rng = np.random.default_rng(seed)
        self.drift_n = 0.0
        self.drift_e = 0.0
        self.last_fix: GpsFix | None = None
        self.next_fix_s = 0.0
        self.estimate: Estimate | None = None

    def gps_enabled(self, params: ParamTable) -> bool:
        return params.get_int("SIM_GPS_DISABLE") == 0

    def update(self, truth: VehicleTruth, now_s: float, params: ParamTable) -> Estimate:
        acc_sd = params.get("SIM_ACC1_RND")
        gyr_sd = math.radians(params.get("SIM_GYR1_RND"))
        hdg_sd = math.radians(params.get("EMU_HDG_NOISE"))
        w = self.rng.standard_normal(7)   # fixed number of draws per update
        accel = (truth.accel_body_x_mps2 + acc_sd * w[0],
                 truth.accel_body_y_mps2 + acc_sd * w[1],
                 -GRAVITY_MSS + acc_sd * w[2])
        gyro = (gyr_sd * w[3], gyr_sd * w[4], truth.yaw_rate_radps + gyr_sd * w[5])
        yaw = wrap_pi(truth.heading_rad + hdg_sd * w[6])

        if self.gps_enabled(params):
            if self.last_fix is None or now_s >= self.next_fix_s - 1e-9:
                self._new_fix(truth, now_s, params)
            north = truth.north_m + self.drift_n
            east = truth.east_m + self.drift_e
            vn, ve = truth.vel_north_mps, truth.vel_east_mps
            fix = self.last_fix
        else:
            self.last_fix = None
            north = east = vn = ve = None
            fix = None
        self.estimate = Estimate(now_s, yaw, gyro[2], gyro, accel, north, east, vn, ve, fix)
        return self.estimate

    def _new_fix(self, truth: VehicleTruth, now_s: float, params: ParamTable) -> None:
        rate_hz = max(1, params.get_int("SIM_GPS_HZ"))
        period = 1.0 / rate_hz
        sigma = params.get("EMU_GPS_DRIFT")
        tau = max(params.get("EMU_GPS_DRIFT_TC"), 1e-3)
        w = self.rng.standard_normal(6)
        a = math.exp(-period / tau)
        q = sigma * math.sqrt(max(0.0, 1.0 - a * a))
        self.drift_n = a * self.drift_n + q * w[0]
        self.drift_e = a * self.drift_e + q * w[1]
        pos_sd = params.get("SIM_GPS_NOISE")
        vel_sd = params.get("EMU_GPS_VNOISE")
        self.last_fix = GpsFix(
            now_s,
            truth.north_m + self.drift_n + pos_sd * w[2],
            truth.east_m + self.drift_e + pos_sd * w[3],
            truth.vel_north_mps + vel_sd * w[4],
            truth.vel_east_mps + vel_sd * w[5])
        self.next_fix_s = (self.next_fix_s + period) if self.next_fix_s + period > now_s else now_s + period
