"""ExternalNav: a companion's VISION_POSITION_ESTIMATE as the autopilot's position,
what ArduPilot Rover's EKF3 does with `EK3_SRC1_POSXY 6` and `VISO_TYPE 1`.
Pure: messages and sim time in, the position and status texts out.

ArduPilot sources followed (4.5/4.6):
- libraries/GCS_MAVLink/GCS_Common.cpp `handle_vision_position_estimate`,
  `handle_common_vision_position_estimate_data`: the message's time stamp goes
  through the link's jitter correction (libraries/AP_RTC/JitterCorrection.cpp,
  500 ms maximum lag, 100 samples to converge); posErr =
  cbrt(cov[0]^2 + cov[6]^2 + cov[11]^2) when cov[0] is not NaN, else 0.
- libraries/AP_VisualOdom/AP_VisualOdom_MAV.cpp `handle_pose_estimate`: positions
  scaled by VISO_SCALE, posErr kept within [VISO_POS_M_NSE, 100] m, the estimate
  dropped when its quality (0 for VISION_POSITION_ESTIMATE) is below
  VISO_QUAL_MIN; AP_VisualOdom_Backend `healthy()`: a message within the last
  300 ms (the pre-arm check "VisOdom: not healthy").
- libraries/AP_NavEKF3/AP_NavEKF3_Measurements.cpp `writeExtNavData`: at most one
  measurement per 20 ms (extNavIntervalMin_ms), its time moved back by
  VISO_DELAY_MS.
- libraries/AP_NavEKF3/AP_NavEKF3_Control.cpp `setAidingMode`: aiding starts at
  the first measurement ("EKF3 IMU0 is using external nav data", "EKF3 IMU0
  initial pos NED = ..."), the position is reset to it; without a measurement for
  posRetryTimeNoVel_ms (7 s, no velocity aiding) the position times out; after
  tiltDriftTimeMax_ms (15 s) aiding stops ("EKF3 IMU0 stopped aiding").

Simplified (docs/autopilot-emulator.md): the measurement is not fused with the
IMU, it *is* the position at its (delayed) time, carried to the present with the
true velocity; no innovation gate (EK3_POS_I_GATE), no VISO_POS_X/Y/Z lever arm,
no VISO_ORIENT rotation, no ExtNav yaw or velocity (VISION_SPEED_ESTIMATE,
ODOMETRY) and no GLOBAL_VISION_POSITION_ESTIMATE / VICON_POSITION_ESTIMATE.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from .params import ParamTable

POSXY_SOURCE_EXTNAV = 6            # EK3_SRC1_POSXY: ExternalNav
VISO_TYPE_NONE = 0
HEALTHY_WITHIN_S = 0.3             # AP_VISUALODOM_TIMEOUT_MS
MIN_INTERVAL_MS = 20               # NavEKF3 extNavIntervalMin_ms
POSITION_TIMEOUT_S = 7.0           # NavEKF3 posRetryTimeNoVel_ms
AIDING_TIMEOUT_S = 15.0            # NavEKF3 tiltDriftTimeMax_ms
POS_ERR_MAX_M = 100.0


class JitterCorrection:
    """libraries/AP_RTC/JitterCorrection.cpp: an off-board time stamp (us) turned
    into local time (us), assuming a message never comes from the future and is
    never older than max_lag_ms."""

    def __init__(self, max_lag_ms: int = 500, convergence_loops: int = 100):
        self.max_lag_us = max_lag_ms * 1000
        self.convergence_loops = convergence_loops
        self.link_offset_us = 0
        self.min_sample_us = 0
        self.initialised = False
        self.min_sample_counter = 0

    def correct(self, offboard_us: int, local_us: int) -> int:
        diff_us = local_us - offboard_us
        if not self.initialised or diff_us < self.link_offset_us:
            self.link_offset_us = diff_us
            self.initialised = True
        estimate_us = offboard_us + self.link_offset_us
        if estimate_us + self.max_lag_us < local_us:
            estimate_us = local_us - self.max_lag_us
            self.link_offset_us = estimate_us - offboard_us
        if self.min_sample_counter == 0:
            self.min_sample_us = diff_us
        self.min_sample_counter += 1
        self.min_sample_us = min(self.min_sample_us, diff_us)
        if self.min_sample_counter == self.convergence_loops:
            self.link_offset_us = self.min_sample_us
            self.min_sample_counter = 0
        return estimate_us


def position_error_m(covariance) -> float:
    """GCS_Common.cpp: the scalar error ArduPilot takes from the message's covariance
    (it squares the variances once more; VISO_POS_M_NSE is what bounds it)."""
    if covariance is None or len(covariance) < 12 or math.isnan(covariance[0]):
        return 0.0
    return (covariance[0] ** 2 + covariance[6] ** 2 + covariance[11] ** 2) ** (1.0 / 3.0)


@dataclass(frozen=True, slots=True)
class ExtNavFix:
    time_s: float          # measurement time on the autopilot clock (delay taken off)
    north_m: float
    east_m: float
    pos_err_m: float


def extnav_selected(params: ParamTable) -> bool:
    return (params.get_int("EK3_SRC1_POSXY") == POSXY_SOURCE_EXTNAV
            and params.get_int("VISO_TYPE") != VISO_TYPE_NONE)


class ExternalNav:
    """The VISO driver and EKF3's ExternalNav aiding state of one autopilot."""

    def __init__(self) -> None:
        self.jitter = JitterCorrection()
        self.last_message_s: float | None = None     # any VISION_POSITION_ESTIMATE (health)
        self.last_accepted_ms: int | None = None     # writeExtNavData rate limit
        self.fix: ExtNavFix | None = None
        self.aiding = False
        self.messages = 0
        self.used = 0
        self.texts: list[str] = []                   # EKF3 status texts (MAV_SEVERITY_INFO)

    def healthy(self, now_s: float) -> bool:
        return self.last_message_s is not None and now_s - self.last_message_s < HEALTHY_WITHIN_S

    def handle_vision_position_estimate(self, usec: int, x: float, y: float, covariance,
                                        now_s: float, params: ParamTable) -> None:
        if params.get_int("VISO_TYPE") == VISO_TYPE_NONE:
            return                                       # no VISO driver: the message is ignored
        self.messages += 1
        corrected_ms = self.jitter.correct(int(usec), int(round(now_s * 1e6))) // 1000
        scale = params.get("VISO_SCALE")
        north, east = x * scale, y * scale
        pos_err = min(max(position_error_m(covariance), params.get("VISO_POS_M_NSE")), POS_ERR_MAX_M)
        self.last_message_s = now_s
        if 0 < params.get_int("VISO_QUAL_MIN"):
            return                                       # VISION_POSITION_ESTIMATE carries quality 0
        if not (math.isfinite(north) and math.isfinite(east)):
            return
        if self.last_accepted_ms is not None and corrected_ms - self.last_accepted_ms < MIN_INTERVAL_MS:
            return
        self.last_accepted_ms = corrected_ms
        delay_ms = max(params.get_int("VISO_DELAY_MS"), 0)
        self.fix = ExtNavFix((corrected_ms - delay_ms) / 1000.0, north, east, pos_err)
        self.used += 1
        if not self.aiding and params.get_int("EK3_SRC1_POSXY") == POSXY_SOURCE_EXTNAV:
            self.aiding = True
            self.texts.append("EKF3 IMU0 is using external nav data")
            self.texts.append(f"EKF3 IMU0 initial pos NED = {north:.1f},{east:.1f},0.0 (m)")

    def update(self, now_s: float) -> None:
        """Per autopilot loop: aiding stops when the measurements stopped long enough."""
        if self.aiding and (self.fix is None or now_s - self.fix.time_s > AIDING_TIMEOUT_S):
            self.aiding = False
            self.fix = None
            self.texts.append("EKF3 IMU0 stopped aiding")

    def position(self, now_s: float, vel_north_mps: float, vel_east_mps: float) -> tuple[float, float] | None:
        """The position now (None: no ExternalNav position, or it timed out), the
        latest measurement carried forward at the given velocity."""
        fix = self.fix
        if not self.aiding or fix is None or now_s - fix.time_s > POSITION_TIMEOUT_S:
            return None
        dt = max(now_s - fix.time_s, 0.0)
        return fix.north_m + vel_north_mps * dt, fix.east_m + vel_east_mps * dt
