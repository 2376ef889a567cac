"""Static obstacles in the simulated water: sandbars (polygons) and point hazards
(circles), and the geometry the sensor, the renderer and the metrics need.

World frame: local NED, (north_m, east_m). A sandbar is a simple polygon given by
its vertices in either winding; a point hazard is a disc of `radius_m` about its
centre. The one question every user asks is where the nearest point of an
obstacle's edge is from a place, and whether the place is inside: the sensor
reports that point, the metrics its distance. The sensor also reports the
obstacle's extent as seen from the place (`silhouette_ends`): the points of its
outline, within a range, at the smallest and largest bearing, i.e. where the
obstacle ends to port and to starboard of the nearest point.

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


def _clip_to_disc(a: tuple[float, float], b: tuple[float, float], radius_m: float
                  ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The part of segment a-b (relative to the disc's centre) within radius_m, or None."""
    dx, dy = b[0] - a[0], b[1] - a[1]
    qa = dx * dx + dy * dy
    qb = 2.0 * (a[0] * dx + a[1] * dy)
    qc = a[0] * a[0] + a[1] * a[1] - radius_m * radius_m
    if qa == 0.0:
        return (a, b) if qc <= 0.0 else None
    disc = qb * qb - 4.0 * qa * qc
    if disc < 0.0:
        return None
    root = math.sqrt(disc)
    t0, t1 = max(0.0, (-qb - root) / (2.0 * qa)), min(1.0, (-qb + root) / (2.0 * qa))
    if t0 > t1:
        return None
    return (a[0] + t0 * dx, a[1] + t0 * dy), (a[0] + t1 * dx, a[1] + t1 * dy)


def silhouette_ends(obstacle: Obstacle, north_m: float, east_m: float, range_m: float
                    ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """Where the obstacle ends as seen from a place, world NED: (port end, starboard
    end), the points of its outline within range_m at the smallest and largest
    bearing measured from the nearest edge point's (a boat facing the nearest point
    has the first on its left). None when the place is on the obstacle (it then
    surrounds the place) or no part of it is within range_m."""
    near = obstacle.nearest(north_m, east_m)
    if near.inside or near.distance_m > range_m:
        return None
    ref = math.atan2(near.east_m - east_m, near.north_m - north_m)
    outline = obstacle.outline_ned_m()
    port = stbd = None
    for k in range(len(outline)):
        a = (outline[k][0] - north_m, outline[k][1] - east_m)
        b = (outline[(k + 1) % len(outline)][0] - north_m, outline[(k + 1) % len(outline)][1] - east_m)
        clipped = _clip_to_disc(a, b, range_m)
        if clipped is None:
            continue
        # along a straight piece the bearing is monotonic: its extremes are its ends
        for dn, de in clipped:
            rel = math.remainder(math.atan2(de, dn) - ref, 2.0 * math.pi)
            if port is None or rel < port[0]:
                port = (rel, dn, de)
            if stbd is None or rel > stbd[0]:
                stbd = (rel, dn, de)
    if port is None:
        return ((near.north_m, near.east_m),) * 2
    return ((north_m + port[1], east_m + port[2]), (north_m + stbd[1], east_m + stbd[2]))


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
