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
running); we pick the t with F(t, s) = F(t_ff, 0), found by bisection (F grows
with t), keeping |t| <= 1 - |s| so the mixer never rescales. When that leaves
no room (full steering needs some reverse throttle to cancel its net thrust),
the steering is reduced to the largest value that leaves room
(`steer_and_throttle`): the turn gets a little slower, the net thrust stays right. With e = 1 and r = 1 (linear, symmetric thrusters) this
is t = t_ff: no correction.
"""
from __future__ import annotations

from onboard.control.pid import clamp

_BISECTION_STEPS = 32          # 2^-32 of the interval: far below PWM resolution (1/400)
_STEERING_SCALE_STEPS = 16     # 2^-16 of the steering: far below PWM resolution too


def _crossing(f, target: float, low: float, high: float) -> float:
    """Where the increasing function f reaches target in [low, high], by bisection;
    the nearer end when target lies outside f's range there."""
    if f(high) <= target:
        return high
    if f(low) >= target:
        return low
    for _ in range(_BISECTION_STEPS):
        mid = 0.5 * (low + high)
        if f(mid) < target:
            low = mid
        else:
            high = mid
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

    def fits(s: float) -> bool:
        return abs(_unconstrained_throttle(straight_throttle, s, exponent, reverse_ratio)) + abs(s) <= 1.0

    if not fits(steering):
        low, high = 0.0, 1.0                 # scale of the steering: fits at 0, not at 1
        for _ in range(_STEERING_SCALE_STEPS):
            mid = 0.5 * (low + high)
            if fits(mid * steering):
                low = mid
            else:
                high = mid
        steering *= low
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


def steering_for_yaw(yaw_demand: float, throttle: float, exponent: float,
                     reverse_ratio: float) -> float:
    """The steering whose differential thrust at this throttle is yaw_demand (in [-1, 1])
    times the differential of full steering at zero throttle (a turn in place), within
    |steering| <= 1 - |throttle|.

    Why. A propeller's thrust grows with the square of its command, so at zero
    throttle the turning moment of a steering s is (1 + r) s^2: a heading loop that
    outputs steering linearly in its error has almost no gain for small errors (on
    the bay a 20 deg correction in place took 3.3 s to 90 %, a 90 deg one 2.6 s).
    Inverting the thrust curve makes the loop's output a yaw MOMENT, as the Nomoto
    model it is tuned on assumes (thrust linearisation; ArduPilot's MOT_THST_EXPO
    does the same for the throttle). At cruising throttle t the differential is
    about 4 t s, nearly linear already, and this changes little."""
    yaw_demand = clamp(yaw_demand, -1.0, 1.0)
    if yaw_demand == 0.0:
        return 0.0
    full = yaw_thrust(0.0, 1.0, exponent, reverse_ratio)
    target = abs(yaw_demand) * full
    room = max(0.0, 1.0 - abs(throttle))
    s = _crossing(lambda x: yaw_thrust(throttle, x, exponent, reverse_ratio), target, 0.0, room)
    return s if yaw_demand > 0 else -s
