"""Which autopilot telemetry the boat refuses to use: NaN, infinite, or no value a boat has."""
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from onboard.link.message_checks import non_finite_field, telemetry_fault


def attitude(yaw=0.5, yawspeed=0.1, roll=0.0):
    return mav.MAVLink_attitude_message(1000, roll, 0.0, yaw, 0.0, 0.0, yawspeed)


def local_position(x=1.0, y=2.0, vx=0.5, vy=0.0):
    return mav.MAVLink_local_position_ned_message(1000, x, y, 0.0, vx, vy, 0.0)


def test_good_telemetry_passes():
    assert telemetry_fault(attitude()) is None
    assert telemetry_fault(local_position()) is None
    assert telemetry_fault(mav.MAVLink_raw_imu_message(1, 1, 2, 3, 4, 5, 6, 7, 8, 9, 0, 0)) is None


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
@pytest.mark.parametrize("make, field", [
    (lambda b: attitude(yaw=b), "ATTITUDE.yaw"), (lambda b: attitude(yawspeed=b), "ATTITUDE.yawspeed"),
    (lambda b: attitude(roll=b), "ATTITUDE.roll"), (lambda b: local_position(x=b), "LOCAL_POSITION_NED.x"),
    (lambda b: local_position(vy=b), "LOCAL_POSITION_NED.vy"),
])
def test_non_finite_fields_are_named(make, field, bad):
    assert telemetry_fault(make(bad)).startswith(field + " is ")


@pytest.mark.parametrize("msg, field", [
    (attitude(yaw=7.0), "ATTITUDE.yaw"), (attitude(yawspeed=-1e6), "ATTITUDE.yawspeed"),
    (local_position(x=3e7), "LOCAL_POSITION_NED.x"), (local_position(vx=400.0), "LOCAL_POSITION_NED.vx"),
])
def test_values_no_boat_has_are_refused(msg, field):
    assert telemetry_fault(msg).startswith(field + " is ")


def test_float_arrays_and_chosen_fields():
    q_nan = mav.MAVLink_set_attitude_target_message(0, 1, 1, 0, [1.0, math.nan, 0.0, 0.0], 0, 0, 0, 0.5)
    assert non_finite_field(q_nan) == "q"
    pose = mav.MAVLink_vision_position_estimate_message(1, 1.0, 2.0, 0.0, math.nan, math.nan, math.nan,
                                                        [math.nan] + [0.0] * 20, 0)
    assert non_finite_field(pose, ("x", "y")) is None and non_finite_field(pose) == "roll"
