"""Static obstacles in the simulated water: sandbars (polygons) and point hazards
(circles), and the geometry the sensor, the renderer and the metrics need.

World frame: local NED, (north_m, east_m). A sandbar is a simple polygon given by
its vertices in either winding; a point hazard is a disc of `radius_m` about its
centre. The one question every user asks is where the nearest point of an
obstacle's edge is from a place, and whether the place is inside: the sensor
reports that point, the metrics its distance.

Scenario form (`obstacles:`, a list):

    - {kind: sandbar, points_ned_m: [[n, e], [n, e], [n, e], ...]}
    - {kind: hazard, north_m: n, east_m: e, radius_m: r}
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


class ObstacleError(ValueError):
    """A scenario's obstacle that cannot be used; the message names the key."""


@dataclass(frozen=True)
class NearestPoint:
    """The nearest point of an obstacle's edge to a place, world NED."""
    north_m: float
    east_m: float
    distance_m: float          # from the place to that point, >= 0
    inside: bool               # the place is inside the obstacle

    @property
    def signed_distance_m(self) -> float:
        """Distance to the edge, negative inside."""
        return -self.distance_m if self.inside else self.distance_m


@dataclass(frozen=True)
class Sandbar:
    obstacle_id: int
    points_ned_m: tuple[tuple[float, float], ...]

    def nearest(self, north_m: float, east_m: float) -> NearestPoint:
        best: tuple[float, float, float] | None = None
        pts = self.points_ned_m
        for k in range(len(pts)):
            (n0, e0), (n1, e1) = pts[k], pts[(k + 1) % len(pts)]
            dn, de = n1 - n0, e1 - e0
            length2 = dn * dn + de * de
            t = 0.0 if length2 == 0.0 else max(0.0, min(1.0, ((north_m - n0) * dn + (east_m - e0) * de) / length2))
            pn, pe = n0 + t * dn, e0 + t * de
            d = math.hypot(north_m - pn, east_m - pe)
            if best is None or d < best[2]:
                best = (pn, pe, d)
        return NearestPoint(best[0], best[1], best[2], self.contains(north_m, east_m))

    def contains(self, north_m: float, east_m: float) -> bool:
        """Even-odd rule: a ray towards +east crosses the edges an odd number of times."""
        inside = False
        pts = self.points_ned_m
        for k in range(len(pts)):
            (n0, e0), (n1, e1) = pts[k], pts[(k + 1) % len(pts)]
            if (n0 > north_m) != (n1 > north_m):
                e_cross = e0 + (north_m - n0) * (e1 - e0) / (n1 - n0)
                if e_cross > east_m:
                    inside = not inside
        return inside

    def outline_ned_m(self) -> tuple[tuple[float, float], ...]:
        return self.points_ned_m

    def moved(self, north_m: float, east_m: float) -> "Sandbar":
        return Sandbar(self.obstacle_id, tuple((n + north_m, e + east_m) for n, e in self.points_ned_m))


@dataclass(frozen=True)
class Hazard:
    obstacle_id: int
    north_m: float
    east_m: float
    radius_m: float

    def nearest(self, north_m: float, east_m: float) -> NearestPoint:
        dn, de = north_m - self.north_m, east_m - self.east_m
        d = math.hypot(dn, de)
        if d == 0.0:
            dn, de = 1.0, 0.0              # at the centre every edge point is nearest: take north
        else:
            dn, de = dn / d, de / d
        return NearestPoint(self.north_m + dn * self.radius_m, self.east_m + de * self.radius_m,
                            abs(d - self.radius_m), d < self.radius_m)

    def moved(self, north_m: float, east_m: float) -> "Hazard":
        return Hazard(self.obstacle_id, self.north_m + north_m, self.east_m + east_m, self.radius_m)

    def outline_ned_m(self, sides: int = 24) -> tuple[tuple[float, float], ...]:
        return tuple((self.north_m + self.radius_m * math.cos(2 * math.pi * k / sides),
                      self.east_m + self.radius_m * math.sin(2 * math.pi * k / sides)) for k in range(sides))


Obstacle = Sandbar | Hazard


def _number(raw: Any, where: str, positive: bool = False) -> float:
    if isinstance(raw, bool) or not isinstance(raw, (int, float)) or not math.isfinite(raw):
        raise ObstacleError(f"{where}: expected a number, got {raw!r}")
    if positive and raw <= 0:
        raise ObstacleError(f"{where}: expected a number > 0, got {raw!r}")
    return float(raw)


def obstacles_from_list(raw: Any, where: str = "obstacles") -> tuple[Obstacle, ...]:
    """The scenario's `obstacles:` list (module doc); ids are 1, 2, ... in list order."""
    if raw is None:
        return ()
    if not isinstance(raw, list):
        raise ObstacleError(f"{where}: expected a list of obstacles, got {type(raw).__name__}")
    obstacles: list[Obstacle] = []
    for index, item in enumerate(raw):
        at = f"{where}[{index}]"
        if not isinstance(item, dict):
            raise ObstacleError(f"{at}: expected a mapping, got {type(item).__name__}")
        kind = item.get("kind")
        keys = {"sandbar": {"kind", "points_ned_m"},
                "hazard": {"kind", "north_m", "east_m", "radius_m"}}.get(kind)
        if keys is None:
            raise ObstacleError(f"{at}.kind: expected sandbar or hazard, got {kind!r}")
        unknown = sorted(set(item) - keys)
        if unknown:
            raise ObstacleError(f"{at}.{unknown[0]}: unknown key for a {kind}; known keys: "
                                f"{', '.join(sorted(keys))}")
        if kind == "sandbar":
            points = item.get("points_ned_m")
            if not isinstance(points, list) or len(points) < 3:
                raise ObstacleError(f"{at}.points_ned_m: expected at least 3 [north_m, east_m] points, "
                                    f"got {points!r}")
            parsed = []
            for k, p in enumerate(points):
                if not isinstance(p, list) or len(p) != 2:
                    raise ObstacleError(f"{at}.points_ned_m[{k}]: expected [north_m, east_m], got {p!r}")
                parsed.append((_number(p[0], f"{at}.points_ned_m[{k}]"),
                               _number(p[1], f"{at}.points_ned_m[{k}]")))
            obstacles.append(Sandbar(index + 1, tuple(parsed)))
        else:
            for key in ("north_m", "east_m", "radius_m"):
                if key not in item:
                    raise ObstacleError(f"{at}.{key}: missing (required)")
            obstacles.append(Hazard(index + 1, _number(item["north_m"], f"{at}.north_m"),
                                    _number(item["east_m"], f"{at}.east_m"),
                                    _number(item["radius_m"], f"{at}.radius_m", positive=True)))
    return tuple(obstacles)


def nearest_obstacle_distance_m(obstacles: tuple[Obstacle, ...], north_m: float, east_m: float) -> float:
    """Signed distance from a place to the nearest obstacle's edge (negative inside); inf if none."""
    return min((o.nearest(north_m, east_m).signed_distance_m for o in obstacles), default=math.inf)
