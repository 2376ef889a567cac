"""Heading controller of the paper's Figure 6: heading error -> steering command.

PID on the heading error wrapped to (-pi, pi], with the derivative taken from the
measured yaw rate (ATTITUDE.yawspeed, the autopilot's gyro-based body rate)
instead of differentiating the error: no derivative kick when the commanded
heading jumps, no spike when the error wraps through +-pi, and no numeric
differentiation of a noisy heading.

Sign convention: positive steering turns the boat to starboard (heading
increases), which is what ArduPilot Rover does with steering PWM above trim.
"""
from __future__ import annotations

from onboard.control.config import HeadingControlConfig
from onboard.control.pid import SaturatingLoop
from onboard.angles import wrap_pi


class HeadingController(SaturatingLoop):
    def __init__(self, cfg: HeadingControlConfig):
        super().__init__(cfg.ki, cfg.integral_limit)
        self.cfg = cfg

    def step(self, heading_cmd_rad: float, heading_rad: float, yaw_rate_radps: float,
             dt_s: float) -> float:
        """Steering command in [-output_limit, output_limit]."""
        limit = self.cfg.output_limit
        error = wrap_pi(heading_cmd_rad - heading_rad)
        if abs(error) < self.cfg.integral_zone_rad:
            integral = self._integrate(error, dt_s, -limit, limit)
        else:
            # Big errors are turns, not disturbances: integrating them only adds
            # overshoot that the integrator then takes long to bleed off.
            integral = self.integrator.value
        raw = self.cfg.kp * error + integral - self.cfg.kd * yaw_rate_radps
        return self._output(raw, -limit, limit)
