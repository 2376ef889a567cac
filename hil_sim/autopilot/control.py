"""ArduPilot Rover's steering and speed controllers (AR_AttitudeControl) with the
PID they use (AC_PID), in sim time.

Source: libraries/APM_Control/AR_AttitudeControl.cpp (get_turn_rate_from_heading,
get_steering_out_rate, get_throttle_out_speed, get_throttle_out_stop,
get_desired_speed_accel_limited) and libraries/AC_PID/AC_PID.cpp (update_all).
Angles in radians, rates in rad/s, speeds in m/s; outputs -1..1 (may exceed).
"""
from __future__ import annotations

import math


from onboard.angles import wrap_pi

from .params import ParamTable

AR_ATTCONTROL_TIMEOUT_S = 0.2      # AR_ATTCONTROL_TIMEOUT_MS 200
AR_ATTCONTROL_STEER_SPEED_MIN = 1.0
GRAVITY_MSS = 9.80665


def _lpf_alpha(dt_s: float, cutoff_hz: float) -> float:
    """AP_Math calc_lowpass_alpha_dt."""
    if dt_s <= 0.0 or cutoff_hz <= 0.0:
        return 1.0
    rc = 1.0 / (2.0 * math.pi * cutoff_hz)
    return dt_s / (dt_s + rc)


class AcPid:
    """AC_PID::update_all with the error filter (legacy _FILT = FLTE), I-term that
    only grows when not limited, IMAX clamp and feed-forward on the target.
    Target and derivative filters are not modelled (their Rover defaults are 0/off
    for the target; the D gains default to 0)."""

    def __init__(self, prefix: str) -> None:
        self.prefix = prefix
        self.reset()

    def reset(self) -> None:
        self.integrator = 0.0
        self.error = 0.0
        self.derivative = 0.0
        self.reset_filter_flag = True
        self.target = 0.0
        self.p = self.i = self.d = self.ff = 0.0

    def reset_i(self) -> None:
        self.integrator = 0.0

    def reset_filter(self) -> None:
        self.reset_filter_flag = True

    def update_all(self, target: float, measurement: float, dt_s: float, limit: bool,
                   params: ParamTable) -> float:
        kp = params.get(self.prefix + "P")
        ki = params.get(self.prefix + "I")
        kd = params.get(self.prefix + "D")
        kff = params.get(self.prefix + "FF")
        imax = params.get(self.prefix + "IMAX")
        filt_hz = params.get(self.prefix + "FILT")
        if math.isnan(target) or math.isinf(target) or math.isnan(measurement) or math.isinf(measurement):
            return 0.0
        self.target = target
        new_error = target - measurement
        if self.reset_filter_flag:
            self.reset_filter_flag = False
            self.error = new_error
            self.derivative = 0.0
        else:
            prev = self.error
            self.error += _lpf_alpha(dt_s, filt_hz) * (new_error - self.error)
            if dt_s > 0.0:
                self.derivative = (self.error - prev) / dt_s
        # AC_PID::update_i: integrate unless limited and the error would grow the integrator
        if ki != 0.0 and dt_s > 0.0:
            if not limit or (self.integrator > 0 and self.error < 0) or (self.integrator < 0 and self.error > 0):
                self.integrator += self.error * ki * dt_s
                self.integrator = max(-imax, min(imax, self.integrator))
        else:
            self.integrator = 0.0
        self.p = self.error * kp
        self.i = self.integrator
        self.d = self.derivative * kd
        self.ff = target * kff
        return self.p + self.i + self.d

    def get_ff(self) -> float:
        return self.ff


class AttitudeControl:
    """AR_AttitudeControl for a boat: heading -> turn rate -> steering, speed -> throttle.

    The vehicle state it needs comes from the emulated AHRS each call:
    yaw_rad, yaw_rate_radps, forward_speed_mps (None when there is no velocity
    estimate, e.g. no GPS)."""

    def __init__(self) -> None:
        self.steer_rate_pid = AcPid("ATC_STR_RAT_")
        self.speed_pid = AcPid("ATC_SPEED_")
        self.steer_turn_last_s: float | None = None
        self.desired_turn_rate = 0.0
        self.speed_last_s: float | None = None
        self.desired_speed = 0.0
        self.stop_last_s: float | None = None
        self.throttle_limit_low = False
        self.throttle_limit_high = False
        self.steering_limit_left = False
        self.steering_limit_right = False

    # --- steering
    def turn_rate_from_heading(self, heading_rad: float, yaw_rad: float, rate_max_rads: float,
                               params: ParamTable) -> float:
        yaw_error = wrap_pi(heading_rad - yaw_rad)
        desired_rate = params.get("ATC_STR_ANG_P") * yaw_error
        if rate_max_rads > 0:
            desired_rate = max(-rate_max_rads, min(rate_max_rads, desired_rate))
        acc_max = params.get("ATC_STR_ACC_MAX")
        if acc_max > 0:
            # slow the rate so the vehicle can stop turning at the heading without overshoot
            rate_lim = math.sqrt(2.0 * abs(yaw_error) * math.radians(acc_max))
            desired_rate = max(-rate_lim, min(rate_lim, desired_rate))
        return desired_rate

    def steering_out_heading(self, heading_rad: float, rate_max_rads: float, yaw_rad: float,
                             yaw_rate_radps: float, forward_speed_mps: float | None,
                             limit_left: bool, limit_right: bool, now_s: float, dt_s: float,
                             params: ParamTable) -> float:
        desired_rate = self.turn_rate_from_heading(heading_rad, yaw_rad, rate_max_rads, params)
        return self.steering_out_rate(desired_rate, yaw_rate_radps, forward_speed_mps,
                                      limit_left, limit_right, now_s, dt_s, params)

    def steering_out_rate(self, desired_rate: float, yaw_rate_radps: float,
                          forward_speed_mps: float | None, limit_left: bool, limit_right: bool,
                          now_s: float, dt_s: float, params: ParamTable) -> float:
        dt_s = max(0.0, min(1.0, dt_s))
        self.steering_limit_left = limit_left
        self.steering_limit_right = limit_right
        if self.steer_turn_last_s is None or (now_s - self.steer_turn_last_s) > AR_ATTCONTROL_TIMEOUT_S:
            self.steer_rate_pid.reset_filter()
            self.steer_rate_pid.reset_i()
            self.desired_turn_rate = yaw_rate_radps
        self.steer_turn_last_s = now_s

        acc_max = params.get("ATC_STR_ACC_MAX")
        if acc_max > 0:
            change_max = math.radians(acc_max) * dt_s
            if desired_rate <= self.desired_turn_rate - change_max:
                self.steering_limit_left = True
            if desired_rate >= self.desired_turn_rate + change_max:
                self.steering_limit_right = True
            desired_rate = max(self.desired_turn_rate - change_max,
                               min(self.desired_turn_rate + change_max, desired_rate))
        self.desired_turn_rate = desired_rate

        rate_max = params.get("ATC_STR_RAT_MAX")
        if rate_max > 0:
            r = math.radians(rate_max)
            if self.desired_turn_rate <= -r:
                self.steering_limit_left = True
            if self.desired_turn_rate >= r:
                self.steering_limit_right = True
            self.desired_turn_rate = max(-r, min(r, self.desired_turn_rate))

        if forward_speed_mps is not None:
            # lateral acceleration (ATC_TURN_MAX_G) limit, never below 1 deg/s
            speed = max(abs(forward_speed_mps), AR_ATTCONTROL_STEER_SPEED_MIN)
            turn_rate_max = max(params.get("ATC_TURN_MAX_G") * GRAVITY_MSS / speed, math.radians(1.0))
            if self.desired_turn_rate <= -turn_rate_max:
                self.steering_limit_left = True
            if self.desired_turn_rate >= turn_rate_max:
                self.steering_limit_right = True
            self.desired_turn_rate = max(-turn_rate_max, min(turn_rate_max, self.desired_turn_rate))

        out = self.steer_rate_pid.update_all(self.desired_turn_rate, yaw_rate_radps, dt_s,
                                             limit_left or limit_right, params)
        return out + self.steer_rate_pid.get_ff()

    # --- speed
    def speed_control_active(self, now_s: float) -> bool:
        return self.speed_last_s is not None and (now_s - self.speed_last_s) <= AR_ATTCONTROL_TIMEOUT_S

    def desired_speed_accel_limited(self, desired_speed: float, now_s: float, dt_s: float,
                                    params: ParamTable) -> float:
        accel_max = params.get("ATC_ACCEL_MAX")
        if not self.speed_control_active(now_s) or accel_max <= 0:
            return desired_speed
        dt_s = max(0.0, min(1.0, dt_s))
        decel_max = params.get("ATC_DECEL_MAX")
        if abs(desired_speed) < abs(self.desired_speed) and decel_max > 0:
            change_max = decel_max * dt_s
        else:
            change_max = accel_max * dt_s
        return max(self.desired_speed - change_max, min(self.desired_speed + change_max, desired_speed))

    def decel_max(self, params: ParamTable) -> float:
        d = params.get("ATC_DECEL_MAX")
        return d if d > 0 else params.get("ATC_ACCEL_MAX")

    def throttle_out_speed(self, desired_speed: float, forward_speed_mps: float | None,
                           motor_limit_low: bool, motor_limit_high: bool, now_s: float,
                           dt_s: float, params: ParamTable) -> float:
        dt_s = max(0.0, min(1.0, dt_s))
        if forward_speed_mps is None:
            # no speed estimate: ArduPilot does not attempt to drive
            return 0.0
        speed = forward_speed_mps
        if not self.speed_control_active(now_s):
            self.speed_pid.reset_filter()
            self.speed_pid.reset_i()
            self.desired_speed = speed
        self.speed_last_s = now_s
        # accel limit against the previous desired speed (or the actual speed after a reset)
        self.desired_speed = self.desired_speed_accel_limited(desired_speed, now_s, dt_s, params)

        cruise_speed = params.get("CRUISE_SPEED")
        cruise_throttle = params.get("CRUISE_THROTTLE") * 0.01
        throttle_base = 0.0
        if cruise_speed > 0 and cruise_throttle > 0:
            throttle_base = self.desired_speed * (cruise_throttle / cruise_speed)
        limited = motor_limit_low or motor_limit_high or self.throttle_limit_low or self.throttle_limit_high
        out = self.speed_pid.update_all(self.desired_speed, speed, dt_s, limited, params)
        out += self.speed_pid.get_ff() + throttle_base
        self.throttle_limit_low = False
        self.throttle_limit_high = False
        if params.get_int("ATC_BRAKE") == 0:
            if self.desired_speed >= 0 and out <= 0:
                out = 0.0
                self.throttle_limit_low = True
            elif self.desired_speed <= 0 and out >= 0:
                out = 0.0
                self.throttle_limit_high = True
        return out

    def throttle_out_stop(self, forward_speed_mps: float | None, motor_limit_low: bool,
                          motor_limit_high: bool, now_s: float, dt_s: float,
                          params: ParamTable) -> tuple[float, bool]:
        stopped = self.stop_last_s is not None and (now_s - self.stop_last_s) < 0.3
        desired_speed_limited = self.desired_speed_accel_limited(0.0, now_s, dt_s, params)
        if forward_speed_mps is None:
            stopped = True
        elif desired_speed_limited == 0.0 and abs(forward_speed_mps) <= abs(params.get("ATC_STOP_SPEED")):
            stopped = True
        if stopped:
            self.stop_last_s = now_s
            self.speed_last_s = now_s
            self.speed_pid.reset_filter()
            self.speed_pid.reset_i()
            self.desired_speed = 0.0
            return 0.0, True
        self.stop_last_s = None
        return (self.throttle_out_speed(desired_speed_limited, forward_speed_mps, motor_limit_low,
                                        motor_limit_high, now_s, dt_s, params), False)

    def stopping_distance(self, speed_mps: float, params: ParamTable) -> float:
        decel = self.decel_max(params)
        if decel <= 0 or speed_mps == 0:
            return 0.0
        return 0.5 * speed_mps * speed_mps / decel
