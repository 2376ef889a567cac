"""The emulated vehicle's failsafes: the radio (throttle) and GCS failsafes with
their FS_ACTION, and the EKF failsafe. Pure: each check reads the vehicle's state at
its now_s and acts on it (mode changes, disarming, STATUSTEXT), as Rover's loop does.

ArduPilot sources followed (paths in the ArduPilot repository):
  Rover/radio.cpp (read_radio, radio_failsafe_check), Rover/Rover.cpp
  (gcs_failsafe_check), Rover/failsafe.cpp (failsafe_trigger), Rover/ekf_check.cpp.
Simplifications are listed in docs/autopilot-emulator.md.
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum
from typing import TYPE_CHECKING

from .mode_numbers import REQUIRES_POSITION, ModeNumber
from .status_text import SEV_CRITICAL, SEV_INFO, SEV_WARNING

if TYPE_CHECKING:
    from .vehicle import Vehicle

FAILSAFE_EVENT_THROTTLE = 1 << 0
FAILSAFE_EVENT_GCS = 1 << 1


class FailsafeAction(IntEnum):
    NONE = 0
    RTL = 1
    HOLD = 2
    SMARTRTL = 3
    SMARTRTL_HOLD = 4
    TERMINATE = 5
    LOITER_HOLD = 6


@dataclass
class Failsafe:
    bits: int = 0
    triggered: int = 0
    start_time_s: float = 0.0
    last_valid_rc_s: float = 0.0
    ekf: bool = False
    ekf_bad_count: int = 0
    ekf_last_check_s: float = -1.0


def read_radio(v: Vehicle) -> None:
    """Rover::read_radio: take the RC input, then the radio failsafe on the throttle channel."""
    if v.rc.read_input(v.now_s, v.params):
        v.failsafe.last_valid_rc_s = v.now_s
    _radio_failsafe_check(v, v.rc.radio_in[v.params.get_int("RCMAP_THROTTLE") - 1])


def _radio_failsafe_check(v: Vehicle, pwm: int) -> None:
    if not v.params.get_int("FS_THR_ENABLE"):
        return
    failed = pwm < v.params.get_int("FS_THR_VALUE")
    if v.now_s - v.failsafe.last_valid_rc_s > 0.5:
        failed = True
    _failsafe_trigger(v, FAILSAFE_EVENT_THROTTLE, "Radio", failed)


def gcs_failsafe_check(v: Vehicle) -> None:
    if not v.params.get_int("FS_GCS_ENABLE"):
        return
    if v.gcs_last_seen_s is None:
        return   # never seen the GCS: never failsafe for not seeing it
    timeout_s = max(0.0, v.params.get("FS_GCS_TIMEOUT"))
    _failsafe_trigger(v, FAILSAFE_EVENT_GCS, "GCS",
                      (v.now_s - v.gcs_last_seen_s) >= timeout_s)


def _failsafe_trigger(v: Vehicle, ftype: int, name: str, on: bool) -> None:
    fs = v.failsafe
    old_bits = fs.bits
    fs.bits = (fs.bits | ftype) if on else (fs.bits & ~ftype)
    if old_bits == 0 and fs.bits != 0:
        fs.start_time_s = v.now_s
    if fs.triggered != 0 and fs.bits == 0:
        v.send_text(SEV_INFO, f"{name} Failsafe Cleared")
    fs.triggered &= fs.bits
    active_in_hold = bool(v.params.get_int("FS_OPTIONS") & 1)
    if (fs.triggered == 0 and fs.bits != 0
            and (v.now_s - fs.start_time_s) > v.params.get("FS_TIMEOUT")
            and v.mode != ModeNumber.RTL
            and (v.mode != ModeNumber.HOLD or active_in_hold)):
        fs.triggered = fs.bits
        v.send_text(SEV_WARNING, f"{name} Failsafe")
        v.rc.clear_overrides()
        _do_failsafe_action(v, v.params.get_int("FS_ACTION"))


def _do_failsafe_action(v: Vehicle, action: int) -> None:
    if action == FailsafeAction.NONE:
        return
    if action == FailsafeAction.TERMINATE:
        v.disarm()
        return
    if action == FailsafeAction.LOITER_HOLD:
        if not v.set_mode(ModeNumber.LOITER, "FAILSAFE"):
            v.set_mode(ModeNumber.HOLD, "FAILSAFE")
        return
    if action in (FailsafeAction.SMARTRTL, FailsafeAction.SMARTRTL_HOLD):
        # SmartRTL is not emulated: its enter fails and ArduPilot falls through
        if action == FailsafeAction.SMARTRTL_HOLD:
            v.set_mode(ModeNumber.HOLD, "FAILSAFE")
            return
        action = FailsafeAction.RTL
    if action == FailsafeAction.RTL:
        if v.set_mode(ModeNumber.RTL, "FAILSAFE"):
            return
    v.set_mode(ModeNumber.HOLD, "FAILSAFE")


def ekf_check(v: Vehicle) -> None:
    """Rover/ekf_check.cpp at 10 Hz: 10 bad checks in a row -> EKF failsafe.
    'Bad' is modelled as: origin set but no GPS position any more."""
    fs = v.failsafe
    if fs.ekf_last_check_s >= 0 and v.now_s - fs.ekf_last_check_s < 0.1 - 1e-9:
        return
    fs.ekf_last_check_s = v.now_s
    if not v.origin_set:
        return
    if not v.armed or v.params.get("FS_EKF_THRESH") <= 0:
        fs.ekf_bad_count = 0
        if fs.ekf:
            fs.ekf = False
            v.send_text(SEV_CRITICAL, "EKF failsafe cleared")
        return
    bad = v.est is None or not v.est.has_position
    if bad:
        fs.ekf_bad_count = min(fs.ekf_bad_count + 1, 10)
        if fs.ekf_bad_count >= 10 and not fs.ekf:
            fs.ekf = True
            v.send_text(SEV_CRITICAL, "EKF failsafe!")
            if v.mode in REQUIRES_POSITION and v.params.get_int("FS_EKF_ACTION") == 1:
                v.set_mode(ModeNumber.HOLD, "EKF_FAILSAFE")
    else:
        fs.ekf_bad_count = max(fs.ekf_bad_count - 1, 0)
        if fs.ekf_bad_count == 0 and fs.ekf:
            fs.ekf = False
            v.send_text(SEV_CRITICAL, "EKF failsafe cleared")
