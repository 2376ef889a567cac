"""Open-loop thrust for a skid-steered boat that turns: keep the NET thrust of
the two thrusters what the speed map asks for, whatever the turn.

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
F(t, s) = g(t + s) + g(t - s), the yaw force g(t + s) - g(t - s). Given the net
force the map's straight-running throttle makes and the yaw force the heading
loop asks for, each thruster's own force is fixed, and inverting g for each
gives (s, t) exactly (`pair_for_net_and_yaw`). When the yaw does not fit beside
the net thrust, it is cut to the largest that fits: the turn gets slower, the
net thrust stays right. With e = 1 and r = 1 (linear, symmetric thrusters) the
throttle is the map's: no correction.
"""
from __future__ import annotations

from onboard.control.pid import clamp


def thruster_force(command: float, exponent: float, reverse_ratio: float) -> float:
    """One thruster's thrust for a command in [-1, 1], in units of its full forward thrust."""
    if command >= 0.0:
        return command ** exponent
    return -reverse_ratio * (-command) ** exponent


def net_thrust(throttle: float, steering: float, exponent: float, reverse_ratio: float) -> float:
    """Both thrusters' surge force for the mixer's left = t + s, right = t - s."""
    return (thruster_force(throttle + steering, exponent, reverse_ratio)
            + thruster_force(throttle - steering, exponent, reverse_ratio))


def yaw_thrust(throttle: float, steering: float, exponent: float, reverse_ratio: float) -> float:
    """The thrusters' differential (left minus right) for the mixer's left = t + s,
    right = t - s, in units of one thruster's full forward thrust: what turns the boat."""
    return (thruster_force(throttle + steering, exponent, reverse_ratio)
            - thruster_force(throttle - steering, exponent, reverse_ratio))


def thruster_command(force: float, exponent: float, reverse_ratio: float) -> float:
    """The command whose thruster_force is `force` (units of full forward thrust),
    within the thruster's range [-reverse_ratio, 1]: thruster_force inverted. A
    thruster with no reverse thrust (reverse_ratio 0) gives 0 for a negative force."""
    if force >= 0.0:
        return min(force, 1.0) ** (1.0 / exponent)
    if reverse_ratio <= 0.0:
        return 0.0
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
