"""RC override / MANUAL_CONTROL acceptance, RC_OVERRIDE_TIME, failsafes."""
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import Runner, make_core, rc_override, spt_velocity
from hil_sim.autopilot.failsafes import FAILSAFE_EVENT_THROTTLE
from hil_sim.autopilot.mode_numbers import ModeNumber
from hil_sim.autopilot.telemetry import heartbeat


def manual_armed(**params) -> Runner:
    r = Runner(make_core(**params))
    r.run(0.2)
    assert r.arm() == mav.MAV_RESULT_ACCEPTED
    return r


def test_rc_override_from_gcs_sysid_drives_skid_mixer():
    r = manual_armed()
    r.send(rc_override(ch1=1500, ch3=1700))          # 50 % throttle, no steering
    pwm = r.run(0.1)
    assert (pwm[0], pwm[2]) == (1700, 1700)
    r.send(rc_override(ch1=1900, ch3=1500))          # full right turn in place
    pwm = r.run(0.1)
    assert (pwm[0], pwm[2]) == (1900, 1100)


def test_rc_override_from_other_sysid_is_ignored():
    r = manual_armed()
    r.send(rc_override(ch1=1900, ch3=1900), src_sys=255)   # SYSID_MYGCS is 1, not 255
    pwm = r.run(0.2)
    assert (pwm[0], pwm[2]) == (1500, 1500)
    assert r.core.vehicle.rc.override_value[2] == 0


def test_sysid_mygcs_255_accepts_only_255():
    r = manual_armed(SYSID_MYGCS=255)
    r.send(rc_override(ch3=1900), src_sys=1)
    assert r.run(0.1)[0] == 1500
    r.send(rc_override(ch3=1900), src_sys=255)
    assert r.run(0.1)[0] == 1900


def test_manual_control_rules():
    r = manual_armed()
    def mc(x=0, y=0, z=0, r_=0, target=1):
        return mav.MAVLink_manual_control_message(target, x, y, z, r_, 0)
    r.send(mc(y=0, z=500), src_sys=42)               # wrong GCS sysid
    assert r.run(0.1)[0] == 1500
    r.send(mc(y=0, z=500, target=3))                 # aimed at another vehicle
    assert r.run(0.1)[0] == 1500
    r.send(mc(y=0, z=500))                           # z = +500 -> 1700 us on throttle
    pwm = r.run(0.1)
    assert (pwm[0], pwm[2]) == (1700, 1700)
    assert r.core.vehicle.rc.radio_in[2] == 1700


def test_reverse_throttle_flips_steering_direction():
    r = manual_armed()
    r.send(rc_override(ch1=1600, ch3=1300))          # reverse with right stick
    pwm = r.run(0.1)
    # PILOT_STEER_TYPE 0: steering is reversed when backing up, so the left side
    # gets the larger reverse command
    assert pwm[0] < pwm[2] < 1500


def test_rc_override_time_zero_disables_overrides():
    r = manual_armed(RC_OVERRIDE_TIME=0)
    r.send(rc_override(ch3=1900))
    assert r.run(0.2)[0] == 1500


def test_rc_override_expires_per_channel_and_radio_failsafe_stops():
    # SIM_RC_FAIL 1: the receiver gives no pulses, the overrides are the only input
    r = manual_armed(FS_THR_ENABLE=1, RC_OVERRIDE_TIME=1.0, SIM_RC_FAIL=1)
    rc = r.core.vehicle.rc
    r.send(rc_override(ch1=1600, ch3=1700))
    r.run(0.5)
    assert rc.has_override(0, r.t, r.core.params)
    for _ in range(12):                               # keep refreshing ch3 only
        r.send(rc_override(ch3=1700))
        r.run(0.1)
    assert not rc.has_override(0, r.t, r.core.params)  # ch1 expired after RC_OVERRIDE_TIME
    assert rc.has_override(2, r.t, r.core.params)
    # no receiver to fall back to: the expired channel keeps its last value
    assert rc.radio_in[0] == 1600
    # stop all overrides: 0.5 s later the radio failsafe zeroes the pilot input
    r.run(0.4)
    assert r.pwm[0] != 1500
    r.run(0.2)
    assert r.core.vehicle.failsafe.bits & FAILSAFE_EVENT_THROTTLE
    assert (r.pwm[0], r.pwm[2]) == (1500, 1500)
    # and after FS_TIMEOUT (1.5 s) the failsafe action (FS_ACTION 2 = Hold)
    r.run(1.6)
    assert r.core.vehicle.mode == ModeNumber.HOLD
    assert "Radio Failsafe" in r.texts()


def test_an_expired_override_gives_way_to_the_receivers_resting_sticks():
    """SITL's receiver (sticks at rest) is there: RC_OVERRIDE_TIME after the last
    override the pods stop, with no failsafe (the radio is fine)."""
    r = manual_armed(RC_OVERRIDE_TIME=1.0)
    rc = r.core.vehicle.rc
    r.send(rc_override(ch1=1600, ch3=1800))
    sent_at = r.t
    r.run(0.9)
    assert r.pwm[0] > 1500 and r.pwm[2] > 1500
    r.run(1.0 - (r.t - sent_at) + 0.04)
    assert (rc.radio_in[0], rc.radio_in[2]) == (1500, 1500)
    assert (r.pwm[0], r.pwm[2]) == (1500, 1500)
    assert r.core.vehicle.failsafe.bits == 0 and r.core.vehicle.mode == ModeNumber.MANUAL
    assert rc.radio_in[7] == 1800 and rc.radio_in[6] == 1000   # SITL's ch8 and ch7 at rest


def test_no_rc_and_fs_thr_enable_triggers_at_boot():
    # a receiver that gives no pulses with FS_THR_ENABLE=1 is a radio failsafe from boot
    r = Runner(make_core(FS_THR_ENABLE=1, SIM_RC_FAIL=1))
    r.run(2.0)
    assert r.core.vehicle.mode == ModeNumber.HOLD
    assert heartbeat(r.core).system_status == mav.MAV_STATE_CRITICAL


def test_a_receiver_at_rest_keeps_guided_out_of_the_radio_failsafe():
    r = Runner(make_core(FS_THR_ENABLE=1))
    r.run(0.2)
    r.set_mode(15)
    r.arm()
    r.run(3.0)
    assert r.core.vehicle.mode == ModeNumber.GUIDED and r.core.vehicle.failsafe.bits == 0


def test_gcs_failsafe_after_fs_gcs_timeout_plus_fs_timeout():
    # the radio check off: with it on, the action is announced by whichever check
    # runs first in the loop ("Radio Failsafe"), as Rover's failsafe_trigger does
    r = Runner(make_core(FS_GCS_ENABLE=1, FS_GCS_TIMEOUT=5.0, FS_TIMEOUT=1.5, FS_THR_ENABLE=0))
    r.run(0.2)
    r.set_mode(15)
    r.arm()
    hb = mav.MAVLink_heartbeat_message(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID,
                                       0, 0, 0, 3)
    last_hb = None
    for _ in range(20):
        r.send(hb)
        last_hb = r.t
        r.send(spt_velocity(1.0, 0.0))
        r.run(0.1)
    r.run(5.0 + 1.5 - 0.3 - (r.t - last_hb))
    assert r.core.vehicle.mode == ModeNumber.GUIDED
    r.run(0.6)
    assert r.core.vehicle.mode == ModeNumber.HOLD
    assert "GCS Failsafe" in r.texts()
    # heartbeats return: the failsafe clears (the mode stays HOLD)
    r.send(hb)
    r.run(0.2)
    assert "GCS Failsafe Cleared" in r.texts()
    assert r.core.vehicle.mode == ModeNumber.HOLD


def test_heartbeat_from_other_sysid_does_not_count_as_gcs():
    r = Runner(make_core(FS_GCS_ENABLE=1))
    hb = mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3)
    r.send(hb, src_sys=200)
    r.run(10.0)
    assert r.core.vehicle.gcs_last_seen_s is None
    assert r.core.vehicle.failsafe.bits == 0


@pytest.mark.parametrize("action,mode", [(0, ModeNumber.MANUAL), (1, ModeNumber.RTL),
                                         (2, ModeNumber.HOLD), (3, ModeNumber.RTL),
                                         (4, ModeNumber.HOLD), (6, ModeNumber.LOITER)])
def test_fs_action(action, mode):
    r = Runner(make_core(FS_GCS_ENABLE=1, FS_GCS_TIMEOUT=1.0, FS_ACTION=action))
    r.run(0.1)
    r.arm()
    r.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    r.run(3.0)
    assert r.core.vehicle.mode == mode


def test_fs_action_terminate_disarms():
    r = Runner(make_core(FS_GCS_ENABLE=1, FS_GCS_TIMEOUT=1.0, FS_ACTION=5))
    r.run(0.1)
    r.arm()
    r.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    r.run(3.0)
    assert not r.core.vehicle.armed


def test_failsafe_action_not_taken_in_hold():
    r = Runner(make_core(FS_GCS_ENABLE=1, FS_GCS_TIMEOUT=1.0, FS_ACTION=1))
    r.run(0.1)
    r.set_mode(4)
    r.send(mav.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3))
    r.run(3.0)
    assert r.core.vehicle.mode == ModeNumber.HOLD
    assert "GCS Failsafe" not in r.texts()


def test_gps_loss_in_guided_triggers_ekf_failsafe_hold():
    r = Runner(make_core())
    r.run(0.2)
    r.set_mode(15)
    r.arm()
    r.core.params.set("SIM_GPS_DISABLE", 1)
    r.run(0.5)
    assert r.core.vehicle.mode == ModeNumber.GUIDED
    r.run(1.0)
    assert r.core.vehicle.mode == ModeNumber.HOLD
    assert "EKF failsafe!" in r.texts()


def _field_failsafe_values() -> dict[str, float]:
    """The FS_* and RC_OVERRIDE_TIME of the field template (a template: other lines
    hold placeholders)."""
    from pathlib import Path
    template = Path(__file__).resolve().parents[3] / "firmware_params" / "bay-field.template.parm"
    field = {}
    for line in template.read_text().splitlines():
        words = line.split("#")[0].split()
        if len(words) == 2 and (words[0].startswith("FS_") or words[0] == "RC_OVERRIDE_TIME"):
            field[words[0]] = float(words[1])
    return field


def test_the_simulated_bay_runs_the_field_files_failsafe_values():
    from hil_sim.autopilot.params import default_params_path
    from onboard.field.parm_file import read_parm_file
    field = _field_failsafe_values()
    assert {"FS_ACTION", "FS_TIMEOUT", "FS_GCS_ENABLE", "FS_GCS_TIMEOUT", "FS_THR_ENABLE",
            "RC_OVERRIDE_TIME"} <= set(field)
    sitl = {p.name: p.value for p in read_parm_file(default_params_path())}
    assert {name: sitl.get(name) for name in field} == field


def test_the_boats_failsafe_times_are_the_field_files():
    """The boat tells a failsafe on a slow link by these two (onboard/link/config.py)."""
    from onboard.link.config import AutopilotConfig
    field = _field_failsafe_values()
    ap = AutopilotConfig(url="udpout:127.0.0.1:14550", system_id=1)
    assert ap.link_failsafe_s == field["FS_GCS_TIMEOUT"] + field["FS_TIMEOUT"]
    assert ap.reclaim_round_trip_s == field["RC_OVERRIDE_TIME"]
