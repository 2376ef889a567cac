"""EKF estimate -> the `OwnState` the controllers already consume
(onboard/control/own_state.py), so they need not know where it came from."""
from __future__ import annotations

import math

from onboard.control.own_state import OwnState

from onboard.angles import wrap_pi

from .ekf import EkfEstimate


def own_state_from_ekf(estimate: EkfEstimate, fresh_position_sigma_m: float = 3.0) -> OwnState:
    """The controllers' view of an EKF estimate.

    Position and velocity are the estimate's (over ground, NED), extrapolated to
    estimate.time_s; heading wrapped to (-pi, pi]; yaw rate bias-free.

    Times: OwnState.age_s() is the controllers' staleness check. A dead-reckoned
    position is as good as fresh while its worst-axis 1-sigma is below
    `fresh_position_sigma_m` (EkfConfig.fresh_position_sigma_m), so position_time_s
    is then estimate.time_s; once it has grown beyond, position_time_s is the time
    of the last accepted position fix (GPS or cube) and the state goes stale as it
    would with raw telemetry. attitude_time_s is the time of the last accepted
    heading (IMU or cube). OwnState has no covariance field; callers that need the
    uncertainty read it from the EkfEstimate.
    """
    if not (isinstance(fresh_position_sigma_m, (int, float)) and fresh_position_sigma_m > 0):
        raise ValueError(f"own_state_from_ekf: fresh_position_sigma_m must be > 0 "
                         f"(got {fresh_position_sigma_m!r})")
    if estimate.position_sigma_m <= fresh_position_sigma_m:
        position_time_s = estimate.time_s
    else:
        position_time_s = (estimate.last_position_fix_s if estimate.last_position_fix_s is not None
                           else -math.inf)
    attitude_time_s = (estimate.last_heading_fix_s if estimate.last_heading_fix_s is not None
                       else -math.inf)
    return OwnState(
        north_m=estimate.north_m,
        east_m=estimate.east_m,
        vel_north_mps=estimate.vel_north_mps,
        vel_east_mps=estimate.vel_east_mps,
        heading_rad=wrap_pi(estimate.heading_rad),
        yaw_rate_radps=estimate.yaw_rate_radps,
        position_time_s=float(position_time_s),
        attitude_time_s=float(attitude_time_s),
    )
