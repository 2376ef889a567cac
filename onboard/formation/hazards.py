"""Keeping every hull off static obstacles (sandbars, point hazards).

The boat sees an obstacle as the nearest point of its edge, in its own body frame
(x forward, y starboard; onboard/perception/hazard.py), with a flag when it is on
it, and where it ends to port and to starboard. What the law asks for is then
changed in four ways, all zero far from every obstacle (so the formation law is
untouched there):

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
- one side: when the boat sees other boats behind the obstacle (within its
  extent, `HazardPoint.ends`), the boats on the side with fewer of them (on a
  tie, the side without the lowest id) go round and the others keep to the
  two rules above. Every boat that sees the same boats counts the same, with
  no message: a formation whose place lies across the obstacle ends on one
  side of it instead of holding on both. Those that go round skirt towards one
  end whenever the law presses them into the obstacle, glancing or not, until
  nobody is behind it any more: the end nearer to the boats behind, or, when
  neither is clearly nearer, the starboard end (the same for every boat on that
  side, all facing the obstacle);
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
from typing import Iterable, Mapping, NamedTuple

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
    ends: tuple[tuple[float, float], tuple[float, float]] | None = None    # (port, starboard), body frame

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


def _finite_numbers(values) -> bool:
    return all(isinstance(v, (int, float)) and math.isfinite(v) for v in values)


def _clean_ends(raw) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Two finite (x, y) points, or None (unknown extent)."""
    try:
        (ax, ay), (bx, by) = raw
    except (TypeError, ValueError):
        return None
    return ((float(ax), float(ay)), (float(bx), float(by))) if _finite_numbers((ax, ay, bx, by)) else None


def clean_hazards(hazards: Iterable[object]) -> tuple[HazardPoint, ...]:
    """Records with obstacle_id, x_fwd_m, y_stbd_m, inside and optionally ends; those
    without a finite position are left out, bad ends count as unknown."""
    out = []
    for h in hazards:
        x, y = getattr(h, "x_fwd_m", None), getattr(h, "y_stbd_m", None)
        if not _finite_numbers((x, y)):
            continue
        out.append(HazardPoint(int(h.obstacle_id), float(x), float(y), math.hypot(x, y),
                               bool(getattr(h, "inside", False)), _clean_ends(getattr(h, "ends", None))))
    return tuple(out)


def _beyond_line(a: tuple[float, float], b: tuple[float, float], q: tuple[float, float]) -> bool:
    """q and the boat (the origin) lie on opposite sides of the line through a and b."""
    ux, uy = b[0] - a[0], b[1] - a[1]
    side_q = ux * (q[1] - a[1]) - uy * (q[0] - a[0])
    side_boat = ux * -a[1] - uy * -a[0]
    return side_q * side_boat < 0.0


def behind(hazard: HazardPoint, point: tuple[float, float]) -> bool:
    """Whether a point (body frame) lies beyond the obstacle as the boat sees it:
    within the bearings of its two ends and past the edge between the end on that
    side and the nearest point. False when the extent is unknown or the boat is on it."""
    if hazard.ends is None or hazard.inside or hazard.distance_m <= 0.0:
        return False
    near = (hazard.x_fwd_m, hazard.y_stbd_m)
    ref = math.atan2(near[1], near[0])
    port, stbd = hazard.ends
    rel = math.remainder(math.atan2(point[1], point[0]) - ref, 2.0 * math.pi)
    if math.remainder(math.atan2(port[1], port[0]) - ref, 2.0 * math.pi) <= rel <= 0.0:
        return _beyond_line(port, near, point) if port != near else False
    if 0.0 <= rel <= math.remainder(math.atan2(stbd[1], stbd[0]) - ref, 2.0 * math.pi):
        return _beyond_line(near, stbd, point) if stbd != near else False
    return False


# The boats that go round must all take the same end, and each picks it from its
# own noisy view: the end nearer to the boats beyond only when it is nearer by this
# share of the obstacle's extent, else the starboard end (facing the obstacle, the
# same end for every boat on that side).
END_CHOICE_MARGIN = 0.2


def way_round(hazard: HazardPoint, seen: Mapping[int, tuple[float, float]], own_id: int) -> float | None:
    """The one-side rule (module doc): None if no boat seen lies beyond the obstacle;
    0.0 if this boat's side waits; else the side (+1 starboard, -1 port) of the end
    it goes round: the end clearly nearer to the boats beyond, else starboard."""
    beyond = {j: q for j, q in seen.items() if behind(hazard, q)}
    if not beyond:
        return None
    here = [own_id] + [j for j in seen if j not in beyond]
    if len(beyond) < len(here) or (len(beyond) == len(here) and min(here) < min(beyond)):
        return 0.0
    cx = sum(q[0] for q in beyond.values()) / len(beyond)
    cy = sum(q[1] for q in beyond.values()) / len(beyond)
    port, stbd = hazard.ends
    margin = END_CHOICE_MARGIN * math.hypot(port[0] - stbd[0], port[1] - stbd[1])
    if math.hypot(port[0] - cx, port[1] - cy) < math.hypot(stbd[0] - cx, stbd[1] - cy) - margin:
        return -1.0
    return 1.0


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
    # obstacle id -> (side +1 starboard / -1, last time in the way, chosen by the one-side rule)
    _sides: dict = field(default_factory=dict)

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
              now_s: float, seen: Mapping[int, tuple[float, float]] | None = None,
              own_id: int = 0) -> tuple[tuple[float, float], bool]:
        """velocity_body kept off the hazards; and whether it skirts one. seen: the
        other boats in view (body frame) for the one-side rule; None: no rule."""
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
            end_side = way_round(h, seen, own_id) if seen else None
            if not end_side and math.hypot(cut_x, cut_y) >= p.hazard_slide_fraction * speed:
                vx, vy = cut_x, cut_y
                continue
            known = self._sides.get(h.obstacle_id)
            by_end = bool(end_side)
            if known is not None and known[2] == by_end:
                side = known[0]
            else:
                side = end_side if by_end else (1.0 if along >= 0.0 else -1.0)
            self._sides[h.obstacle_id] = (side, now_s, by_end)
            tangential = math.sqrt(max(0.0, speed * speed - allowed * allowed))     # 0: it only backs off
            vx = allowed * tx + side * tangential * px
            vy = allowed * ty + side * tangential * py
            skirting = True
        return (vx, vy), skirting
