"""The two output modes (config `output_mode`): what the boat sends its
autopilot every control tick, as plain values. Encoding them into MAVLink is
the autopilot client's job (onboard/link/autopilot_client.py).

- steer_throttle: the boat runs its own heading and speed controllers (paper,
  Figure 6) and sends steering and throttle as RC_CHANNELS_OVERRIDE PWM; the
  autopilot is in MANUAL and only mixes them onto the thrusters.
- guided: the boat sends a velocity vector in local NED (desired speed along
  the desired heading) as SET_POSITION_TARGET_LOCAL_NED; the autopilot is in
  GUIDED and its own steering/speed loops track it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from onboard.angles import wrap_pi
from onboard.boat_log import log_value
from onboard.control.config import ControlConfig, RcOutputConfig
from onboard.control.heading import HeadingController
from onboard.control.own_state import AttitudeState, OwnState
from onboard.control.pid import clamp
from onboard.control.speed import SpeedController
from onboard.control.thrust import net_thrust, pair_for_net_and_yaw, yaw_thrust
from onboard.control.thruster_health import ThrusterHealthMonitor, compensate


@dataclass(frozen=True, slots=True)
class RcOverrideCommand:
    """Steering and throttle in [-1, 1] and the PWM they become. `released`
    means: hand the channels back to the RC radio (PWM 0 per the MAVLink spec)."""
    steering: float
    throttle: float
    steering_channel: int
    throttle_channel: int
    steering_pwm_us: int
    throttle_pwm_us: int
    released: bool = False

    def log_fields(self) -> dict:
        return dict(steering=log_value(self.steering), throttle=log_value(self.throttle),
                    steering_pwm_us=0 if self.released else self.steering_pwm_us,
                    throttle_pwm_us=0 if self.released else self.throttle_pwm_us,
                    rc_released=self.released)


@dataclass(frozen=True, slots=True)
class VelocityCommand:
    """Velocity over ground wanted from the autopilot, local NED."""
    vel_north_mps: float
    vel_east_mps: float

    def log_fields(self) -> dict:
        return dict(vel_cmd_north_mps=log_value(self.vel_north_mps), vel_cmd_east_mps=log_value(self.vel_east_mps))


Command = RcOverrideCommand | VelocityCommand


def to_pwm_us(value: float, rc: RcOutputConfig) -> int:
    """[-1, 1] -> PWM around the centre: 1500 +- 400 us by default (1100..1900)."""
    return rc.pwm_center_us + int(round(rc.pwm_half_range_us * clamp(value, -1.0, 1.0)))


def rc_command(steering: float, throttle: float, rc: RcOutputConfig) -> RcOverrideCommand:
    signed_steering = -steering if rc.steering_reversed else steering
    if throttle < 0.0 and rc.steering_flips_in_reverse:
        # ArduPilot Rover's default PILOT_STEER_TYPE (0) mirrors the pilot's steering
        # while the throttle is negative, "so the vehicle turns the way the driver
        # expects when backing up" (Rover/mode.cpp, get_pilot_input). Our steering
        # means "turn to starboard" whatever the throttle, so pre-mirror it. (While
        # the autopilot's throttle slew still has the old sign, for a few 20 ms
        # loops after a sign change, ArduPilot undoes its own mirroring and the turn
        # is briefly the wrong way; PILOT_STEER_TYPE 3 on the autopilot, with
        # steering_flips_in_reverse false here, avoids that altogether.)
        signed_steering = -signed_steering
    return RcOverrideCommand(steering=steering, throttle=throttle,
                             steering_channel=rc.steering_channel, throttle_channel=rc.throttle_channel,
                             steering_pwm_us=to_pwm_us(signed_steering, rc),
                             throttle_pwm_us=to_pwm_us(throttle, rc))


def skid_steer_open_loop(yaw_demand: float, straight_throttle: float, exponent: float,
                         reverse_ratio: float) -> tuple[float, float]:
    """(steering, throttle) for a skid-steered boat from the heading loop's output read
    as a yaw-moment demand in [-1, 1] (1: the moment of full steering at zero throttle,
    a turn in place), keeping the net thrust of the map's straight-running throttle.

    Why a moment. A propeller's thrust grows with the square of its command, so at
    zero throttle the turning moment of a steering s is (1 + r) s^2: a heading loop
    that outputs steering linearly in its error has almost no gain for small errors
    (on the bay a 20 deg correction in place took 3.3 s to 90 %, a 90 deg one 2.6 s).
    Asking for the moment and inverting the thrust curves (thrust linearisation, as
    ArduPilot's MOT_THST_EXPO does for the throttle) makes the loop's output what the
    Nomoto model it is tuned on assumes. At a cruising throttle t the differential of
    a steering s is about 4 t s, so there the gain changes by (1 + r) / (4 t)."""
    net = net_thrust(clamp(straight_throttle, -1.0, 1.0), 0.0, exponent, reverse_ratio)
    yaw = clamp(yaw_demand, -1.0, 1.0) * yaw_thrust(0.0, 1.0, exponent, reverse_ratio)
    return pair_for_net_and_yaw(net, yaw, exponent, reverse_ratio)


class SteerThrottleOutput:
    mode = "steer_throttle"

    def __init__(self, cfg: ControlConfig):
        self.rc = cfg.rc
        self.thrusters = cfg.thrusters
        self.heading = HeadingController(cfg.heading)
        self.speed = SpeedController(cfg.speed)
        self.pods = ThrusterHealthMonitor(cfg.thruster_health, cfg.thrusters.thrust_exponent)
        self._events: list[tuple[str, str, dict]] = []

    def take_events(self) -> list[tuple[str, str, dict]]:
        """What the pod monitor found since the last call: (event, message, fields)."""
        events, self._events = self._events, []
        return events

    def _through_pods(self, steering: float, throttle: float, heading_error_rad: float,
                      yaw_rate_radps: float, dt_s: float, speed_mps: float | None = None,
                      speed_cmd_mps: float | None = None) -> tuple[float, float]:
        """The loops' command as the pods can carry it: evened out around a weak pod,
        nothing with a dead one (onboard/control/thruster_health.py)."""
        if not self.pods.cfg.enabled:
            return steering, throttle
        was = self.pods.health.shares
        found = self.pods.update(steering, throttle, heading_error_rad, yaw_rate_radps, dt_s,
                                 speed_mps, speed_cmd_mps)
        self._events.extend(found)
        health = self.pods.health
        if health.state == "weak" and health.shares != was:
            # the integrator held the bias the weak pod needed; evened out, it must not
            self.heading.integrator.reset()
        if health.state == "dead":
            self.heading.reset()
            self.speed.reset()
            return 0.0, 0.0
        if health.state == "weak":
            return compensate(steering, throttle, health.shares, self.thrusters.thrust_exponent)
        return steering, throttle

    def command(self, heading_cmd_rad: float, speed_cmd_mps: float, state: OwnState,
                dt_s: float) -> RcOverrideCommand:
        steering = self.heading.step(heading_cmd_rad, state.heading_rad, state.yaw_rate_radps, dt_s)
        throttle = self.speed.step(speed_cmd_mps, state.surge_over_ground_mps, dt_s)
        steering, throttle = self._through_pods(steering, throttle,
                                                wrap_pi(heading_cmd_rad - state.heading_rad),
                                                state.yaw_rate_radps, dt_s,
                                                state.surge_over_ground_mps, speed_cmd_mps)
        return rc_command(steering, throttle, self.rc)

    def command_open_loop_speed(self, heading_cmd_rad: float, speed_cmd_mps: float,
                                attitude: AttitudeState, dt_s: float) -> RcOverrideCommand:
        """Heading loop as usual, throttle from the feed-forward map alone: for a
        mission that has no speed over ground (the formation mission, no GPS). On a
        skid-steered boat the throttle is corrected for the thrust the steering adds
        or takes (onboard/control/thrust.py), so a turn in place stays in place."""
        steering = self.heading.step(heading_cmd_rad, attitude.heading_rad, attitude.yaw_rate_radps, dt_s)
        throttle = self.speed.open_loop(speed_cmd_mps)
        t = self.thrusters
        if t.skid_steer:
            steering, throttle = skid_steer_open_loop(steering, throttle, t.thrust_exponent,
                                                      t.reverse_thrust_ratio)
        steering, throttle = self._through_pods(steering, throttle,
                                                wrap_pi(heading_cmd_rad - attitude.heading_rad),
                                                attitude.yaw_rate_radps, dt_s)
        return rc_command(steering, throttle, self.rc)

    def neutral(self) -> RcOverrideCommand:
        """Sticks centred: no thrust, no steering. Resets the integrators so a
        pause (not armed, stale data, mission end) does not leave old windup."""
        self.heading.reset()
        self.speed.reset()
        return rc_command(0.0, 0.0, self.rc)

    def release(self) -> RcOverrideCommand:
        self.heading.reset()
        self.speed.reset()
        return RcOverrideCommand(0.0, 0.0, self.rc.steering_channel, self.rc.throttle_channel, 0, 0,
                                 released=True)


class GuidedOutput:
    mode = "guided"

    def __init__(self, cfg: ControlConfig):
        del cfg  # the autopilot's own loops (ATC_STR_*, ATC_SPEED_*) do the control

    def take_events(self) -> list[tuple[str, str, dict]]:
        return []     # the autopilot's loops drive the pods: nothing to watch here

    def command(self, heading_cmd_rad: float, speed_cmd_mps: float, state: OwnState,
                dt_s: float) -> VelocityCommand:
        del state, dt_s
        return VelocityCommand(speed_cmd_mps * math.cos(heading_cmd_rad),
                               speed_cmd_mps * math.sin(heading_cmd_rad))

    def neutral(self) -> VelocityCommand:
        return VelocityCommand(0.0, 0.0)

    def release(self) -> VelocityCommand:
        # Outside GUIDED the autopilot ignores velocity targets, so "zero" is harmless.
        return VelocityCommand(0.0, 0.0)


def make_output(output_mode: str, cfg: ControlConfig) -> SteerThrottleOutput | GuidedOutput:
    if output_mode == "steer_throttle":
        return SteerThrottleOutput(cfg)
    if output_mode == "guided":
        return GuidedOutput(cfg)
    raise ValueError(f"unknown output mode {output_mode!r}")


def tick_command(output: SteerThrottleOutput | GuidedOutput, ready: bool, guidance, state, dt_s: float,
                 released: bool, open_loop_speed: bool) -> Command:
    """The command of a control tick: the mission's guidance (onboard/mission/base.py
    `Guidance`) through the controllers when the boat is ready (in control, state
    fresh) and the guidance active; neutral when there is nothing to do; released
    when a person has taken the boat over. `open_loop_speed`: the state has no speed
    over ground (no GPS), so the throttle comes from the feed-forward map alone."""
    if ready:
        if guidance is not None and guidance.active:
            if open_loop_speed:
                return output.command_open_loop_speed(guidance.heading_cmd_rad, guidance.speed_cmd_mps,
                                                      state, dt_s)
            return output.command(guidance.heading_cmd_rad, guidance.speed_cmd_mps, state, dt_s)
        return output.neutral()
    if released:
        return output.release()
    return output.neutral()
