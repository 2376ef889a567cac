"""The three frames of the formation controller and the conversions between them.

Body: x forward, y starboard, as (x_fwd, y_stbd) pairs. Shape plane: the shape's
drawing seen from above, counter-clockwise, as complex x + i y; a body vector
(x, y) is x - i y there. Compass: north' + i east', north' being whatever the
boat's compass calls north (any constant offset from true north). Why one
handedness everywhere matters: docs/formation.md, "Conventions".
"""
from __future__ import annotations

import math


def body_to_plane(x_fwd_m: float, y_stbd_m: float) -> complex:
    """Body (x forward, y starboard) -> shape-plane complex (counter-clockwise)."""
    return complex(x_fwd_m, -y_stbd_m)


def plane_to_body(c: complex) -> tuple[float, float]:
    """Shape-plane complex -> body (x forward, y starboard)."""
    return (c.real, -c.imag)


def body_to_compass(xy: tuple[float, float], heading_rad: float) -> complex:
    """A body-frame vector (x fwd, y stbd) in the compass frame, as north' + i east',
    for a boat whose bow points heading_rad (clockwise from north')."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return complex(xy[0] * c - xy[1] * s, xy[0] * s + xy[1] * c)


def compass_to_body(v: complex, heading_rad: float) -> tuple[float, float]:
    """A compass-frame vector (north' + i east') in the body frame (x fwd, y stbd)."""
    c, s = math.cos(heading_rad), math.sin(heading_rad)
    return (v.real * c + v.imag * s, -v.real * s + v.imag * c)
