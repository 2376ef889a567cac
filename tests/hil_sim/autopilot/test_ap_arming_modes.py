"""Arming, mode changes and their COMMAND_ACK / STATUSTEXT replies."""
from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import Runner, make_core
from hil_sim.autopilot.telemetry import heartbeat
from hil_sim.autopilot.mode_numbers import ModeNumber

ACCEPTED, DENIED, FAILED, UNSUPPORTED = (mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_DENIED,
                                         mav.MAV_RESULT_FAILED, mav.MAV_RESULT_UNSUPPORTED)


def fresh(**params) -> Runner:
    r = Runner(make_core(**params))
    r.run(0.2)
    return r


def test_arm_disarm_and_texts():
    r = fresh()
    assert r.arm() == ACCEPTED and r.core.vehicle.armed
    assert "Throttle armed" in r.texts()
    assert r.arm() == ACCEPTED          # already armed: accepted, no change
    assert r.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED
    assert not r.core.vehicle.armed and "Throttle disarmed" in r.texts()
    assert r.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0) == ACCEPTED   # already disarmed
    assert r.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 0.5) == UNSUPPORTED


def test_arming_refused_wp_speed():
    r = fresh(WP_SPEED=0.0)
    assert r.arm() == FAILED
    assert "PreArm: WP_SPEED too low" in r.texts()
    assert not r.core.vehicle.armed


def test_arming_refused_skid_config():
    r = fresh(SERVO3_FUNCTION=0)
    assert r.arm() == FAILED
    assert "PreArm: check skid steering config" in r.texts()


def test_arming_refused_rc_calibration():
    r = fresh(RC3_MIN=1400)
    assert r.arm() == FAILED
    assert "PreArm: Throttle radio min too high" in r.texts()
    r2 = fresh(RC1_MAX=1600)
    assert r2.arm() == FAILED
    assert "PreArm: Steer radio max too low" in r2.texts()


def test_arming_check_zero_and_force_arm_skip_checks():
    r = fresh(WP_SPEED=0.0, ARMING_CHECK=0)
    assert r.arm() == ACCEPTED
    r2 = fresh(WP_SPEED=0.0)
    assert r2.arm(force=True) == ACCEPTED      # param2 = 2989 forces arming


def test_arming_in_guided_needs_position():
    r = Runner(make_core(gps=False))
    r.run(0.2)
    assert r.set_mode(15) == ACCEPTED          # mode checks are skipped while disarmed
    assert r.arm() == FAILED
    assert "PreArm: Need Position Estimate" in r.texts()
    assert r.set_mode(0) == ACCEPTED
    assert r.arm() == ACCEPTED                 # MANUAL needs no position


def test_mode_change_needing_position_refused_when_armed_without_gps():
    r = Runner(make_core(gps=False))
    r.run(0.2)
    r.arm()
    assert r.set_mode(15) == FAILED
    assert "Flight mode change failed" in r.texts()
    assert r.core.vehicle.mode == ModeNumber.MANUAL
    assert r.set_mode(4) == ACCEPTED


def test_unknown_and_unemulated_modes():
    r = fresh()
    assert r.set_mode(2) == FAILED
    assert "No such mode 2" in r.texts()
    assert r.set_mode(10) == FAILED             # AUTO exists in Rover, not emulated
    assert r.core.vehicle.mode == ModeNumber.MANUAL


def test_do_set_mode_needs_custom_mode_flag():
    r = fresh()
    assert r.command(mav.MAV_CMD_DO_SET_MODE, 0, 15) == DENIED
    assert r.core.vehicle.mode == ModeNumber.MANUAL


def test_set_mode_message_is_acked_with_command_11():
    r = fresh()
    out = r.send(mav.MAVLink_set_mode_message(1, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4))
    acks = [m for m in out if m.get_type() == "COMMAND_ACK"]
    assert acks and acks[0].command == 11 and acks[0].result == ACCEPTED
    assert r.core.vehicle.mode == ModeNumber.HOLD
    # a mode change pushes a heartbeat at once
    hb = [m for m in out if m.get_type() == "HEARTBEAT"]
    assert hb and hb[-1].custom_mode == 4


def test_every_command_long_is_acked_and_unknown_is_unsupported():
    r = fresh()
    assert r.command(mav.MAV_CMD_DO_FENCE_ENABLE, 1) == UNSUPPORTED


def test_command_for_other_system_gets_no_ack():
    r = fresh()
    out = r.send(mav.MAVLink_command_long_message(9, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                                  1, 0, 0, 0, 0, 0, 0))
    assert not [m for m in out if m.get_type() == "COMMAND_ACK"]
    assert not r.core.vehicle.armed


def test_heartbeat_fields():
    r = fresh()
    hb = heartbeat(r.core)
    assert hb.type == mav.MAV_TYPE_SURFACE_BOAT
    assert hb.autopilot == mav.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == 0
    assert hb.base_mode & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert hb.base_mode & mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.system_status == mav.MAV_STATE_ACTIVE
    r.arm()
    r.set_mode(15)
    hb = heartbeat(r.core)
    assert hb.custom_mode == 15
    assert hb.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    assert hb.base_mode & mav.MAV_MODE_FLAG_GUIDED_ENABLED
    assert not hb.base_mode & mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    r.set_mode(4)
    assert heartbeat(r.core).system_status == mav.MAV_STATE_STANDBY


def test_frame_class_rover_reports_ground_rover():
    r = fresh(FRAME_CLASS=1)
    assert heartbeat(r.core).type == mav.MAV_TYPE_GROUND_ROVER


def test_non_skid_output_config_refused_by_emulator():
    # Rover's default SERVO1 26 / SERVO3 70 (steering + throttle) is valid ArduPilot, but
    # this emulator only drives skid steering and says so instead of outputting nothing
    r = fresh(SERVO1_FUNCTION=26, SERVO3_FUNCTION=70)
    assert r.arm() == FAILED
    assert "PreArm: emulator drives skid steering (73/74) only" in r.texts()
    r2 = fresh(SERVO1_FUNCTION=26, SERVO3_FUNCTION=0)
    assert r2.arm() == FAILED
    assert "PreArm: check steering and throttle config" in r2.texts()
