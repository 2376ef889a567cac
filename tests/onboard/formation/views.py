"""What boats of a shape see of each other, for the formation tests: body-frame views
of a swarm placed in the world (complex east + i north), and the conversions back."""
from __future__ import annotations

import math

import numpy as np

from onboard.formation.avoidance import Surroundings, surroundings
from onboard.formation.observations import Observation, clean_observations
from onboard.formation.params import ControlParams


def rotate(xy, angle):
    c, s = math.cos(angle), math.sin(angle)
    return (xy[0] * c - xy[1] * s, xy[0] * s + xy[1] * c)


def body_view(shape, boat_id, world_plane, heading_rad):
    """What boat_id measures (x fwd, y stbd) when the swarm sits at world_plane
    (complex, east + i north) and its bow points heading_rad (from north, clockwise)."""
    i = shape.index_of(boat_id)
    out = {}
    for j, other in enumerate(shape.ids):
        if j == i:
            continue
        d = world_plane[j] - world_plane[i]
        north, east = d.imag, d.real
        out[other] = (north * math.cos(heading_rad) + east * math.sin(heading_rad),
                      -north * math.sin(heading_rad) + east * math.cos(heading_rad))
    return out


def formed_views(design, rotation, offset, headings):
    """Every boat's view of the formed shape, turned by rotation and moved by offset,
    boat k's bow at headings[k]."""
    shape = design.shape
    world = shape.positions_m * np.exp(1j * rotation) + offset
    return {b: body_view(shape, b, world, headings[k]) for k, b in enumerate(shape.ids)}


def to_world(xy, heading):
    """Body (x fwd, y stbd) -> world NED as a complex east + i north (the plane)."""
    north = xy[0] * math.cos(heading) - xy[1] * math.sin(heading)
    east = xy[0] * math.sin(heading) + xy[1] * math.cos(heading)
    return complex(east, north)


def seen(pairs, own_id=None) -> dict[int, Observation]:
    """Pairs {id: (x_fwd, y_stbd)} as the cleaned observations a step works on."""
    return clean_observations(pairs, own_id)


def around(pairs, params: ControlParams) -> Surroundings:
    """Pairs {id: (x_fwd, y_stbd)} as the surroundings a step keeps clear of."""
    return surroundings(seen(pairs), params)
