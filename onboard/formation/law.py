"""The formation law: one boat's desired velocity from what it sees of its row.

Pure functions and one small accumulator: the barycentric and distance terms with
their saturation, the row re-balanced over the neighbours in view, the boat's own
fit of the shape, the cruise seen through that fit, the loose start's distance
scale and the integral action in the compass frame. Inputs are cleaned
observations (observations.py), body frame; velocities are (x_fwd, y_stbd) m/s;
the law itself works in the shape plane (frames.py). Derivation and reasons:
docs/formation.md, "Control law" items 1-3, "Neighbours missing from the input",
"Loose start", "Integral action in the compass frame" and "Cruise".
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

from onboard.formation.frames import body_to_compass, body_to_plane, compass_to_body, plane_to_body
from onboard.formation.observations import Observations
from onboard.formation.params import AgentGains, ControlParams


def linear_fade(value: float, zero_at: float, full_at: float) -> float:
    """0 at or beyond zero_at, 1 at or beyond full_at (either side of it), linear
    between: how much of the cruise applies by fit residual or by coverage."""
    if (value - zero_at) * (full_at - zero_at) <= 0.0:
        return 0.0
    if (value - full_at) * (full_at - zero_at) >= 0.0:
        return 1.0
    return (value - zero_at) / (full_at - zero_at)


def saturate(velocity: tuple[float, float], max_speed_mps: float) -> tuple[float, float]:
    """velocity scaled down to max_speed_mps if faster, its direction kept."""
    speed = math.hypot(*velocity)
    if speed <= max_speed_mps:
        return velocity
    return (velocity[0] * max_speed_mps / speed, velocity[1] * max_speed_mps / speed)


def loose_scale(params: ControlParams, started_s: float | None, now_s: float) -> float:
    """The loose start's factor on the desired distances at now_s, for a controller
    that took its first step at started_s (None: not yet, so still loose); 1 when the
    loose start is off or over."""
    if params.loose_scale == 1.0:
        return 1.0
    if started_s is None:
        return params.loose_scale
    elapsed = now_s - started_s - params.loose_hold_s
    if elapsed <= 0:
        return params.loose_scale
    if params.loose_ramp_s == 0 or elapsed >= params.loose_ramp_s:
        return 1.0
    return params.loose_scale - (params.loose_scale - 1.0) * elapsed / params.loose_ramp_s


def formation_velocity(gains: AgentGains, observations: Observations, params: ControlParams,
                       scale: float = 1.0) -> tuple[tuple[float, float], int]:
    """Desired velocity (x_fwd, y_stbd) m/s from the barycentric and distance terms,
    saturated; and how many of the boat's neighbours were used. scale multiplies the
    desired distances (the loose start)."""
    seen = {}
    for j in gains.gains:
        o = observations.get(j)
        if o is not None:
            seen[j] = body_to_plane(o.x_fwd_m, o.y_stbd_m)   # q_j - q_i, with q_i = 0 in i's own frame
    row = dict(gains.gains)
    if params.rebalance_missing and len(seen) < len(row) and gains.desired_offset:
        row = rebalanced_row(row, gains.desired_offset, seen)
    # The distance term's stiffness on a boat grows with its number of neighbours;
    # above distance_neighbours_ref the slope falls as ref / n so that a boat with
    # many does not hunt against the hull's lags. The cap g e0 pi/2, which gathers a
    # scattered swarm, is kept: e0 grows as the slope falls.
    slope_factor = 1.0
    if 0 < params.distance_neighbours_ref < len(gains.gains):
        slope_factor = params.distance_neighbours_ref / len(gains.gains)
    g = params.distance_gain_mps * slope_factor
    e0 = params.distance_saturation_m / slope_factor
    u = 0j
    used = 0
    for j, q in seen.items():
        u += params.gain_per_s * row[j] * q
        dist = abs(q)
        if dist > 1e-9 and g > 0:
            u += g * e0 * math.atan((dist - scale * gains.desired_distance_m[j]) / e0) * q / dist
        used += 1
    if params.apart_non_neighbours and g > 0:
        # The design graph leaves out pairs beyond its range, so nothing in the row
        # keeps such a pair apart: a fold (diagonal corners side by side) satisfies
        # every edge. One-sided, and zero once the pair is as far apart as the shape
        # puts it, so the shape's equilibrium is kept.
        for j, apart_m in gains.apart_m.items():
            o = observations.get(j)
            if o is None:
                continue
            q = body_to_plane(o.x_fwd_m, o.y_stbd_m)
            dist = abs(q)
            if 1e-9 < dist < scale * apart_m:
                u += g * e0 * math.atan((dist - scale * apart_m) / e0) * q / dist
    speed = abs(u)
    if speed > params.max_speed_mps:
        u *= params.max_speed_mps / speed
    return plane_to_body(u), used


def rebalanced_row(row: Mapping[int, complex], desired_offset: Mapping[int, complex],
                   seen: Mapping[int, complex]) -> dict[int, complex]:
    """The nearest row (least squares) over the neighbours in view that still has the
    desired shape as an equilibrium: sum_j w_j (z_j - z_i) = 0. With every neighbour
    in view the full row satisfies it already and is returned unchanged."""
    b = {j: desired_offset[j] for j in seen}
    residual = sum(row[j] * b[j] for j in seen)
    norm = sum(abs(v) ** 2 for v in b.values())
    if norm == 0.0:
        return {j: 0j for j in seen}
    return {j: row[j] - b[j].conjugate() * residual / norm for j in seen}


def shape_orientation(gains: AgentGains, observations: Observations) -> tuple[complex, float, int] | None:
    """How the desired shape sits in this boat's body frame, from the neighbours it
    sees: (e^{i phi}, rms fit residual m, neighbours used), phi the rotation from the
    shape plane to the body plane that best maps the desired offsets z_j - z_i onto the
    measured q_j (least squares about the boat itself), or None with fewer than 2."""
    num = 0j
    pairs = []
    for j, b in gains.desired_offset.items():
        o = observations.get(j)
        if o is None or b == 0:
            continue
        q = body_to_plane(o.x_fwd_m, o.y_stbd_m)
        pairs.append((q, b))
        num += b.conjugate() * q
    if len(pairs) < 2 or abs(num) == 0.0:
        return None
    rot = num / abs(num)
    residual = math.sqrt(sum(abs(q - rot * b) ** 2 for q, b in pairs) / len(pairs))
    return rot, residual, len(pairs)


def oriented_fit(gains: AgentGains, observations: Observations,
                 params: ControlParams) -> tuple[complex, float]:
    """(the shape's orientation in the body plane, how good the fit is): 1 while the
    boat's own fit of the shape has an rms residual of at most cruise_fit_full_m, 0 at
    cruise_fit_zero_m or worse (or with fewer than 2 neighbours), linear between."""
    fit = shape_orientation(gains, observations)
    if fit is None:
        return 1 + 0j, 0.0
    rot, residual, _ = fit
    return rot, linear_fade(residual, zero_at=params.cruise_fit_zero_m, full_at=params.cruise_fit_full_m)


def cruise_velocity(gains: AgentGains, observations: Observations,
                    params: ControlParams) -> tuple[float, float]:
    """The common cruise velocity (x_fwd, y_stbd) in this boat's body frame: the shape
    plane's cruise direction seen through the boat's own fit of the shape, faded out
    while the fit is poor (a tangled start has no meaningful shape orientation)."""
    return cruise_through_fit(*oriented_fit(gains, observations, params), params)


def cruise_through_fit(rot: complex, fade: float, params: ControlParams) -> tuple[float, float]:
    """cruise_velocity from a fit already made (oriented_fit)."""
    if params.cruise_speed_mps <= 0.0 or fade == 0.0:
        return (0.0, 0.0)
    direction = rot * complex(math.cos(math.radians(params.cruise_direction_deg)),
                              math.sin(math.radians(params.cruise_direction_deg)))
    return plane_to_body(params.cruise_speed_mps * fade * direction)


@dataclass
class CompassIntegral:
    """The integral action: the law's velocity integrated in the compass frame
    (north' + i east'), whose k_i multiple is a steady push against steady relative
    drift. The compass frame because the push belongs to the wind and the water, not
    to the bow; a compass offset is a constant rotation of it, and the velocity goes
    in and the push comes out through the same heading, so the offset cancels."""
    params: ControlParams
    value_m: complex = 0j              # compass frame, m; k_i times it is the push, m/s
    _time_s: float | None = None

    @property
    def push_compass(self) -> complex:
        """k_i times the integral: the steady push, m/s, compass frame (north' + i east')."""
        return self.params.integral_gain_per_s * self.value_m

    def _off(self, heading_rad: float | None) -> bool:
        return self.params.integral_gain_per_s <= 0.0 or heading_rad is None or not math.isfinite(heading_rad)

    def push_body(self, heading_rad: float | None) -> tuple[float, float]:
        """The push in the body frame (x_fwd, y_stbd) m/s at heading_rad; zero without
        a heading."""
        if self._off(heading_rad):
            return (0.0, 0.0)
        return compass_to_body(self.push_compass, heading_rad)

    def accumulate(self, velocity_body: tuple[float, float], heading_rad: float | None, now_s: float,
                   active: bool) -> None:
        """Integrate velocity_body over the time since the last call (at most 0.5 s), if
        active and it is slower than integral_zone_mps; |k_i I| stays within
        integral_limit_mps."""
        p = self.params
        if self._off(heading_rad):
            return
        dt = 0.0 if self._time_s is None else min(max(now_s - self._time_s, 0.0), 0.5)
        self._time_s = now_s
        if not active or math.hypot(*velocity_body) >= p.integral_zone_mps:
            return
        self.value_m += body_to_compass(velocity_body, heading_rad) * dt
        cap = p.integral_limit_mps / p.integral_gain_per_s
        if abs(self.value_m) > cap:
            self.value_m *= cap / abs(self.value_m)
