"""The emulated Rover vehicle: modes, arming, guided targets and the per-loop update
that ends in servo PWM; its failsafes are in failsafes.py, its ExternalNav intake
and EKF origin in extnav_intake.py. Pure: no sockets, no clocks; time comes in as
now_s (sim seconds since boot).

ArduPilot sources followed (paths in the ArduPilot repository):
  Rover/system.cpp (set_mode), Rover/mode.cpp (Mode::enter, get_pilot_input,
  get_pilot_desired_steering_and_throttle, calc_throttle, stop_vehicle,
  calc_speed_nudge, calc_steering_to_heading), Rover/mode_manual.cpp,
  Rover/mode_hold.cpp, Rover/mode_guided.cpp, Rover/mode_loiter.cpp,
  Rover/mode_rtl.cpp, Rover/AP_Arming.cpp, libraries/AP_Arming/AP_Arming.cpp.
Simplifications are listed in docs/autopilot-emulator.md.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import IntEnum

from onboard.angles import wrap_pi

from ..truth import VehicleTruth
from . import failsafes
from .control import AttitudeControl
from .external_nav import ExternalNav, extnav_selected
from .extnav_intake import flush_extnav_texts
from .failsafes import FAILSAFE_EVENT_THROTTLE, Failsafe
from .mixer import Motors, motors_pre_arm_message
from .mode_numbers import EMULATED_MODES, REQUIRES_POSITION, ModeNumber
from .params import ParamTable
from .rc import RcInput
from .sensors import Estimate, Sensors
from .status_text import SEV_CRITICAL, SEV_INFO, SEV_WARNING, StatusText

# A GUIDED heading/turn-rate target not renewed for this long is dropped (Rover's
# mode_guided.cpp has it as a constant, 3000 ms; no parameter changes it)
GUIDED_TARGET_TIMEOUT_S = 3.0

FORCE_ARM_MAGIC = 2989.0
FORCE_DISARM_MAGIC = 21196.0

# AP_Arming check bits
ARMING_CHECK_ALL = 1 << 0
ARMING_CHECK_GPS = 1 << 3
ARMING_CHECK_PARAMETERS = 1 << 5
ARMING_CHECK_RC = 1 << 6
ARMING_CHECK_VISION = 1 << 18
RC_CALIB_MIN_LIMIT_PWM = 1300
RC_CALIB_MAX_LIMIT_PWM = 1700


class GuidedSub(IntEnum):
    WP = 0
    HEADING_AND_SPEED = 1
    TURN_RATE_AND_SPEED = 2
    LOITER = 3
    STEERING_AND_THROTTLE = 4
    STOP = 5


@dataclass
class Guided:
    sub: GuidedSub = GuidedSub.STOP
    have_attitude_target: bool = False
    des_att_time_s: float = 0.0
    desired_yaw_rad: float = 0.0
    desired_yaw_rate_radps: float = 0.0
    desired_speed_mps: float = 0.0
    wp_north_m: float = 0.0
    wp_east_m: float = 0.0


@dataclass
class Loiter:
    dest_north_m: float = 0.0
    dest_east_m: float = 0.0
    desired_speed_mps: float = 0.0
    desired_yaw_rad: float = 0.0
    distance_m: float = 0.0


@dataclass
class Nav:
    """Destination for RTL (and GUIDED position targets)."""
    dest_north_m: float = 0.0
    dest_east_m: float = 0.0
    reached: bool = False


@dataclass
class Vehicle:
    params: ParamTable
    seed: int = 0
    armed: bool = False
    mode: ModeNumber = ModeNumber.MANUAL
    rc: RcInput = field(default_factory=RcInput)
    motors: Motors = field(default_factory=Motors)
    attc: AttitudeControl = field(default_factory=AttitudeControl)
    failsafe: Failsafe = field(default_factory=Failsafe)
    guided: Guided = field(default_factory=Guided)
    loiter: Loiter = field(default_factory=Loiter)
    nav: Nav = field(default_factory=Nav)
    origin_set: bool = False
    home_set: bool = False
    utc_known: bool = False           # the GPS gave the time (SYSTEM_TIME's UTC)
    gcs_last_seen_s: float | None = None
    now_s: float = 0.0
    dt_s: float = 0.02
    est: Estimate | None = None
    last_pwm: list[int] = field(default_factory=lambda: [0] * 16)
    texts: list[StatusText] = field(default_factory=list)
    mode_changed: bool = False
    rtl_loitering: bool = False

    def __post_init__(self) -> None:
        self.sensors = Sensors(self.seed)
        self.external_nav = ExternalNav()
        initial = self.params.get_int("INITIAL_MODE")
        try:
            m = ModeNumber(initial)
        except ValueError:
            m = ModeNumber.MANUAL
        self.mode = m if m in EMULATED_MODES and m not in REQUIRES_POSITION else ModeNumber.MANUAL

    # ------------------------------------------------------------ helpers
    def send_text(self, severity: int, text: str) -> None:
        self.texts.append(StatusText(severity, text[:50]))

    def is_boat(self) -> bool:
        return self.params.get_int("FRAME_CLASS") == 2

    def position_ok(self) -> bool:
        """Rover::ekf_position_ok() and no EKF failsafe: a horizontal position estimate.
        GPS gives it only with the EKF origin it sets; ExternalNav needs no origin."""
        e = self.est
        return (e is not None and e.has_position and (self.origin_set or e.position_from_extnav)
                and not self.failsafe.ekf)

    def location_ok(self) -> bool:
        """A position that is also a location (AHRS get_location: needs the EKF
        origin), which loiter points, RTL and GUIDED position targets are."""
        return self.origin_set and self.position_ok()

    def sample_estimate(self, truth: VehicleTruth, now_s: float) -> None:
        """The AHRS/EKF output now: the sensors' estimate, its position from
        ExternalNav when EK3_SRC1_POSXY selects it (external_nav.py)."""
        est = self.sensors.update(truth, now_s, self.params)
        if extnav_selected(self.params):
            self.external_nav.update(now_s)
            flush_extnav_texts(self)
            pos = self.external_nav.position(now_s, truth.vel_north_mps, truth.vel_east_mps)
            if pos is None:
                est = replace(est, north_m=None, east_m=None, vel_north_mps=None, vel_east_mps=None)
            else:
                est = replace(est, north_m=pos[0], east_m=pos[1], vel_north_mps=truth.vel_north_mps,
                              vel_east_mps=truth.vel_east_mps, position_from_extnav=True)
        self.est = est

    def speed_default(self, rtl: bool = False) -> float:
        """Mode::get_speed_default(): RTL_SPEED (RTL only) else WP_SPEED."""
        if rtl and self.params.get("RTL_SPEED") > 0:
            return self.params.get("RTL_SPEED")
        return self.params.get("WP_SPEED")

    @property
    def mode_name(self) -> str:
        return self.mode.name

    # ------------------------------------------------------------ modes
    def set_mode(self, number: int, reason: str = "GCS") -> bool:
        """Rover::set_mode(uint8_t): False when refused (with ArduPilot's text)."""
        try:
            new = ModeNumber(number)
        except ValueError:
            self.send_text(SEV_WARNING, f"No such mode {number}")
            return False
        if new == self.mode:
            return True
        if new not in EMULATED_MODES:
            # exists in Rover but not here: refuse the way a failed enter() does
            self.send_text(SEV_WARNING, "Flight mode change failed")
            return False
        if not self._enter(new):
            self.send_text(SEV_WARNING, "Flight mode change failed")
            return False
        self.mode = new
        self.mode_changed = True
        return True

    def _enter(self, new: ModeNumber) -> bool:
        # Mode::enter(): checks are skipped while disarmed
        if self.armed and new in REQUIRES_POSITION and not self.position_ok():
            return False
        if new == ModeNumber.GUIDED:
            # ModeGuided::_enter: boats loiter (or stop), others stop
            self.guided = Guided()
            if self.is_boat():
                if self._loiter_enter():
                    self.guided.sub = GuidedSub.LOITER
                else:
                    self.guided.sub = GuidedSub.STOP
            else:
                self.guided.sub = GuidedSub.STOP
            return True
        if new == ModeNumber.LOITER:
            return self._loiter_enter()
        if new == ModeNumber.RTL:
            if not self.home_set or not self.position_ok():
                return False
            self.nav = Nav(0.0, 0.0, False)   # home is the NED origin
            self.rtl_loitering = False
            return True
        return True

    # ------------------------------------------------------------ arming
    def arm(self, do_checks: bool = True) -> bool:
        if self.armed:
            return True
        checks = self.params.get_int("ARMING_CHECK")
        if do_checks and checks != 0:
            if not self._pre_arm_checks(checks):
                return False
        self.armed = True
        self.send_text(SEV_INFO, "Throttle armed")
        return True

    def disarm(self) -> bool:
        if not self.armed:
            return True
        self.armed = False
        self.send_text(SEV_INFO, "Throttle disarmed")
        return True

    def _check_enabled(self, checks: int, bit: int) -> bool:
        return bool(checks & ARMING_CHECK_ALL) or bool(checks & bit)

    def _fail(self, text: str) -> None:
        self.send_text(SEV_CRITICAL, f"PreArm: {text}")

    def _pre_arm_checks(self, checks: int) -> bool:
        """AP_Arming_Rover::pre_arm_checks subset; every failure is reported, like
        ArduPilot's '&' chain."""
        ok = True
        # rc_calibration_checks (steering and throttle channels)
        if self._check_enabled(checks, ARMING_CHECK_RC):
            steer_ch = self.params.get_int("RCMAP_ROLL")
            thr_ch = self.params.get_int("RCMAP_THROTTLE")
            for name, ch in (("Steer", steer_ch), ("Throttle", thr_ch)):
                if self.params.get_int(f"RC{ch}_MIN") > RC_CALIB_MIN_LIMIT_PWM:
                    self._fail(f"{name} radio min too high")
                    ok = False
                    break
                if self.params.get_int(f"RC{ch}_MAX") < RC_CALIB_MAX_LIMIT_PWM:
                    self._fail(f"{name} radio max too low")
                    ok = False
                    break
            for ch in range(1, 17):
                trim = self.params.get_int(f"RC{ch}_TRIM")
                if self.rc.override_value[ch - 1] == 0:
                    continue   # only channels with input are checked
                if self.params.get_int(f"RC{ch}_MIN") > trim:
                    self._fail(f"RC{ch}_MIN is greater than RC{ch}_TRIM")
                    ok = False
                if self.params.get_int(f"RC{ch}_MAX") < trim:
                    self._fail(f"RC{ch}_MAX is less than RC{ch}_TRIM")
                    ok = False
        # gps_checks: only when the mode needs a position
        if self.mode in REQUIRES_POSITION:
            if self.failsafe.ekf:
                self._fail("EKF failsafe")
                ok = False
            elif not self.position_ok():
                self._fail("Need Position Estimate")
                ok = False
        # visodom_checks (AP_Arming): a VISO driver that has heard nothing for 300 ms
        if (self._check_enabled(checks, ARMING_CHECK_VISION) and self.params.get_int("VISO_TYPE") != 0
                and not self.external_nav.healthy(self.now_s)):
            self._fail("VisOdom: not healthy")
            ok = False
        # motor_checks
        motor_msg = motors_pre_arm_message(self.params)
        if motor_msg is not None:
            self._fail(motor_msg)
            ok = False
        # parameter_checks
        if self._check_enabled(checks, ARMING_CHECK_PARAMETERS) and self.speed_default() <= 0:
            self._fail("WP_SPEED too low")
            ok = False
        return ok

    # ------------------------------------------------------------ guided targets
    def guided_set_heading_and_speed(self, yaw_rad: float, speed_mps: float) -> None:
        g = self.guided
        g.sub = GuidedSub.HEADING_AND_SPEED
        g.des_att_time_s = self.now_s
        g.desired_yaw_rad = wrap_pi(yaw_rad)
        g.desired_speed_mps = speed_mps
        g.have_attitude_target = True

    def guided_set_turn_rate_and_speed(self, rate_radps: float, speed_mps: float) -> None:
        g = self.guided
        g.sub = GuidedSub.TURN_RATE_AND_SPEED
        g.des_att_time_s = self.now_s
        g.desired_yaw_rate_radps = rate_radps
        g.desired_speed_mps = speed_mps
        g.have_attitude_target = True

    def guided_set_location(self, north_m: float, east_m: float) -> bool:
        self.guided.sub = GuidedSub.WP
        self.nav = Nav(north_m, east_m, False)
        return True

    # ------------------------------------------------------------ main loop
    def update(self, now_s: float, dt_s: float, truth: VehicleTruth) -> list[int]:
        self.now_s = now_s
        self.dt_s = dt_s
        self.sample_estimate(truth, now_s)
        if self.est.gps_fix is not None:
            self.utc_known = True
        if not self.origin_set and self.est.gps_fix is not None:
            # EKF origin and home at the configured home point (see docs)
            self.origin_set = True
            self.home_set = True
        failsafes.read_radio(self)
        failsafes.gcs_failsafe_check(self)
        failsafes.ekf_check(self)
        self._update_mode()
        self.last_pwm = self.motors.output(self.armed, dt_s, self.params)
        return list(self.last_pwm)

    # --- pilot input
    def pilot_input(self) -> tuple[float, float]:
        """Mode::get_pilot_input: (steering -4500..4500, throttle -100..100)."""
        if self.failsafe.bits & FAILSAFE_EVENT_THROTTLE:
            return 0.0, 0.0
        steer_i = self.params.get_int("RCMAP_ROLL") - 1
        thr_i = self.params.get_int("RCMAP_THROTTLE") - 1
        steer = self.rc.control_in_angle(steer_i, 4500.0, self.params)
        thr = self.rc.control_in_angle(thr_i, 100.0, self.params)
        steer_type = self.params.get_int("PILOT_STEER_TYPE")
        if steer_type == 1:   # two paddles
            left = self.rc.control_in_angle(steer_i, 1.0, self.params)
            right = self.rc.control_in_angle(thr_i, 1.0, self.params)
            return (left - right) * 0.5 * 4500.0, 0.5 * (left + right) * 100.0
        if steer_type == 3:
            return steer, thr
        return (-steer if thr < 0 else steer), thr

    def pilot_desired_steering_and_throttle(self) -> tuple[float, float]:
        steering, throttle = self.pilot_input()
        # skid steering: proportionally reduce both if they would saturate
        s = max(-1.0, min(1.0, steering / 4500.0))
        t = max(-1.0, min(1.0, throttle / 100.0))
        sat = abs(s) + abs(t)
        if sat > 1.0:
            steering /= sat
            throttle /= sat
        limited = self.motors.slew_limited_throttle(throttle, self.dt_s, self.params)
        if (throttle < 0) != (limited < 0) and self.params.get_int("PILOT_STEER_TYPE") in (0, 2):
            steering = -steering
        return steering, limited

    # --- control helpers (Mode::calc_*)
    def _fwd_speed(self) -> float | None:
        return self.est.forward_speed() if self.est is not None else None

    def calc_throttle(self, target_speed: float) -> None:
        p = self.params
        target_speed = self.attc.desired_speed_accel_limited(target_speed, self.now_s, self.dt_s, p)
        lim = self.motors.limit
        if target_speed == 0.0:
            thr, _ = self.attc.throttle_out_stop(self._fwd_speed(), lim.throttle_lower,
                                                 lim.throttle_upper, self.now_s, self.dt_s, p)
        else:
            thr = self.attc.throttle_out_speed(target_speed, self._fwd_speed(), lim.throttle_lower,
                                               lim.throttle_upper, self.now_s, self.dt_s, p)
        self.motors.set_throttle(100.0 * thr, p)

    def stop_vehicle(self) -> bool:
        lim = self.motors.limit
        thr, stopped = self.attc.throttle_out_stop(self._fwd_speed(), lim.throttle_lower,
                                                   lim.throttle_upper, self.now_s, self.dt_s,
                                                   self.params)
        self.motors.set_throttle(100.0 * thr, self.params)
        self.motors.set_steering(0.0)
        return stopped

    def calc_steering_to_heading(self, heading_rad: float, rate_max_rads: float = 0.0) -> None:
        e = self.est
        lim = self.motors.limit
        out = self.attc.steering_out_heading(heading_rad, rate_max_rads, e.yaw_rad, e.yaw_rate_radps,
                                             self._fwd_speed(), lim.steer_left, lim.steer_right,
                                             self.now_s, self.dt_s, self.params)
        self.motors.set_steering(max(-4500.0, min(4500.0, out * 4500.0)))

    def calc_steering_from_turn_rate(self, rate_radps: float) -> None:
        e = self.est
        lim = self.motors.limit
        out = self.attc.steering_out_rate(rate_radps, e.yaw_rate_radps, self._fwd_speed(),
                                          lim.steer_left, lim.steer_right, self.now_s, self.dt_s,
                                          self.params)
        self.motors.set_steering(max(-4500.0, min(4500.0, out * 4500.0)))

    def calc_speed_max(self) -> float:
        cruise_speed = self.params.get("CRUISE_SPEED")
        cruise_thr = self.params.get("CRUISE_THROTTLE") * 0.01
        if cruise_thr > 1.0 or cruise_thr < 0.05:
            v = cruise_speed
        elif self.params.get("SPEED_MAX") > 0:
            v = self.params.get("SPEED_MAX")
        else:
            v = cruise_speed / cruise_thr
        return max(0.0, min(30.0, v))

    def calc_speed_nudge(self, target_speed: float, reversed_: bool) -> float:
        thr_cruise = self.params.get("CRUISE_THROTTLE")
        if thr_cruise > 100 or thr_cruise < 5:
            return target_speed
        _, pilot_thr = self.pilot_input()
        pilot_speed = pilot_thr * 0.01 * self.calc_speed_max()
        if (pilot_speed > 0 and reversed_) or (pilot_speed < 0 and not reversed_):
            return target_speed
        return min(target_speed, pilot_speed) if reversed_ else max(target_speed, pilot_speed)

    # --- loiter (ModeLoiter), used by LOITER, by GUIDED on boats and after RTL
    def _loiter_enter(self) -> bool:
        if not self.location_ok():
            return False
        e = self.est
        speed = e.ground_speed()
        stop_dist = self.attc.stopping_distance(speed, self.params)
        n, east = e.north_m, e.east_m
        if stop_dist > 0 and speed > 0:
            n += stop_dist * e.vel_north_mps / speed
            east += stop_dist * e.vel_east_mps / speed
        fwd = self._fwd_speed()
        self.loiter = Loiter(n, east, fwd if fwd is not None else 0.0, e.yaw_rad, 0.0)
        return True

    def _loiter_update(self) -> None:
        lo = self.loiter
        e = self.est
        if not self.location_ok():
            self.stop_vehicle()
            return
        dn, de = lo.dest_north_m - e.north_m, lo.dest_east_m - e.east_m
        lo.distance_m = math.hypot(dn, de)
        radius = self.params.get("LOIT_RADIUS")
        if lo.distance_m <= radius:
            lo.desired_speed_mps = self.attc.desired_speed_accel_limited(0.0, self.now_s, self.dt_s,
                                                                         self.params)
        else:
            lo.desired_speed_mps = min((lo.distance_m - radius) * self.params.get("LOIT_SPEED_GAIN"),
                                       self.speed_default())
            lo.desired_yaw_rad = math.atan2(de, dn)
            yaw_error = wrap_pi(lo.desired_yaw_rad - e.yaw_rad)
            loit_type = self.params.get_int("LOIT_TYPE")
            if (abs(yaw_error) > math.pi / 2 and loit_type == 0) or loit_type == 2:
                lo.desired_yaw_rad = wrap_pi(lo.desired_yaw_rad + math.pi)
                yaw_error = wrap_pi(lo.desired_yaw_rad - e.yaw_rad)
                lo.desired_speed_mps = -lo.desired_speed_mps
            ratio = 1.0 - max(0.0, min(1.0, abs(yaw_error) / (math.pi / 2))) * 0.5
            lo.desired_speed_mps *= ratio
        self.calc_steering_to_heading(lo.desired_yaw_rad)
        self.calc_throttle(lo.desired_speed_mps)

    # --- straight-line waypoint navigation (simplified AR_WPNav), for RTL and GUIDED WP
    def _navigate(self, speed_max: float) -> bool:
        """Drive towards nav destination; True once within WP_RADIUS."""
        e = self.est
        dn, de = self.nav.dest_north_m - e.north_m, self.nav.dest_east_m - e.east_m
        dist = math.hypot(dn, de)
        if dist <= self.params.get("WP_RADIUS") or self.nav.reached:
            self.nav.reached = True
            return True
        bearing = math.atan2(de, dn)
        decel = self.attc.decel_max(self.params)
        speed = speed_max if decel <= 0 else min(speed_max, math.sqrt(2.0 * decel * dist))
        yaw_error = wrap_pi(bearing - e.yaw_rad)
        speed *= 1.0 - max(0.0, min(1.0, abs(yaw_error) / (math.pi / 2))) * 0.5
        speed = self.calc_speed_nudge(speed, False)
        self.calc_throttle(speed)
        self.calc_steering_to_heading(bearing)
        return False

    def _update_mode(self) -> None:
        m = self.mode
        if m == ModeNumber.MANUAL:
            steering, throttle = self.pilot_desired_steering_and_throttle()
            self.motors.set_throttle(throttle, self.params)
            self.motors.set_steering(steering)
        elif m == ModeNumber.HOLD:
            self.motors.set_throttle(0.0, self.params)
            self.motors.set_steering(0.0)
        elif m == ModeNumber.LOITER:
            self._loiter_update()
        elif m == ModeNumber.RTL:
            if not self.location_ok():
                self.stop_vehicle()
            elif self._navigate(self.speed_default(rtl=True)):
                if self.is_boat():
                    if not self.loiter_started_after_rtl():
                        self.stop_vehicle()
                else:
                    self.stop_vehicle()
        elif m == ModeNumber.GUIDED:
            self._guided_update()

    def loiter_started_after_rtl(self) -> bool:
        if self.rtl_loitering:
            self._loiter_update()
            return True
        if self._loiter_enter():
            self.rtl_loitering = True
            self._loiter_update()
            return True
        return False

    def _boat_hold_position_or_stop(self) -> None:
        if self.is_boat():
            if self._loiter_enter():
                self.guided.sub = GuidedSub.LOITER
                self._loiter_update()
                return
        self.stop_vehicle()

    def _guided_update(self) -> None:
        g = self.guided
        if g.sub == GuidedSub.WP:
            if not self.location_ok():
                self.stop_vehicle()
            elif self._navigate(self.speed_default()):
                self._boat_hold_position_or_stop()
        elif g.sub in (GuidedSub.HEADING_AND_SPEED, GuidedSub.TURN_RATE_AND_SPEED):
            if g.have_attitude_target and (self.now_s - g.des_att_time_s) > GUIDED_TARGET_TIMEOUT_S:
                self.send_text(SEV_WARNING, "target not received last 3secs, stopping")
                g.have_attitude_target = False
            if g.have_attitude_target:
                if g.sub == GuidedSub.HEADING_AND_SPEED:
                    self.calc_steering_to_heading(g.desired_yaw_rad)
                else:
                    self.calc_steering_from_turn_rate(g.desired_yaw_rate_radps)
                self.calc_throttle(self.calc_speed_nudge(g.desired_speed_mps, g.desired_speed_mps < 0))
            else:
                self._boat_hold_position_or_stop()
        elif g.sub == GuidedSub.LOITER:
            self._loiter_update()
        else:
            self.stop_vehicle()
