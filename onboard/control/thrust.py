"""Open-loop throttle for a skid-steered boat that turns: keep the NET thrust of
the two thrusters what the speed map asks for, whatever the steering.

Why. Without a speed measurement (the formation mission has no GPS) the
throttle is set from the feed-forward map alone, and the map is measured going
straight. But ArduPilot's skid-steer mixer (AP_MotorsUGV::output_skid_steering,
with |steering| + |throttle| <= 1 it does no scaling) drives the thrusters with
left = throttle + steering, right = throttle - steering, and a propeller's
thrust is not linear in its command:
- it grows about with the square of the shaft speed (thrust ~ n|n|, e.g. Fossen,
  "Handbook of Marine Craft Hydrodynamics and Motion Control", 2011, eq. 6.111
  at zero advance speed), so a differential command adds forward thrust;
- reverse thrust is weaker than forward (Blue Robotics T200: about 1/1.3,
  https://discuss.bluerobotics.com/t/orientation-of-t200-thruster/12044).
A boat told to turn in place at full steering and zero throttle therefore drives
ahead: on the simulator's bay (25 N forward, 19 N reverse) at about 0.8 m/s,
which a formation of 3 m spacing cannot tolerate (the boats end up circling).

Model (per thruster, command c in [-1, 1], in units of one thruster's full
forward thrust): g(c) = c^e for c >= 0, -r |c|^e for c < 0 (e = thrust_exponent,
r = reverse_thrust_ratio). The net surge force of (throttle t, steering s) is
F(t, s) = g(t + s) + g(t - s). For a wanted speed the map gives t_ff (straight
running); we pick the t with F(t, s) = F(t_ff, 0), found by false position (F grows
with t), keeping |t| <= 1 - |s| so the mixer never rescales. When that leaves
no room (full steering needs some reverse throttle to cancel its net thrust),
the steering is reduced to the largest value that leaves room
(`steer_and_throttle`): the turn gets a little slower, the net thrust stays right. With e = 1 and r = 1 (linear, symmetric thrusters) this
is t = t_ff: no correction.
"""
from __future__ import annotations

from onboard.control.pid import clamp

_TOLERANCE = 1e-12              # of a command in [-1, 1]: far below PWM resolution (1/400)
_MAX_STEPS = 100                # a bound only; a crossing takes about eight


def _crossing(f, target: float, low: float, high: float) -> float:
    """Where the increasing function f reaches target in [low, high]; the nearer end
    when target lies outside f's range there.

    The Illinois variant of false position (Dowell and Jarratt 1971): the thrust
    curves are smooth between their kinks, so it converges superlinearly, in about
    eight evaluations instead of bisection's 32 for the same 1e-12, and it keeps the
    root bracketed like bisection. This runs several hundred times per control tick."""
    f_low, f_high = f(low) - target, f(high) - target
    if f_high <= 0.0:
        return high
    if f_low >= 0.0:
        return low
    side = 0
    for _ in range(_MAX_STEPS):
        x = (low * f_high - high * f_low) / (f_high - f_low)
        fx = f(x) - target
        if fx == 0.0 or high - low < _TOLERANCE:
            return x
        if fx < 0.0:
            low, f_low = x, fx
            if side == -1:
                f_high *= 0.5          # the same end twice: halve the other's weight
            side = -1
        else:
            high, f_high = x, fx
            if side == 1:
                f_low *= 0.5
            side = 1
        if high - low < _TOLERANCE:
            break
    return 0.5 * (low + high)


def thruster_force(command: float, exponent: float, reverse_ratio: float) -> float:
    """One thruster's thrust for a command in [-1, 1], in units of its full forward thrust."""
    if command >= 0.0:
        return command ** exponent
    return -reverse_ratio * (-command) ** exponent


def net_thrust(throttle: float, steering: float, exponent: float, reverse_ratio: float) -> float:
    """Both thrusters' surge force for the mixer's left = t + s, right = t - s."""
    return (thruster_force(throttle + steering, exponent, reverse_ratio)
            + thruster_force(throttle - steering, exponent, reverse_ratio))


def throttle_for_net_thrust(straight_throttle: float, steering: float, exponent: float,
                            reverse_ratio: float) -> float:
    """The throttle that, with this steering, gives the net thrust `straight_throttle`
    gives when going straight; limited to |throttle| <= 1 - |steering|."""
    steering = clamp(steering, -1.0, 1.0)
    if steering == 0.0:
        return clamp(straight_throttle, -1.0, 1.0)
    room = 1.0 - abs(steering)
    target = net_thrust(straight_throttle, 0.0, exponent, reverse_ratio)
    return _crossing(lambda t: net_thrust(t, steering, exponent, reverse_ratio), target, -room, room)


def steer_and_throttle(straight_throttle: float, steering: float, exponent: float,
                       reverse_ratio: float) -> tuple[float, float]:
    """(steering, throttle) with |steering| + |throttle| <= 1 that keeps the net thrust
    of `straight_throttle` going straight. If the throttle that needs does not fit
    beside the steering, the steering is reduced (keeping its sign) to the largest
    value that leaves room for it: the turn gets slower, the net thrust stays right."""
    steering = clamp(steering, -1.0, 1.0)
    straight_throttle = clamp(straight_throttle, -1.0, 1.0)

    def overflow(scale: float) -> float:
        """How far the pair with this share of the steering exceeds |s| + |t| <= 1."""
        s = scale * steering
        return abs(_unconstrained_throttle(straight_throttle, s, exponent, reverse_ratio)) + abs(s) - 1.0

    if overflow(1.0) > 0.0:
        # the share of the steering that just fits: fits at 0 (|t| <= 1), not at 1;
        # a hair inside the boundary, so the pair never exceeds it
        steering *= max(0.0, _crossing(overflow, 0.0, 0.0, 1.0) - _TOLERANCE)
    return steering, throttle_for_net_thrust(straight_throttle, steering, exponent, reverse_ratio)


def _unconstrained_throttle(straight_throttle: float, steering: float, exponent: float,
                            reverse_ratio: float) -> float:
    """As throttle_for_net_thrust, but searching all of [-1, 1] (no room limit)."""
    target = net_thrust(straight_throttle, 0.0, exponent, reverse_ratio)
    return _crossing(lambda t: net_thrust(t, steering, exponent, reverse_ratio), target, -1.0, 1.0)


def yaw_thrust(throttle: float, steering: float, exponent: float, reverse_ratio: float) -> float:
    """The thrusters' differential (left minus right) for the mixer's left = t + s,
    right = t - s, in units of one thruster's full forward thrust: what turns the boat."""
    return (thruster_force(throttle + steering, exponent, reverse_ratio)
            - thruster_force(throttle - steering, exponent, reverse_ratio))


def thruster_command(force: float, exponent: float, reverse_ratio: float) -> float:
    """The command whose thrust_force is `force` (units of full forward thrust), within
    the thruster's range [-reverse_ratio, 1]: thruster_force inverted."""
    if force >= 0.0:
        return min(force, 1.0) ** (1.0 / exponent)
    return -min(-force / reverse_ratio, 1.0) ** (1.0 / exponent)


def pair_for_net_and_yaw(net: float, yaw: float, exponent: float,
                         reverse_ratio: float) -> tuple[float, float]:
    """(steering, throttle) whose two thrusters give the surge force `net` (left + right)
    and the yaw force `yaw` (left - right), in units of one thruster's full forward
    thrust. Exact, no search: the mixer gives each thruster its own command (left =
    t + s, right = t - s), so the two forces fix each thruster's thrust, (net + yaw)/2
    and (net - yaw)/2, and each thrust curve is inverted on its own. When the yaw
    does not fit beside the net thrust (one thruster would pass its full forward or
    full reverse), the yaw is cut to the largest that fits and the net is kept, so
    the turn is slower, not the speed wrong; |s| + |t| <= 1 always."""
    net = clamp(net, -2.0 * reverse_ratio, 2.0)
    room = max(0.0, min(2.0 - net, net + 2.0 * reverse_ratio))
    yaw = clamp(yaw, -room, room)
    left = thruster_command(0.5 * (net + yaw), exponent, reverse_ratio)
    right = thruster_command(0.5 * (net - yaw), exponent, reverse_ratio)
    return 0.5 * (left - right), 0.5 * (left + right)
