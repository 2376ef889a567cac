"""Mirror unfolding: a swarm that has formed the mirror image of its shape.

The gains admit every rotation, scaling and translation of the shape but not its
mirror image, so a swarm that gathers mirrored is driven to turn itself inside out:
each half of the shape through the other. Boats that meet head on in that passage
are stopped by the collision cones, and the swarm stays squeezed, mirrored, for
good. A boat can tell the state from its own view: the offsets of its row fit the
mirrored shape (q_j = a conj(z_j - z_i)) far better than the shape (q_j =
a (z_j - z_i)). It then slides along the mirror's image of the shape's x axis,
the boats above that axis one way and those below it the other (`AgentGains.
mirror_side`), so that the halves pass each other interleaved rather than head on.
Every boat fits the same mirrored swarm, so they agree on the axis whatever their
frames; the sense is a rotation sense, which every boat shares.

Shape plane, complex, in the boat's own body frame (frames.py). Pure. Why and what
it was measured on: docs/formation.md, "Mirror unfolding".
"""
from __future__ import annotations

import math

from onboard.formation.frames import body_to_plane, plane_to_body
from onboard.formation.observations import Observations
from onboard.formation.params import AgentGains, ControlParams

# Fewer neighbours than this and a similarity fits both the shape and its mirror
# image exactly (two offsets, four real unknowns): no verdict.
MIN_NEIGHBOURS = 3


def mirror_fit(gains: AgentGains, observations: Observations) -> tuple[float, float, complex] | None:
    """(rms residual of the shape's best similarity fit, m; the same for its mirror
    image; the mirror map a, q = a conj(z_j - z_i)), from the row neighbours in view;
    None with fewer than MIN_NEIGHBOURS of them."""
    pairs = []
    for j, b in gains.desired_offset.items():
        o = observations.get(j)
        if o is not None:
            pairs.append((body_to_plane(o.x_fwd_m, o.y_stbd_m), b))
    norm = sum(abs(b) ** 2 for _, b in pairs)
    if len(pairs) < MIN_NEIGHBOURS or norm == 0.0:
        return None
    direct = sum(b.conjugate() * q for q, b in pairs) / norm
    mirrored = sum(b * q for q, b in pairs) / norm
    direct_m = math.sqrt(sum(abs(q - direct * b) ** 2 for q, b in pairs) / len(pairs))
    mirrored_m = math.sqrt(sum(abs(q - mirrored * b.conjugate()) ** 2 for q, b in pairs) / len(pairs))
    return direct_m, mirrored_m, mirrored


def mirror_shear(gains: AgentGains, observations: Observations, params: ControlParams) -> tuple[float, float]:
    """The slide (body frame, m/s) of a boat that sees its row mirrored: mirror_shear_mps
    along the mirror's image of the shape's x axis, against its side of that axis
    (counter-clockwise as seen from above). Zero for a boat on the axis or of a shape
    without unfold_mirror, and while the mirror's fit is not below mirror_fit_ratio
    of the shape's."""
    if gains.mirror_side == 0.0 or params.mirror_shear_mps <= 0.0:
        return (0.0, 0.0)
    fit = mirror_fit(gains, observations)
    if fit is None:
        return (0.0, 0.0)
    direct_m, mirrored_m, mirrored = fit
    if not mirrored_m < params.mirror_fit_ratio * direct_m or mirrored == 0:
        return (0.0, 0.0)
    return plane_to_body(-gains.mirror_side * params.mirror_shear_mps * mirrored / abs(mirrored))
