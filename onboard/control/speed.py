"""Speed controller of the paper's Figure 6: speed error -> throttle command.

Throttle = feed-forward from a measured speed->throttle map (what it takes to
hold that speed in calm water) + PI on the speed error. The feed-forward does
most of the work, so the PI only trims for current, wind and load; this keeps
the gains small and the loop calm on a small boat.
"""
from __future__ import annotations

import math

from onboard.control.config import SpeedControlConfig
from onboard.control.pid import SaturatingLoop, clamp


def interpolate_feedforward(points: tuple[tuple[float, float], ...], speed_mps: float) -> float:
    """Piecewise-linear throttle for a speed; flat beyond the first and last point."""
    if speed_mps <= points[0][0]:
        return points[0][1]
    for (s0, t0), (s1, t1) in zip(points, points[1:]):
        if speed_mps <= s1:
            return t0 + (t1 - t0) * (speed_mps - s0) / (s1 - s0)
    return points[-1][1]


class SpeedController(SaturatingLoop):
    def __init__(self, cfg: SpeedControlConfig):
        super().__init__(cfg.ki, cfg.integral_limit)
        self.cfg = cfg

    def step(self, speed_cmd_mps: float, speed_mps: float, dt_s: float) -> float:
        """Throttle command in [throttle_min, throttle_max] (a subset of [-1, 1])."""
        cfg = self.cfg
        error = speed_cmd_mps - speed_mps
        integral = self._integrate(error, dt_s, cfg.throttle_min, cfg.throttle_max)
        raw = interpolate_feedforward(cfg.feedforward, speed_cmd_mps) + cfg.kp * error + integral
        return self._output(raw, cfg.throttle_min, cfg.throttle_max)

    def open_loop(self, speed_cmd_mps: float) -> float:
        """Feed-forward only: the throttle the map gives for the commanded speed, no
        speed feedback. For missions without a speed-over-ground measurement (the
        formation mission runs without GPS); the outer loop (the formation law, on
        measured relative positions) absorbs the map's error, as it absorbs current."""
        cfg = self.cfg
        self.integrator.reset()
        return self._output(interpolate_feedforward(cfg.feedforward, speed_cmd_mps),
                            cfg.throttle_min, cfg.throttle_max)


class SurgeModel:
    """Speed through the water from the boat's own thrust demands, for a boat that
    cannot measure its speed (the formation mission: no GPS).

    Why. Open loop, the feed-forward map turns a speed command into the throttle
    that HOLDS that speed in calm water; getting there is left to the hull's drag.
    On a small boat that is slow both ways: the bay (hil_sim/boats/bay.yaml)
    accelerates to a new low speed with a time constant m / (dDrag/du) of about
    4.2 s at 0.1 m/s (22 kg with added mass over 4 + 2 * 6.4 * 0.1 N s/m), and,
    with the throttle cut, drag slows it by less than 0.25 m/s^2 below ~0.6 m/s: from 0.5 m/s it coasts 2 m. A formation at 3 m
    spacing needs better. So the boat runs a model of its own surge,

        du/dt = f(w) - f(u),   f(v) = c1 v + c2 v |v|   (drag per unit mass),

    where w is the speed whose steady throttle (the map) is being sent: in calm
    water the map's throttle for w gives exactly the thrust that balances the
    drag at w, so f(w) is the thrust per unit mass. (Fossen 2021, Handbook of
    Marine Craft Hydrodynamics and Motion Control, 2nd ed., eq. 6.60 with linear
    plus quadratic surge damping; a coast-down gives c1 and c2, steady runs give
    the map.) To follow a speed target it asks for the acceleration
    (target - u) / tau, i.e. the w with f(w) = f(u) + (target - u) / tau, within
    |w| <= demand_limit_mps: a slower target brakes with reverse thrust (w < 0,
    so the map needs reverse points and the throttle limits must allow them).
    Steady state is unchanged: u = target, w = target, the map's throttle. The
    thrust itself follows f(w) with the thrusters' spin-up lag (first order,
    thrust_lag_s; the calibration fits it to a start from rest), which on the bay
    is what the estimate would otherwise lead the hull by in a hard start (up to
    0.17 m/s).

    The estimate is only as good as the model: wind, waves and current change
    the real speed over ground. The outer loop (the formation law, on measured
    relative positions) absorbs that, as it absorbed the map's error before; what
    the model adds is the hull's dynamics: quick starts and active braking.
    """

    _SUBSTEP_S = 0.02

    def __init__(self, drag_linear_per_s: float, drag_quadratic_per_m: float,
                 time_constant_s: float, demand_limit_mps: float, thrust_lag_s: float = 0.0):
        if not (drag_linear_per_s >= 0 and drag_quadratic_per_m >= 0
                and drag_linear_per_s + drag_quadratic_per_m > 0):
            raise ValueError("surge model: the drag coefficients must be >= 0 and not both 0, got "
                             f"{drag_linear_per_s!r}, {drag_quadratic_per_m!r}")
        if not (time_constant_s >= 0 and demand_limit_mps > 0 and thrust_lag_s >= 0):
            raise ValueError(f"surge model: time_constant_s and thrust_lag_s must be >= 0 and "
                             f"demand_limit_mps > 0, got {time_constant_s!r}, {thrust_lag_s!r}, "
                             f"{demand_limit_mps!r}")
        self.c1 = float(drag_linear_per_s)
        self.c2 = float(drag_quadratic_per_m)
        self.time_constant_s = float(time_constant_s)
        self.demand_limit_mps = float(demand_limit_mps)
        self.thrust_lag_s = float(thrust_lag_s)
        self.speed_mps = 0.0
        self.thrust_mps2 = 0.0        # thrust per unit mass now (it follows f(w) with the lag)

    def drag(self, speed_mps: float) -> float:
        """f(v): drag per unit mass, m/s^2, signed like v."""
        return self.c1 * speed_mps + self.c2 * speed_mps * abs(speed_mps)

    def speed_for_drag(self, accel_mps2: float) -> float:
        """f^-1: the speed whose drag per unit mass is accel_mps2 (signed)."""
        a = abs(accel_mps2)
        if self.c2 == 0.0:
            v = a / self.c1
        else:
            v = (-self.c1 + math.sqrt(self.c1 * self.c1 + 4.0 * self.c2 * a)) / (2.0 * self.c2)
        return math.copysign(v, accel_mps2)

    def advance(self, demand_mps: float, dt_s: float) -> None:
        """The estimate after dt_s with the map's throttle for demand_mps applied."""
        if dt_s <= 0.0:
            return
        steps = max(1, int(math.ceil(dt_s / self._SUBSTEP_S - 1e-9)))
        h = dt_s / steps
        target = self.drag(demand_mps)
        follow = 1.0 if self.thrust_lag_s == 0.0 else 1.0 - math.exp(-h / self.thrust_lag_s)
        thrust, u = self.thrust_mps2, self.speed_mps
        for _ in range(steps):
            thrust += (target - thrust) * follow      # thrusters spin up (exact first order)
            # semi-implicit in the drag: stable whatever the step
            k = self.c1 + self.c2 * abs(u)
            u = (u + h * thrust) / (1.0 + h * k)
        self.thrust_mps2, self.speed_mps = thrust, u

    def demand(self, target_mps: float, dt_s: float) -> float:
        """The speed to hand the feed-forward map now so that the estimate follows
        target_mps with time constant tau (0: as fast as the limit allows in dt_s)."""
        u = self.speed_mps
        tau = max(self.time_constant_s, dt_s, 1e-3)
        wanted = self.drag(u) + (target_mps - u) / tau
        return clamp(self.speed_for_drag(wanted), -self.demand_limit_mps, self.demand_limit_mps)

    def reset(self, speed_mps: float = 0.0) -> None:
        """Start from a known steady speed (thrust balancing its drag)."""
        self.speed_mps = float(speed_mps)
        self.thrust_mps2 = self.drag(self.speed_mps)
