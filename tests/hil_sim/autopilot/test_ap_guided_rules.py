"""GUIDED acceptance rules of Rover (Rover/GCS_Mavlink.cpp, Rover/mode_guided.cpp)."""
import math

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import (TYPE_MASK_VELOCITY, TYPE_MASK_VELOCITY_VZ, TYPE_MASK_YAW, TYPE_MASK_YAW_RATE,
                        Runner, make_core, spt_velocity, still_truth)
from hil_sim.autopilot.mode_numbers import ModeNumber
from hil_sim.autopilot.vehicle import GuidedSub


def guided_armed(**params) -> Runner:
    r = Runner(make_core(**params))
    r.run(0.2)
    assert r.set_mode(15) == mav.MAV_RESULT_ACCEPTED
    assert r.arm() == mav.MAV_RESULT_ACCEPTED
    return r


def test_velocity_target_ignored_unless_guided():
    r = Runner(make_core())
    r.run(0.2)
    r.arm()
    r.send(spt_velocity(1.5, 0.0))
    assert r.core.vehicle.mode == ModeNumber.MANUAL
    assert not r.core.vehicle.guided.have_attitude_target
    # entering GUIDED afterwards starts from loiter (boat), not from the stale message
    r.set_mode(15)
    assert r.core.vehicle.guided.sub == GuidedSub.LOITER


def test_velocity_target_moves_boat_only_when_armed():
    r = Runner(make_core())
    r.run(0.2)
    r.set_mode(15)
    r.send(spt_velocity(1.5, 0.0))
    pwm = r.run(0.5)
    assert r.core.vehicle.guided.sub == GuidedSub.HEADING_AND_SPEED   # stored, as Rover does
    assert (pwm[0], pwm[2]) == (1500, 1500)                          # but disarmed: trim
    r.arm()
    r.send(spt_velocity(1.5, 0.0))
    pwm = r.run(0.5)
    assert pwm[0] > 1600 and pwm[2] > 1600


@pytest.mark.parametrize("mask,accepted", [
    (TYPE_MASK_VELOCITY, True),             # 0x0DE7: Rover docs "use velocity"
    (TYPE_MASK_VELOCITY_VZ, True),          # vz not ignored: Rover only looks at x/y bits
    (0x0C07, False),                        # acceleration not ignored -> no branch matches
    (0x0D87, True),                         # only AFX ignored: Rover's ACC_IGNORE is "any of x/y"
    (0x0DEF, False),                        # VX ignored: both x and y velocity are required
    (0x0DF7, False),                        # VY ignored
])
def test_type_mask_rules(mask, accepted):
    r = guided_armed()
    r.send(spt_velocity(1.0, 1.0, type_mask=mask))
    g = r.core.vehicle.guided
    assert (g.sub == GuidedSub.HEADING_AND_SPEED and g.have_attitude_target) == accepted
    if accepted:
        assert g.desired_yaw_rad == pytest.approx(math.pi / 4)
        assert g.desired_speed_mps == pytest.approx(math.sqrt(2.0))


def test_speed_is_limited_to_wp_speed():
    r = guided_armed(WP_SPEED=1.2)
    r.send(spt_velocity(3.0, 0.0))
    assert r.core.vehicle.guided.desired_speed_mps == pytest.approx(1.2)


def test_yaw_only_and_yaw_rate_only_masks():
    r = guided_armed()
    r.send(spt_velocity(0, 0, type_mask=TYPE_MASK_YAW, yaw=1.0))
    g = r.core.vehicle.guided
    assert g.sub == GuidedSub.HEADING_AND_SPEED and g.desired_yaw_rad == pytest.approx(1.0)
    assert g.desired_speed_mps == 0.0
    r.send(spt_velocity(0, 0, type_mask=TYPE_MASK_YAW_RATE, yaw_rate=0.3))
    assert g.sub == GuidedSub.TURN_RATE_AND_SPEED and g.desired_yaw_rate_radps == pytest.approx(0.3)


def test_velocity_with_yaw_uses_yaw_and_vx_sign_reverses():
    r = guided_armed()
    # velocity + yaw: heading from the yaw field, direction from the sign of vx
    r.send(spt_velocity(-1.0, 0.0, type_mask=0x09C7, yaw=0.5))
    g = r.core.vehicle.guided
    assert g.desired_yaw_rad == pytest.approx(0.5)
    assert g.desired_speed_mps == pytest.approx(-1.0)


def test_frames():
    heading = 0.5
    r = Runner(make_core(), truth=lambda t: still_truth(t, heading=heading))
    r.run(0.2)
    r.set_mode(15)
    r.arm()
    # BODY_NED: velocity direction is relative to the boat's heading
    r.send(spt_velocity(1.0, 0.0, frame=mav.MAV_FRAME_BODY_NED))
    assert r.core.vehicle.guided.desired_yaw_rad == pytest.approx(heading, abs=1e-6)
    r.send(spt_velocity(1.0, 0.0, frame=mav.MAV_FRAME_BODY_OFFSET_NED))
    assert r.core.vehicle.guided.desired_yaw_rad == pytest.approx(heading, abs=1e-6)
    # LOCAL_NED: north is north
    r.send(spt_velocity(1.0, 0.0, frame=mav.MAV_FRAME_LOCAL_NED))
    assert r.core.vehicle.guided.desired_yaw_rad == pytest.approx(0.0, abs=1e-6)
    # a global frame is not accepted by SET_POSITION_TARGET_LOCAL_NED
    r.send(spt_velocity(0.0, 1.0, frame=mav.MAV_FRAME_GLOBAL))
    assert r.core.vehicle.guided.desired_yaw_rad == pytest.approx(0.0, abs=1e-6)


def test_message_for_other_system_is_ignored():
    r = guided_armed()
    r.send(spt_velocity(1.0, 0.0, target=7))
    assert r.core.vehicle.guided.sub == GuidedSub.LOITER


def test_no_ekf_origin_without_gps_ignores_targets():
    r = Runner(make_core(gps=False))
    r.run(0.2)
    assert r.set_mode(15) == mav.MAV_RESULT_ACCEPTED     # allowed while disarmed
    r.send(spt_velocity(1.0, 0.0))
    assert not r.core.vehicle.guided.have_attitude_target
    assert r.arm() == mav.MAV_RESULT_FAILED
    assert "PreArm: Need Position Estimate" in r.texts()


def test_guided_target_timeout_stops_boat():
    r = guided_armed()
    r.send(spt_velocity(1.5, 0.0))
    r.run(2.9)
    assert r.core.vehicle.guided.have_attitude_target
    r.run(0.3)   # > 3 s (Rover's fixed GUIDED timeout) since the last target
    assert "target not received last 3secs, stopping" in r.texts()
    assert r.core.vehicle.guided.sub == GuidedSub.LOITER    # a boat holds position
    # the desired speed ramps down at ATC_ACCEL_MAX (1 m/s/s), then the stop controller
    # outputs zero thrust at the loiter point
    pwm = r.run(2.0)
    assert r.core.vehicle.motors.throttle == 0.0
    assert abs(pwm[0] - 1500) <= 5 and abs(pwm[2] - 1500) <= 5   # only heading-hold steering


def test_guided_timeout_on_rover_frame_stops_instead_of_loiter():
    r = guided_armed(FRAME_CLASS=1)
    r.send(spt_velocity(1.5, 0.0))
    r.run(3.2)
    # Rover (not boat): the submode stays, the target is dropped and stop_vehicle() runs
    assert not r.core.vehicle.guided.have_attitude_target
    assert r.core.vehicle.guided.sub == GuidedSub.HEADING_AND_SPEED
    r.run(2.0)
    assert r.core.vehicle.motors.throttle == 0.0 and r.core.vehicle.motors.steering == 0.0


def test_guided_timeout_is_fixed_as_in_rover():
    # Rover has no GUID_TIMEOUT parameter: the emulator refuses the name
    r = guided_armed()
    assert "GUID_TIMEOUT" not in r.core.params
    with pytest.raises(KeyError, match="GUID_TIMEOUT"):
        r.core.params.set("GUID_TIMEOUT", 1.0)
    r.send(spt_velocity(1.5, 0.0))
    r.run(2.9)
    assert "target not received last 3secs, stopping" not in r.texts()


def test_set_attitude_target_rules():
    r = guided_armed(WP_SPEED=2.0)

    def att(type_mask, q=(1, 0, 0, 0), yaw_rate=0.0, thrust=0.5):
        return mav.MAVLink_set_attitude_target_message(0, 1, 1, type_mask, list(q), 0.0, 0.0,
                                                       yaw_rate, thrust)
    g = r.core.vehicle.guided
    # thrust ignored -> whole message ignored
    r.send(att(0b01000111, thrust=1.0))
    assert g.sub == GuidedSub.LOITER
    # heading from the quaternion (yaw rate ignored), speed = thrust * WP_SPEED
    yaw = 1.2
    q = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))
    r.send(att(0b00000111, q=q, thrust=0.5))
    assert g.sub == GuidedSub.HEADING_AND_SPEED
    assert g.desired_yaw_rad == pytest.approx(yaw, abs=1e-6)
    assert g.desired_speed_mps == pytest.approx(1.0)
    # yaw rate used when not ignored; thrust clipped to [-1, 1]
    r.send(att(0b00000011, yaw_rate=0.4, thrust=-3.0))
    assert g.sub == GuidedSub.TURN_RATE_AND_SPEED
    assert g.desired_yaw_rate_radps == pytest.approx(0.4)
    assert g.desired_speed_mps == pytest.approx(-2.0)


def test_set_attitude_target_ignored_outside_guided():
    r = Runner(make_core())
    r.run(0.1)
    r.send(mav.MAVLink_set_attitude_target_message(0, 1, 1, 0b111, [1, 0, 0, 0], 0, 0, 0, 0.5))
    assert not r.core.vehicle.guided.have_attitude_target
