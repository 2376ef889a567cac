"""Collision avoidance: keeping clear of every boat seen, neighbour or not.

The boats around this one this step (those seen now and those seen within
obstacle_hold_s, `ObstacleMemory`) are gathered once into `Surroundings`, with
their distances, bearings and collision cones, and every part that keeps clear of
them reads that: the cones' deflection and stop (`avoid_collisions`), the gridlock
escape (`Gridlock`), the braking envelope, the separation push, and the hull
command's checks of the leading end. Body frame throughout: (x_fwd, y_stbd),
bearings atan2(y_stbd, x_fwd), starboard positive. Derivation, the stability
argument and reasons: docs/formation.md, "Control law" item 4, "Separation push" and
"Braking envelope and the surge lag".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import NamedTuple

from onboard.angles import wrap_pi
from onboard.formation.law import saturate
from onboard.formation.observations import Observation, Observations
from onboard.formation.params import ControlParams

HALF_PI = math.pi / 2
# A deflected direction sits this far outside the cone's edge (rad). Not zero:
# the heading loop approaches its target asymptotically, and a target exactly on
# the edge would leave the bow a hair inside the cone, where the boat may not
# move (hull_command.boat_command), for ever.
EDGE_MARGIN_RAD = math.radians(6.0)


class Cone(NamedTuple):
    """The directions (body frame) whose ray passes within avoid_radius_m of a boat."""
    bearing_rad: float
    half_angle_rad: float


@dataclass(frozen=True, slots=True)
class Obstacle:
    """A boat to keep clear of, body frame."""
    boat_id: int
    x_fwd_m: float
    y_stbd_m: float
    distance_m: float
    bearing_rad: float           # atan2(y_stbd, x_fwd)


@dataclass(frozen=True)
class Surroundings:
    """Every boat this one keeps clear of this step, and the cones they make."""
    seen: dict[int, Observation]          # now, or within obstacle_hold_s (last position)
    obstacles: tuple[Obstacle, ...]
    cones: tuple[Cone, ...]


@dataclass(frozen=True)
class Avoidance:
    velocity_body: tuple[float, float]
    mode: str                  # clear | deflected | blocked | escape


def surge_lag_s(params: ControlParams) -> float:
    """The lag of the speed behind a falling limit, which the braking envelope holds back."""
    return params.speed_time_constant_s if params.surge_model else 0.0


def closed_radius_m(params: ControlParams) -> float:
    """Within this distance of a boat, no speed towards it fits the braking envelope:
    the keep-out radius plus the gap the surge lag eats (decel * lag^2)."""
    return params.avoid_radius_m + params.brake_decel_mps2 * surge_lag_s(params) ** 2


def collision_cones(obstacles: tuple[Obstacle, ...], params: ControlParams) -> tuple[Cone, ...]:
    """A cone for every obstacle within detect_radius_m: half-angle asin(avoid / d),
    90 deg once d <= closed_radius_m. Inside that radius the braking envelope stops
    every direction that closes on the boat, not only those that would hit it: a
    narrower cone would let the deflection pick a direction the envelope then
    brakes to nought, and a boat deflected at speed zero is never blocked, so it
    never escapes."""
    cones = []
    closed = closed_radius_m(params)
    for o in obstacles:
        dist = o.distance_m
        if dist >= params.detect_radius_m:
            continue
        half = HALF_PI if dist <= closed else math.asin(params.avoid_radius_m / dist)
        cones.append(Cone(o.bearing_rad, half))
    return tuple(cones)


def surroundings(seen: Observations, params: ControlParams) -> Surroundings:
    """Surroundings of the boats in seen (cleaned; in their order)."""
    obstacles = tuple(Obstacle(j, o.x_fwd_m, o.y_stbd_m, math.hypot(o.x_fwd_m, o.y_stbd_m),
                               math.atan2(o.y_stbd_m, o.x_fwd_m)) for j, o in seen.items())
    return Surroundings(dict(seen), obstacles, collision_cones(obstacles, params))


@dataclass
class ObstacleMemory:
    """Boats seen within hold_s keep counting for avoidance at their last body-frame
    position (a little stale): one missed detection must not open a hole in the
    cones."""
    hold_s: float
    _last_seen: dict = field(default_factory=dict)      # id -> (time_s, Observation)

    def recall(self, seen: Observations, now_s: float) -> dict[int, Observation]:
        """seen, plus the boats seen within hold_s but not now."""
        for j, o in seen.items():
            self._last_seen[j] = (now_s, o)
        self._last_seen = {j: v for j, v in self._last_seen.items() if now_s - v[0] <= self.hold_s}
        return {j: o for j, (_, o) in self._last_seen.items()}


def inside_cone(angle_rad: float, cones: tuple[Cone, ...]) -> bool:
    return any(abs(wrap_pi(angle_rad - c)) < half for c, half in cones)


def _nearest_free(theta: float, cones: tuple[Cone, ...], limit_rad: float):
    """Free direction nearest to theta with |offset| < limit_rad (ties to starboard,
    i.e. positive offset), or None. The nearest free direction lies on a cone edge."""
    best = None
    for c, half in cones:
        for edge in (c + half + EDGE_MARGIN_RAD, c - half - EDGE_MARGIN_RAD):
            if inside_cone(edge, cones):
                continue
            offset = wrap_pi(edge - theta)
            if abs(offset) >= limit_rad:
                continue
            key = (round(abs(offset), 9), 0 if offset >= 0 else 1)
            if best is None or key < best[0]:
                best = (key, theta + offset)
    return None if best is None else best[1]


def avoid_collisions(velocity_body: tuple[float, float], around: Surroundings,
                     params: ControlParams, escape: bool = False) -> Avoidance:
    """Turn the desired velocity out of the collision cones, keeping its speed, by less
    than 90 deg, or stop; escaping, by any angle at escape_speed_mps at most."""
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return Avoidance((0.0, 0.0), "clear")
    theta = math.atan2(vy, vx)
    if not inside_cone(theta, around.cones):
        return Avoidance((vx, vy), "clear")
    turned = _nearest_free(theta, around.cones, HALF_PI)
    if turned is not None:
        return Avoidance((speed * math.cos(turned), speed * math.sin(turned)), "deflected")
    if escape:
        turned = _nearest_free(theta, around.cones, math.pi + 1e-9)
        if turned is not None:
            s = min(speed, params.escape_speed_mps)
            return Avoidance((s * math.cos(turned), s * math.sin(turned)), "escape")
    return Avoidance((0.0, 0.0), "blocked")


def escape_wait_s(params: ControlParams, boat_id: int) -> float:
    """How long a boat stays blocked before it escapes: staggered by id, so that
    neighbours do not all move at once."""
    return params.gridlock_wait_s + params.gridlock_stagger_s * (boat_id % 10)


@dataclass
class Gridlock:
    """The gridlock timer: blocked for wait_s -> escape for duration_s, then wait again."""
    wait_s: float
    duration_s: float
    _blocked_since_s: float | None = None
    _escape_until_s: float | None = None

    def clear(self) -> None:
        """Not blocked this step."""
        self._blocked_since_s = self._escape_until_s = None

    def escaping(self, now_s: float) -> bool:
        """Blocked this step: whether the boat escapes now."""
        if self._blocked_since_s is None:
            self._blocked_since_s = now_s
        if self._escape_until_s is None and now_s - self._blocked_since_s >= self.wait_s:
            self._escape_until_s = now_s + self.duration_s
        if self._escape_until_s is not None:
            if now_s < self._escape_until_s:
                return True
            self._blocked_since_s, self._escape_until_s = now_s, None   # spent: wait again
        return False


def separation_velocity(around: Surroundings, params: ControlParams) -> tuple[float, float]:
    """Away from every boat inside the keep-out radius, by separation_gain_per_s
    times how far inside it is, capped at escape_speed_mps (body frame)."""
    if params.separation_gain_per_s <= 0.0:
        return (0.0, 0.0)
    sx = sy = 0.0
    for o in around.obstacles:
        if 0.0 < o.distance_m < params.avoid_radius_m:
            push = params.separation_gain_per_s * (params.avoid_radius_m - o.distance_m)
            sx -= push * o.x_fwd_m / o.distance_m
            sy -= push * o.y_stbd_m / o.distance_m
    return saturate((sx, sy), params.escape_speed_mps)


def braking_speed_limit(direction_rad: float, around: Surroundings, params: ControlParams) -> float:
    """Largest speed along direction_rad (body frame) inside the braking envelope:
    towards each boat, both together can stop before the keep-out radius."""
    limit = math.inf
    # With the mission's surge model, the speed follows a falling limit with its time
    # constant: it overshoots the envelope by about decel * lag, so that much is held back.
    lag = surge_lag_s(params)
    for o in around.obstacles:
        closing = math.cos(o.bearing_rad - direction_rad)
        if closing <= 1e-9:
            continue
        gap = max(0.0, o.distance_m - params.avoid_radius_m)
        v = math.sqrt(params.brake_decel_mps2 * gap) - params.brake_decel_mps2 * lag
        limit = min(limit, max(0.0, v) / closing)
    return limit


def limit_for_braking(velocity_body: tuple[float, float], around: Surroundings,
                      params: ControlParams) -> tuple[float, float]:
    """velocity_body slowed, direction kept, to the braking envelope."""
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return (0.0, 0.0)
    limit = braking_speed_limit(math.atan2(vy, vx), around, params)
    if speed <= limit:
        return (vx, vy)
    return (vx * limit / speed, vy * limit / speed)
