"""Plane geometry in the local NED frame (x north, y east); angles from north,
clockwise positive, wrapped to (-pi, pi] (team convention)."""
from __future__ import annotations

import math


def bearing_rad(from_ne: tuple[float, float], to_ne: tuple[float, float]) -> float:
    """Direction from one NED point to another, from north, clockwise."""
    return math.atan2(to_ne[1] - from_ne[1], to_ne[0] - from_ne[0])


def distance_m(a_ne: tuple[float, float], b_ne: tuple[float, float]) -> float:
    return math.hypot(b_ne[0] - a_ne[0], b_ne[1] - a_ne[1])


def path_frame_errors(start_ne: tuple[float, float], path_angle_rad: float,
                      point_ne: tuple[float, float]) -> tuple[float, float]:
    """(along_track_m, cross_track_m) of a point in the path-fixed frame of a
    straight line through `start_ne` pointing at `path_angle_rad`: e = R(alpha)^T (p - p_k)
    as in Lekkas & Fossen, "Line-of-Sight Guidance for Path Following of Marine
    Vehicles" (2014), section on steering laws for straight lines.
    Cross-track is positive to the right (starboard side) of the direction of travel."""
    dn = point_ne[0] - start_ne[0]
    de = point_ne[1] - start_ne[1]
    c, s = math.cos(path_angle_rad), math.sin(path_angle_rad)
    return dn * c + de * s, -dn * s + de * c
