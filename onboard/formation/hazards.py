"""Keeping every hull off static obstacles (sandbars, point hazards).

The boat sees an obstacle as the nearest point of its edge, in its own body frame
(x forward, y starboard; onboard/perception/hazard.py), with a flag when it is on
it. What the law asks for is then changed in three ways, all zero far from every
obstacle (so the formation law is untouched there):

- approach limit: towards each hazard within `hazard_influence_m`, the speed
  along the direction to it may not exceed what the boat can brake away before
  `hazard_clearance_m` (the braking envelope's form, avoidance.py); only that
  component is cut, the tangential one is kept, so a boat slides along the edge;
- skirting: where the cut would leave less than `hazard_slide_fraction` of the
  speed (the obstacle lies across the way), the speed goes along the edge
  instead, to the side the boat first chose for that obstacle, and it keeps to
  that side while the obstacle still stands in its way (within
  `hazard_commit_s`): a boat that turned back at every swing of the law's
  direction would hunt in front of the obstacle's middle for ever;
- repulsion: inside the clearance the limit is negative, a speed away from the
  edge of `hazard_gain_per_s` per metre inside, capped at the escape speed (on
  it: towards the nearest edge point, at the escape speed), so a boat the wind
  sets towards the obstacle turns its course out; a boat that holds still gets
  that speed as a push (`hazard_push`).

Why this rather than a plain potential field, and what it does to convergence:
docs/formation.md, "Obstacles".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Iterable, NamedTuple

from onboard.formation.avoidance import HALF_PI, Cone, Surroundings
from onboard.formation.law import saturate
from onboard.formation.params import ControlParams


class HazardPoint(NamedTuple):
    """An obstacle's nearest edge point, body frame, cleaned."""
    obstacle_id: int
    x_fwd_m: float
    y_stbd_m: float
    distance_m: float
    inside: bool

    @property
    def towards(self) -> tuple[float, float]:
        """The unit vector into the obstacle (from the edge point, away from the boat
        when it is on it)."""
        if self.distance_m <= 0.0:
            return (1.0, 0.0)
        ux, uy = self.x_fwd_m / self.distance_m, self.y_stbd_m / self.distance_m
        return (-ux, -uy) if self.inside else (ux, uy)

    @property
    def gap_m(self) -> float:
        """How far the boat is outside the obstacle (negative on it)."""
        return -self.distance_m if self.inside else self.distance_m


def clean_hazards(hazards: Iterable[object]) -> tuple[HazardPoint, ...]:
    """Records with obstacle_id, x_fwd_m, y_stbd_m and inside; those without a finite
    position are left out."""
    out = []
    for h in hazards:
        x, y = getattr(h, "x_fwd_m", None), getattr(h, "y_stbd_m", None)
        if not all(isinstance(v, (int, float)) and math.isfinite(v) for v in (x, y)):
            continue
        out.append(HazardPoint(int(h.obstacle_id), float(x), float(y), math.hypot(x, y),
                               bool(getattr(h, "inside", False))))
    return tuple(out)


def approach_limit_mps(gap_m: float, inside: bool, params: ControlParams, lag_s: float) -> float:
    """Largest speed towards an obstacle gap_m outside it (module doc): outside the
    clearance, what can be braked to nought before it (sqrt(decel * room), less what
    the surge lag overshoots); inside, negative: the boat must move away at
    hazard_gain_per_s per metre inside, at most the escape speed (at it, on it)."""
    room = gap_m - params.hazard_clearance_m
    if inside:
        return -params.escape_speed_mps
    if room <= 0.0:
        return -min(params.escape_speed_mps, params.hazard_gain_per_s * -room)
    decel = params.brake_decel_mps2
    return max(0.0, math.sqrt(decel * room) - decel * lag_s)


def hazard_push(hazards: tuple[HazardPoint, ...], params: ControlParams) -> tuple[float, float]:
    """The repulsion inside the clearance (module doc), body frame: what a boat that
    holds still must do."""
    sx = sy = 0.0
    for h in hazards:
        allowed = approach_limit_mps(h.gap_m, h.inside, params, 0.0)
        if allowed >= 0.0:
            continue
        tx, ty = h.towards
        sx += allowed * tx
        sy += allowed * ty
    return saturate((sx, sy), params.escape_speed_mps)


def with_hazard_cones(around: Surroundings, hazards: tuple[HazardPoint, ...],
                      params: ControlParams) -> Surroundings:
    """The surroundings with a half-plane cone towards every obstacle whose clearance
    the boat is inside: the cones' deflection, gridlock escape and the hull's check
    of its leading end then keep off it as off a boat that close."""
    cones = tuple(Cone(math.atan2(h.towards[1], h.towards[0]), HALF_PI)
                  for h in hazards if h.gap_m < params.hazard_clearance_m)
    return replace(around, cones=around.cones + cones) if cones else around


@dataclass
class HazardSkirt:
    """The approach limit and the skirting, with the side chosen per obstacle."""
    params: ControlParams
    lag_s: float = 0.0
    _sides: dict = field(default_factory=dict)      # obstacle id -> (side +1 starboard / -1, last time in the way)

    def cut(self, velocity_body: tuple[float, float], hazards: tuple[HazardPoint, ...]) -> tuple[float, float]:
        """velocity_body with its speed towards each obstacle cut to the approach limit."""
        vx, vy = velocity_body
        for h in hazards:
            if h.gap_m >= self.params.hazard_influence_m:
                continue
            tx, ty = h.towards
            excess = vx * tx + vy * ty - approach_limit_mps(h.gap_m, h.inside, self.params, self.lag_s)
            if excess > 0.0:
                vx, vy = vx - excess * tx, vy - excess * ty
        return (vx, vy)

    def limit(self, velocity_body: tuple[float, float], hazards: tuple[HazardPoint, ...],
              now_s: float) -> tuple[tuple[float, float], bool]:
        """velocity_body kept off the hazards; and whether it skirts one."""
        p = self.params
        vx, vy = velocity_body
        skirting = False
        self._sides = {k: v for k, v in self._sides.items() if now_s - v[1] <= p.hazard_commit_s}
        for h in hazards:
            if h.gap_m >= p.hazard_influence_m:
                continue
            tx, ty = h.towards
            closing = vx * tx + vy * ty
            allowed = approach_limit_mps(h.gap_m, h.inside, p, self.lag_s)
            if closing <= allowed:
                continue
            speed = math.hypot(vx, vy)
            # the tangent to starboard of the way into the obstacle
            px, py = -ty, tx
            along = vx * px + vy * py
            cut_x, cut_y = vx - (closing - allowed) * tx, vy - (closing - allowed) * ty
            if math.hypot(cut_x, cut_y) >= p.hazard_slide_fraction * speed:
                vx, vy = cut_x, cut_y
                continue
            known = self._sides.get(h.obstacle_id)
            side = known[0] if known is not None else (1.0 if along >= 0.0 else -1.0)
            self._sides[h.obstacle_id] = (side, now_s)
            tangential = math.sqrt(max(0.0, speed * speed - allowed * allowed))     # 0: it only backs off
            vx = allowed * tx + side * tangential * px
            vy = allowed * ty + side * tangential * py
            skirting = True
        return (vx, vy), skirting
