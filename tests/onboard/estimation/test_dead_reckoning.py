"""Coasting through a lost fix: the position carried on, the 1-sigma that grows,
and the speed it allows."""
import math

import pytest

from onboard.config_reader import FieldError
from onboard.control.own_state import AttitudeState, OwnState
from onboard.estimation.dead_reckoning import CoastConfig, coast_sigma_m, coasted_state, speed_factor


def test_the_last_velocity_is_carried_on_with_the_current_heading():
    last = OwnState(10.0, -2.0, 1.2, -0.3, 0.1, 0.0, position_time_s=40.0, attitude_time_s=40.0)
    now = coasted_state(last, AttitudeState(0.4, 0.02, 44.9), 45.0)
    assert (now.north_m, now.east_m) == pytest.approx((16.0, -3.5))
    assert (now.heading_rad, now.yaw_rate_radps, now.position_time_s, now.attitude_time_s) == (0.4, 0.02, 45.0, 44.9)


def test_the_sigma_grows_from_the_fix_and_the_speed_falls_to_zero_between_the_bounds():
    cfg = CoastConfig()
    assert coast_sigma_m(cfg, 0.0) == cfg.fix_sigma_m
    assert coast_sigma_m(cfg, 10.0) == pytest.approx(math.hypot(0.5, 3.0))
    assert speed_factor(cfg, 1.0) == 1.0 and speed_factor(cfg, 5.0) == 0.0
    assert speed_factor(cfg, (cfg.slow_sigma_m + cfg.hold_sigma_m) / 2) == pytest.approx(0.5)


def test_the_bounds_must_be_in_order():
    with pytest.raises(FieldError, match="hold_sigma_m"):
        CoastConfig(slow_sigma_m=3.0, hold_sigma_m=2.0)
