"""From a desired velocity to what a hull that moves along its axis can do.

The boat cannot move sideways: a velocity (x_fwd, y_stbd) m/s, body frame, becomes
a heading change from the current heading (starboard positive, like heading) and a
signed speed along the bow (< 0: stern first), the velocity's component along the
current axis. Slow velocities well behind the beam are made stern first (with
hysteresis); while cruising, the axis aims at the cruise plus a share of the
correction; an end that points into a collision cone does not move unless it leads
away from a boat inside the keep-out. Reasons and the stability argument:
docs/formation.md, "Control law" item 5, "Stern first (backing)" and "Heading
correction weight".
"""
from __future__ import annotations

import math
from dataclasses import dataclass

from onboard.angles import wrap_pi
from onboard.formation.avoidance import Surroundings, braking_speed_limit, inside_cone
from onboard.formation.params import ControlParams

HALF_PI = math.pi / 2


@dataclass(frozen=True)
class FormationCommand:
    heading_rel_rad: float     # turn this much from the current heading (starboard +)
    speed_mps: float           # along the bow; < 0: stern first
    mode: str = "formation"    # formation | join | search | deflected | blocked | escape | separating | hold | no_neighbours | skirting | keeping_off
    velocity_body: tuple[float, float] = (0.0, 0.0)   # desired (x_fwd, y_stbd) m/s after avoidance


def wants_reverse(velocity_body: tuple[float, float], params: ControlParams,
                  reversing: bool) -> bool:
    """Stern-first or not, with hysteresis: back when the velocity is slow enough and
    more than (90 deg + hysteresis) off the bow; keep backing until it comes within
    (90 deg - hysteresis) of the bow or gets too fast (then the boat turns round)."""
    if params.reverse_speed_mps <= 0.0:
        return False
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return reversing
    off_bow = abs(math.atan2(vy, vx))
    if reversing:
        return speed <= 1.5 * params.reverse_speed_mps and off_bow > HALF_PI - params.reverse_hysteresis_rad
    return speed <= params.reverse_speed_mps and off_bow > HALF_PI + params.reverse_hysteresis_rad


def correction_axis(velocity_body: tuple[float, float], cruise_body: tuple[float, float], mode: str,
                    params: ControlParams) -> tuple[float, float] | None:
    """Where the axis aims in plain formation mode while cruising: cruise +
    heading_correction_weight * (the rest), so that a lateral correction tilts the
    course a little instead of turning the boat to it; None: at the velocity itself."""
    if mode != "formation" or cruise_body == (0.0, 0.0) or params.heading_correction_weight >= 1.0:
        return None
    c = params.heading_correction_weight
    return (cruise_body[0] + c * (velocity_body[0] - cruise_body[0]),
            cruise_body[1] + c * (velocity_body[1] - cruise_body[1]))


def boat_command(velocity_body: tuple[float, float], around: Surroundings,
                 params: ControlParams, mode: str, reversing: bool = False,
                 axis_body: tuple[float, float] | None = None,
                 separation_body: tuple[float, float] = (0.0, 0.0)) -> FormationCommand:
    """Desired velocity -> heading change and signed speed for a boat that moves along
    its axis: ahead along the bow, or, when `reversing`, stern first (speed < 0, the
    heading change then points the STERN at the velocity). axis_body: aim the axis at
    this direction instead of the velocity's (the speed is the velocity's component
    along the bow either way). separation_body: the separation push in the velocity;
    an end that leads away from the boats inside the keep-out may move even while it
    points into a cone, within the braking envelope."""
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return FormationCommand(0.0, 0.0, mode, (0.0, 0.0))
    theta = math.atan2(vy, vx)
    aim = theta if axis_body is None or axis_body == (0.0, 0.0) else math.atan2(axis_body[1], axis_body[0])
    heading_rel = wrap_pi(aim - math.pi) if reversing else aim
    # The component of the velocity along the boat's axis. Ahead only, unless the boat
    # may back (then signed, whichever end the heading loop brings to the velocity).
    along = speed * math.cos(theta)
    if params.reverse_speed_mps <= 0.0:
        along = max(along, 0.0)
    # Wedged with a boat inside the keep-out, both ends may point into cones, and a
    # boat at speed 0 is left to the wind, which closes the gap. An end that leads
    # away from the intruders moves, slowed by the braking envelope toward whatever
    # is ahead of it.
    sep_along = separation_body[0]
    if along > 0.0:
        if inside_cone(0.0, around.cones) and sep_along <= 0.0:
            along = 0.0                      # the bow points at someone: turn first
        along = min(along, braking_speed_limit(0.0, around, params), params.max_speed_mps)
    elif along < 0.0:
        if inside_cone(math.pi, around.cones) and sep_along >= 0.0:
            along = 0.0                      # the stern points at someone: turn first
        along = max(along, -braking_speed_limit(math.pi, around, params), -params.reverse_speed_mps)
    return FormationCommand(heading_rel, along, mode, (vx, vy))


def steer(velocity_body: tuple[float, float], around: Surroundings, params: ControlParams, mode: str,
          cruise_body: tuple[float, float], separation_body: tuple[float, float],
          reversing: bool) -> tuple[FormationCommand, bool]:
    """The hull's command for velocity_body and whether the boat now backs, given
    whether it backed last step. A cruising boat (cruise at least half of
    cruise_speed_mps) goes bow first: backing is for corrections, not the voyage."""
    axis = correction_axis(velocity_body, cruise_body, mode, params)
    cruising = math.hypot(*cruise_body) >= 0.5 * params.cruise_speed_mps > 0.0
    reversing = (not cruising) and wants_reverse(velocity_body if axis is None else axis, params, reversing)
    return boat_command(velocity_body, around, params, mode, reversing, axis, separation_body), reversing
