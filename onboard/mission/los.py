"""Integral line-of-sight (ILOS) guidance for a straight path.

Plain LOS steers towards a point `lookahead_m` ahead on the path:
    psi_d = alpha - atan(e / Delta)
(e: cross-track error, positive to starboard of the path; alpha: path angle).
With a steady side current or crosswind the boat needs a crab angle to stay on
the line, and plain LOS only gets it by sitting off the line. ILOS adds an
integral state y_int that learns that crab angle (Borhaug, Pavlov & Pettersen,
"Integral LOS control for path following of underactuated marine surface vessels
in the presence of constant ocean currents", IEEE CDC 2008; summarised in Lekkas &
Fossen, "Line-of-Sight Guidance for Path Following of Marine Vehicles", 2014):
    psi_d      = alpha - atan((e + sigma*y_int) / Delta)
    d(y_int)/dt = Delta * e / (Delta^2 + (e + sigma*y_int)^2)
The denominator slows integration while far from the path; we go further and
integrate only within one lookahead of the line (an approach from far away is a
transient, not a disturbance, and what it integrated would take minutes to bleed
off), and we cap sigma*y_int (integral_limit_m), which bounds the crab angle it
can command to atan(limit/Delta).
"""
from __future__ import annotations

import math

from dataclasses import dataclass

from onboard.config_reader import setting
from onboard.control.pid import clamp
from onboard.angles import wrap_pi


@dataclass(frozen=True, slots=True)
class GuidanceConfig:
    """`mission.guidance:`, the ILOS parameters."""
    lookahead_m: float = setting(6.0, gt=0)             # LOS lookahead distance Delta
    acceptance_radius_m: float = setting(3.0, gt=0)     # waypoint reached inside this radius
    integral_gain: float = setting(0.4, ge=0)           # ILOS sigma (0 = plain LOS)
    integral_limit_m: float = setting(4.0, ge=0)        # cap of sigma*y_int (bounds the crab angle)


class IntegralLos:
    def __init__(self, cfg: GuidanceConfig):
        self.lookahead_m = cfg.lookahead_m
        self.sigma = cfg.integral_gain
        self.limit_m = cfg.integral_limit_m
        self.y_int_m = 0.0

    def reset(self) -> None:
        self.y_int_m = 0.0

    @property
    def correction_m(self) -> float:
        """sigma * y_int: the cross-track offset the integral adds (logged)."""
        return self.sigma * self.y_int_m

    def step(self, cross_track_m: float, path_angle_rad: float, dt_s: float) -> float:
        """Heading command (rad, from north) for this cross-track error; advances y_int by dt_s."""
        delta = self.lookahead_m
        shifted = cross_track_m + self.correction_m
        heading_cmd = wrap_pi(path_angle_rad - math.atan2(shifted, delta))
        if self.sigma > 0.0 and abs(cross_track_m) < delta:
            rate = delta * cross_track_m / (delta * delta + shifted * shifted)
            self.y_int_m += rate * dt_s
            bound = self.limit_m / self.sigma
            self.y_int_m = clamp(self.y_int_m, -bound, bound)
        return heading_cmd
