"""Per-boat formation control from body-frame relative positions only.

Input each control step: the neighbours a boat sees, as {boat id: (x_fwd_m,
y_stbd_m)} in ITS OWN body frame (x forward, y starboard). Output: a
`FormationCommand` (heading change relative to the current heading, speed) for
the heading and speed controllers. No world position, no messages; the compass
heading (any constant offset from north will do) serves only as a steady frame for
the integral action (6) and the search memory (9).

1. Barycentric term (Fathian et al., IEEE T-RO 2021, arXiv 1807.11058, the
   single-integrator law u_i = sum_j A_ij (q_j - q_i)): each complex gain A_ij
   (gain_design.py) acts on the 2-vector q_j - q_i as the scaled rotation
   [[Re, -Im], [Im, Re]], i.e. as a complex product in the shape plane. In boat
   i's body frame q_i = 0 and q_j is the measurement. Why no common heading is
   needed: if boat i's frame is rotated by phi, every measurement is multiplied
   by e^{-i phi} and, since complex multiplication commutes, so is u_i; turned
   back into the world by the same rotation it is the same velocity. The law is
   rotation-equivariant per boat, so each boat may use its own frame.
2. Distance term (scale): the barycentric kernel contains every scaling of the
   shape, including the collapse to a point, so the swarm's size is fixed by
   sum_j g e0 atan((|q_ij| - d*_ij) / e0) q_ij / |q_ij| (after the authors' public
   MATLAB code, quadrotor `Sys.m`: eps_ij * atan(d_ij - d*_ij) * (q_j - q_i) with
   eps_ij = 1/(K d_ij), i.e. g = 1/K times the unit vector). g
   (distance_gain_mps) is the slope near d*, in m/s per m; e0
   (distance_saturation_m) caps the term at g e0 pi/2 per neighbour, so a far
   neighbour cannot outweigh the barycentric term (uncapped, a swarm could stall
   in a squashed mirror image of the shape). It is zero at the desired distances
   and rotation-equivariant (a scalar times the measured vector).
3. Saturation: |u| <= max_speed_mps (direction kept, Fathian et al. show the law
   is robust to input saturation).
4. Collision avoidance (Fathian et al., Sec. "collision avoidance"; their code
   `ColAvoid`): every seen boat within detect_radius_m defines a cone of
   directions whose ray passes within avoid_radius_m of it (half-angle
   asin(avoid/d), 90 deg once d <= avoid). If u points into a cone, it is turned
   to the nearest free direction, keeping |u|, provided the turn is less than
   90 deg; otherwise the boat stops. Stability argument (the paper's "relaxed"
   result): with L = -A Hermitian PSD and V = q^H L q, the closed loop
   q_dot = D k A q with D = diag(d_i) gives
       V_dot = -2 k sum_i Re(d_i) |(L q)_i|^2 <= 0   whenever Re(d_i) >= 0,
   and a turn by theta_i with |theta_i| < 90 deg times a speed factor s_i >= 0 is
   d_i = s_i e^{i theta_i}, Re(d_i) = s_i cos(theta_i) >= 0; stopping is d_i = 0.
   So deflecting and stopping never increase V. Ties go to starboard (the same
   rule on every boat: two boats meeting head on both turn right and pass port to
   port), and the search is done relative to u's own direction so the avoidance
   is exactly rotation-equivariant too.
   Gridlock: a boat blocked for gridlock_wait_s (+ a stagger by id, so neighbours
   do not all move at once) takes the nearest free direction even beyond 90 deg,
   at escape_speed_mps, for escape_duration_s or until the normal law is free
   again. This is a bounded excursion outside the V argument, made only when
   V cannot decrease through that boat anyway.
   Braking envelope: the cones act on directions, but a boat needs room to stop.
   The speed toward each seen boat j is limited so that both boats together can
   stop before the keep-out radius: v cos(angle to j) <= sqrt(a (d_j - avoid)),
   a = brake_decel_mps2 (each boat claims half the gap, v^2/(2a) = gap/2). It is a
   speed factor s_i in [0, 1], so it stays inside the V argument.
   avoid_radius_m must be below half the shape's nearest desired distance, or a
   boat cannot pass between two boats already in their places and inner slots
   become unreachable (params_for_shape checks it).
5. Nonholonomic boat: it moves along its axis, so the command is the direction of
   u relative to the bow (heading_rel_rad, starboard positive like heading) and a
   signed speed equal to the component of u along the bow, |u| cos(heading_rel).
   The velocity the boat then makes is u * cos(theta) e^{-i theta}: Re(d_i) =
   cos^2(theta) >= 0, the same argument as above. Stern first: a slow u (at most
   reverse_speed_mps) more than 90 deg + reverse_hysteresis_rad off the bow is
   made by backing along it instead of turning round (the heading change then
   points the stern at u, the speed is negative); the same cos^2 argument holds for
   the stern. While the leading end points into a collision cone the speed is 0
   (turn first), unless a boat is inside the keep-out and that end leads away
   from it (then only the braking envelope slows it: a wedged boat backs out of
   the intrusion instead of drifting with the wind).
6. Integral action (integral_gain_per_s): the law's velocity, integrated in the
   compass frame, pushes against steady relative drift (wind on hulls at
   different headings), which a proportional law meets only with a steady error.
   A compass offset is a constant rotation of that frame, so it cancels like the
   body frame's rotation in 1. The push applies, and the integral grows, only as
   far as the boat's own fit of the shape is good (as for the cruise, 7): near a
   tangle the law is slow, and a wound-up push held one for good.
7. Cruise (cruise_speed_mps): once a boat's own least-squares fit of the shape to
   its neighbours is good, it adds a common slow velocity along a fixed direction
   of the shape plane, seen through that fit. A boat that moves can correct a
   lateral error by a small tilt of its course; one at rest must turn for it. The
   formation then travels at about cruise_speed_mps; e_f is translation-invariant.
   Cruise and integral push are common pushes, so both need the boat's whole row
   in view (coverage_full; none at coverage_zero): a cut-off patch must not move
   off together, nor a swarm cruise away from a straggler.
8. Separation: a boat seen inside avoid_radius_m adds a push away from it
   ("separating" when that is all the boat does).
9. Search (search_speed_mps): a boat that has seen less than search_coverage of
   its row for search_after_s heads for where it last saw the missing ones
   (search.py: remembered in its compass frame and moved by its own dead-reckoned
   travel), adding search_speed_mps toward their centroid to whatever the law
   says ("search"); a boat that never saw its row heads for the boats it has lost
   from view. Without it, a few boats cut off early in a big swarm's
   gathering held still out of sight of the rest for good (grid-5x5 seeds 11 and
   16). A neighbour is given up once the boat is within search_arrive_m of where
   it was and still does not see it, or search_memory_s after its last sighting.
   The search is a bounded push made only while the boat sees too little of its
   row for the law to place it; it is outside the V argument, like the escape.

Loose start (optional, per shape; grid-5x5 uses it): from random starts a big
swarm is first tangled (boats on the wrong side of each other), so the
barycentric term, whose kernel contains every scale, draws it together at a
small scale into a crowd where collision avoidance jams it. Aiming the distance
term at loose_scale times the desired distances for loose_hold_s, then shrinking
linearly to 1 over loose_ramp_s (time counted from the controller's first step),
lets the boats untangle with room to pass; the final contraction is a pure
scaling, which the barycentric term does not resist. In the kinematic tests:
grid-5x5 converged 10/10 seeds with it (1.5, 60 s, 40 s), 3/10 without.

Neighbours missing from the input (out of view, occluded, dropped) are absent
terms, and the boat RE-BALANCES its row over the neighbours it does see: the
least-squares nearest gains w with sum_j w_j (z_j - z_i) = 0 (rebalanced_row).
Simply dropping terms breaks that sum, so the desired shape stops being an
equilibrium and every dropout kicks the swarm (kinematic tests: 30 % random
dropouts left e_f ~0.15-0.2 m); re-balanced, the shape and all its rotations,
scalings and translations stay equilibria whatever is missing (30 % dropouts:
e_f ~0.005 m). With every neighbour in view the row is unchanged. (Plain
rescaling could not restore the sum.) The re-balanced row is no longer part of a
Hermitian L, so the V argument covers the full-view case; a dropout is a bounded,
temporary perturbation (the paper shows robustness to switches in the sensing
topology). Boats seen within the last obstacle_hold_s still count for collision
avoidance (one missed detection must not open a hole in the cones; without it,
30 % dropouts gave occasional contacts). A boat that sees none of its neighbours
but sees other boats heads for the nearest at join_speed_mps ("join"), stopping
join_standoff_m from it, until its neighbours come into view; one that sees
nobody holds ("no_neighbours").
Non-finite or malformed measurements are ignored, never raised on.

Plane convention: see shapes.py; a body measurement (x, y) is c = x - i*y.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from onboard.angles import wrap_pi
from onboard.formation.gain_design import GainDesign
from onboard.formation.search import NeighbourMemory, body_to_compass, compass_to_body
from onboard.formation.shapes import Shape

Observations = Mapping[int, tuple[float, float]]

HALF_PI = math.pi / 2
# A deflected direction sits this far outside the cone's edge (rad). Not zero:
# the heading loop approaches its target asymptotically, and a target exactly on
# the edge would leave the bow a hair inside the cone, where the boat may not
# move (boat_command), for ever.
EDGE_MARGIN_RAD = math.radians(6.0)


@dataclass(frozen=True)
class ControlParams:
    gain_per_s: float = 0.5           # k in u = k A q (A normalised: eigenvalues in [-1, -margin])
    distance_gain_mps: float = 0.3    # g: slope of the distance term near d*, m/s per m
    distance_saturation_m: float = 0.5   # e0 in g*e0*atan((|q_ij| - d*_ij)/e0): caps it at g*e0*pi/2
    # A boat with more neighbours than this in its row has its distance term's slope
    # scaled by this / neighbours, its cap kept (0: off); see formation_velocity.
    distance_neighbours_ref: float = 8.0
    max_speed_mps: float = 1.5        # saturation of |u|
    deadband_mps: float = 0.005       # below this |u| the boat holds (no hunting at rest)
    avoid_radius_m: float = 1.4       # keep-out radius around another boat's centre (< spacing/2)
    detect_radius_m: float = 2.2      # boats nearer than this shape the collision cones
    gridlock_wait_s: float = 4.0      # blocked this long -> escape
    gridlock_stagger_s: float = 0.5   # extra wait per (boat id mod 10)
    escape_speed_mps: float = 0.4
    escape_duration_s: float = 3.0
    brake_decel_mps2: float = 0.25    # braking envelope: the deceleration we count on
    separation_gain_per_s: float = 1.0   # back away from a boat inside avoid_radius_m (0: off)
    # Loose start (off at 1.0): the distance term first aims at loose_scale times the
    # desired distances for loose_hold_s, then shrinks to 1 over loose_ramp_s.
    loose_scale: float = 1.0
    loose_hold_s: float = 60.0
    loose_ramp_s: float = 40.0
    rebalance_missing: bool = True    # re-balance the row when neighbours are missing
    join_speed_mps: float = 0.8       # no neighbour in view, others are: close on them
    # ... up to this far from the nearest (full speed join_ramp_m beyond it): a boat
    # among strangers waits near them instead of pressing on into their keep-out
    join_standoff_m: float = 3.0
    join_ramp_m: float = 2.0
    # Search (0: off): seen less than search_coverage of the row (within
    # coverage_window_s) for search_after_s -> head at search_speed_mps for where the
    # missing ones were last seen (module doc, 9).
    search_speed_mps: float = 0.6
    search_coverage: float = 0.5
    search_after_s: float = 10.0
    search_arrive_m: float = 5.0
    search_memory_s: float = 300.0
    obstacle_hold_s: float = 0.3      # a boat that drops out of view still counts for avoidance
    # Stern first (0: never): a velocity behind the beam and at most this fast is made
    # by backing along it instead of turning round; the switch has this hysteresis.
    reverse_speed_mps: float = 0.3
    reverse_hysteresis_rad: float = 0.7
    # Integral action in the compass frame (0: off): u += k_i * integral of u, |k_i I| <=
    # integral_limit_mps, integrated only in formation mode while |u| < integral_zone_mps.
    integral_gain_per_s: float = 0.1
    integral_limit_mps: float = 0.2
    integral_zone_mps: float = 0.3
    # Cruise (0: station keeping): the swarm moves at cruise_speed_mps along the shape
    # plane's direction cruise_direction_deg (counter-clockwise from its x axis), each boat
    # finding it from its own fit of the shape to its neighbours: full when that fit's rms
    # residual is below cruise_fit_full_m, none above cruise_fit_zero_m (the integral's
    # push fades the same way, and the integral grows only at a full fit).
    cruise_speed_mps: float = 0.2
    cruise_direction_deg: float = 90.0
    cruise_fit_full_m: float = 0.3
    cruise_fit_zero_m: float = 1.0
    # The cruise and the integral's push move a boat along with whoever it sees. A few
    # boats that see only each other would move off together, and a swarm that cruised
    # before every boat had joined would leave its stragglers behind: both are full
    # only while this boat sees at least coverage_full of its row, none at
    # coverage_zero or less (and the integral does not grow below full). A neighbour
    # counts as seen for coverage_window_s, so dropouts do not flicker it.
    coverage_full: float = 1.0
    coverage_zero: float = 0.75
    coverage_window_s: float = 2.0
    # The heading loop aims at cruise + this fraction of the formation's correction (the
    # surge takes all of it): lateral corrections by small tilts, not by turning round.
    heading_correction_weight: float = 0.25
    # The formation mission's surge model (onboard/mission/formation.py; both drags 0: off,
    # the speed goes to the feed-forward map as it is): per unit mass the hull's surge drag
    # is c1 u + c2 u|u| (a coast-down gives them); the speed follows the law's with time
    # constant speed_time_constant_s, braking with reverse thrust. The braking envelope
    # allows for that lag.
    surge_drag_linear_per_s: float = 0.0
    surge_drag_quadratic_per_m: float = 0.0
    speed_time_constant_s: float = 0.5
    thrust_lag_s: float = 0.0          # the thrusters' spin-up, first order (calibration)

    @property
    def surge_model(self) -> bool:
        """Whether the mission runs its surge model (onboard/control/speed.py SurgeModel)."""
        return self.surge_drag_linear_per_s > 0.0 or self.surge_drag_quadratic_per_m > 0.0

    def __post_init__(self):
        for name in ("gain_per_s", "max_speed_mps", "avoid_radius_m", "detect_radius_m",
                     "distance_saturation_m", "escape_speed_mps", "brake_decel_mps2",
                     "join_speed_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"formation control: {name} must be > 0, got {value!r}")
        for name in ("distance_gain_mps", "deadband_mps", "gridlock_wait_s",
                     "gridlock_stagger_s", "escape_duration_s", "loose_hold_s", "loose_ramp_s",
                     "obstacle_hold_s", "separation_gain_per_s", "reverse_speed_mps",
                     "reverse_hysteresis_rad", "integral_gain_per_s", "integral_limit_mps",
                     "integral_zone_mps", "cruise_speed_mps", "cruise_fit_full_m",
                     "cruise_fit_zero_m", "heading_correction_weight", "surge_drag_linear_per_s",
                     "distance_neighbours_ref", "coverage_window_s", "join_standoff_m",
                     "join_ramp_m", "search_speed_mps", "search_after_s", "search_arrive_m",
                     "search_memory_s",
                     "surge_drag_quadratic_per_m", "speed_time_constant_s", "thrust_lag_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"formation control: {name} must be >= 0, got {value!r}")
        if not math.isfinite(self.cruise_direction_deg):
            raise ValueError(f"formation control: cruise_direction_deg must be finite, got "
                             f"{self.cruise_direction_deg!r}")
        if not (math.isfinite(self.loose_scale) and self.loose_scale >= 1.0):
            raise ValueError(f"formation control: loose_scale must be >= 1, got {self.loose_scale!r}")
        if self.reverse_hysteresis_rad >= HALF_PI:
            raise ValueError("formation control: reverse_hysteresis_rad must be below pi/2, got "
                             f"{self.reverse_hysteresis_rad!r}")
        if self.heading_correction_weight > 1.0:
            raise ValueError("formation control: heading_correction_weight must be in [0, 1], got "
                             f"{self.heading_correction_weight!r}")
        if not 0.0 <= self.search_coverage <= 1.0:
            raise ValueError("formation control: search_coverage must be in [0, 1], got "
                             f"{self.search_coverage!r}")
        if not 0.0 <= self.coverage_zero < self.coverage_full <= 1.0:
            raise ValueError("formation control: need 0 <= coverage_zero < coverage_full <= 1, got "
                             f"{self.coverage_zero} and {self.coverage_full}")
        if self.cruise_fit_zero_m <= self.cruise_fit_full_m:
            raise ValueError("formation control: cruise_fit_zero_m must exceed cruise_fit_full_m "
                             f"({self.cruise_fit_zero_m} <= {self.cruise_fit_full_m})")
        if self.detect_radius_m <= self.avoid_radius_m:
            raise ValueError("formation control: detect_radius_m must exceed avoid_radius_m "
                             f"({self.detect_radius_m} <= {self.avoid_radius_m})")


@dataclass(frozen=True)
class AgentGains:
    """One boat's row of the design: what it needs on board."""
    boat_id: int
    gains: Mapping[int, complex]              # neighbour id -> A_ij (shape plane)
    desired_distance_m: Mapping[int, float]   # neighbour id -> d*_ij
    desired_offset: Mapping[int, complex] = field(default_factory=dict)  # z_j - z_i (shape plane, m)


def params_for_shape(shape: Shape, **overrides) -> ControlParams:
    """ControlParams for a shape: the defaults, the shape's loose start, then overrides;
    rejects an avoid radius too large for the shape's spacing."""
    values: dict = {}
    if shape.loose_start:
        values.update(loose_scale=shape.loose_start["scale"], loose_hold_s=shape.loose_start["hold_s"],
                      loose_ramp_s=shape.loose_start["ramp_s"])
    values.update(overrides)
    params = ControlParams(**values)
    pairs = shape.sensed_pairs()
    nearest = min(abs(shape.coords[i] - shape.coords[j]) for i, j in pairs) * shape.spacing_m
    if params.avoid_radius_m >= nearest / 2:
        raise ValueError(f"formation control: avoid_radius_m {params.avoid_radius_m:g} m must be "
                         f"below half the nearest desired distance of shape {shape.name!r} "
                         f"({nearest:g} m), or boats cannot pass between boats in their places")
    return params


def agent_gains(design: GainDesign, boat_id: int) -> AgentGains:
    row = design.row(boat_id)
    shape = design.shape
    z_i = shape.positions_m[shape.index_of(boat_id)]
    return AgentGains(boat_id=int(boat_id), gains=row,
                      desired_distance_m={j: shape.desired_distance_m(boat_id, j) for j in row},
                      desired_offset={j: complex(shape.positions_m[shape.index_of(j)] - z_i)
                                      for j in row})


@dataclass(frozen=True)
class FormationCommand:
    heading_rel_rad: float     # turn this much from the current heading (starboard +)
    speed_mps: float           # along the bow; < 0: stern first
    mode: str = "formation"    # formation | join | search | deflected | blocked | escape | separating | hold | no_neighbours
    velocity_body: tuple[float, float] = (0.0, 0.0)   # desired (x_fwd, y_stbd) m/s after avoidance


@dataclass(frozen=True)
class Avoidance:
    velocity_body: tuple[float, float]
    mode: str                  # clear | deflected | blocked | escape


# ---------------------------------------------------------------- helpers

def body_to_plane(x_fwd_m: float, y_stbd_m: float) -> complex:
    """Body (x forward, y starboard) -> shape-plane complex (counter-clockwise)."""
    return complex(x_fwd_m, -y_stbd_m)


def plane_to_body(c: complex) -> tuple[float, float]:
    return (c.real, -c.imag)


def linear_fade(value: float, zero_at: float, full_at: float) -> float:
    """0 at or beyond zero_at, 1 at or beyond full_at (either side of it), linear
    between: how much of the cruise applies by fit residual or by coverage."""
    if (value - zero_at) * (full_at - zero_at) <= 0.0:
        return 0.0
    if (value - full_at) * (full_at - zero_at) >= 0.0:
        return 1.0
    return (value - zero_at) / (full_at - zero_at)


def _saturate(velocity: tuple[float, float], max_speed_mps: float) -> tuple[float, float]:
    speed = math.hypot(*velocity)
    if speed <= max_speed_mps:
        return velocity
    return (velocity[0] * max_speed_mps / speed, velocity[1] * max_speed_mps / speed)


def _finite_pair(value) -> tuple[float, float] | None:
    try:
        x, y = float(value[0]), float(value[1])
    except (TypeError, ValueError, IndexError, KeyError):
        return None
    if not (math.isfinite(x) and math.isfinite(y)):
        return None
    return x, y


# ---------------------------------------------------------------- the law

def formation_velocity(gains: AgentGains, observations: Observations, params: ControlParams,
                       scale: float = 1.0) -> tuple[tuple[float, float], int]:
    """Desired velocity (x_fwd, y_stbd) m/s from the barycentric and distance terms,
    saturated; and how many of the boat's neighbours were used. scale multiplies the
    desired distances (the loose start)."""
    seen = {}
    for j in gains.gains:
        m = _finite_pair(observations.get(j)) if j in observations else None
        if m is not None:
            seen[j] = body_to_plane(*m)      # q_j - q_i, with q_i = 0 in i's own frame
    row = dict(gains.gains)
    if params.rebalance_missing and len(seen) < len(row) and gains.desired_offset:
        row = rebalanced_row(row, gains.desired_offset, seen)
    # The distance term's stiffness on a boat is its slope times about half its number
    # of neighbours: 16 in a big grid's interior against 3-8 elsewhere. Against the
    # bay's surge and turn lags that gain made interior boats hunt (speed commands
    # swinging +-1 m/s about a 0.1 m/s mean in grid-5x5), so above
    # distance_neighbours_ref neighbours the slope falls as ref / n. The cap
    # g e0 pi/2, which gathers a scattered swarm, is kept: e0 grows as the slope falls.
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
    speed = abs(u)
    if speed > params.max_speed_mps:
        u *= params.max_speed_mps / speed
    return plane_to_body(u), used


def shape_orientation(gains: AgentGains, observations: Observations) -> tuple[complex, float, int] | None:
    """How the desired shape sits in this boat's body frame, from the neighbours it
    sees: (e^{i phi}, rms fit residual m, neighbours used), phi the rotation from the
    shape plane to the body plane that best maps the desired offsets z_j - z_i onto the
    measured q_j (least squares about the boat itself), or None with fewer than 2."""
    num = 0j
    pairs = []
    for j, b in gains.desired_offset.items():
        m = _finite_pair(observations.get(j)) if j in observations else None
        if m is None or b == 0:
            continue
        q = body_to_plane(*m)
        pairs.append((q, b))
        num += b.conjugate() * q
    if len(pairs) < 2 or abs(num) == 0.0:
        return None
    rot = num / abs(num)
    residual = math.sqrt(sum(abs(q - rot * b) ** 2 for q, b in pairs) / len(pairs))
    return rot, residual, len(pairs)


def _oriented_fit(gains: AgentGains, observations: Observations,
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
    return _cruise_through_fit(*_oriented_fit(gains, observations, params), params)


def _cruise_through_fit(rot: complex, fade: float, params: ControlParams) -> tuple[float, float]:
    """cruise_velocity from a fit already made (_oriented_fit)."""
    if params.cruise_speed_mps <= 0.0 or fade == 0.0:
        return (0.0, 0.0)
    direction = rot * complex(math.cos(math.radians(params.cruise_direction_deg)),
                              math.sin(math.radians(params.cruise_direction_deg)))
    return plane_to_body(params.cruise_speed_mps * fade * direction)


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


def collision_cones(observations: Observations, params: ControlParams,
                    own_id: int | None = None) -> list[tuple[float, float]]:
    """(centre bearing, half-angle) in rad, body frame (bearing atan2(y_stbd, x_fwd)),
    for every seen boat within detect_radius_m, neighbour or not."""
    cones = []
    for j, value in observations.items():
        if j == own_id:
            continue
        m = _finite_pair(value)
        if m is None:
            continue
        dist = math.hypot(*m)
        if dist >= params.detect_radius_m:
            continue
        half = HALF_PI if dist <= params.avoid_radius_m else math.asin(params.avoid_radius_m / dist)
        cones.append((math.atan2(m[1], m[0]), half))
    return cones


def _inside(angle: float, cones: list[tuple[float, float]]) -> bool:
    return any(abs(wrap_pi(angle - c)) < half for c, half in cones)


def _nearest_free(theta: float, cones: list[tuple[float, float]], limit_rad: float):
    """Free direction nearest to theta with |offset| < limit_rad (ties to starboard,
    i.e. positive offset), or None. The nearest free direction lies on a cone edge."""
    best = None
    for c, half in cones:
        for edge in (c + half + EDGE_MARGIN_RAD, c - half - EDGE_MARGIN_RAD):
            if _inside(edge, cones):
                continue
            offset = wrap_pi(edge - theta)
            if abs(offset) >= limit_rad:
                continue
            key = (round(abs(offset), 9), 0 if offset >= 0 else 1)
            if best is None or key < best[0]:
                best = (key, theta + offset)
    return None if best is None else best[1]


def avoid_collisions(velocity_body: tuple[float, float], observations: Observations,
                     params: ControlParams, escape: bool = False,
                     own_id: int | None = None) -> Avoidance:
    """Turn the desired velocity out of the collision cones (see module doc)."""
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return Avoidance((0.0, 0.0), "clear")
    cones = collision_cones(observations, params, own_id)
    theta = math.atan2(vy, vx)
    if not _inside(theta, cones):
        return Avoidance((vx, vy), "clear")
    turned = _nearest_free(theta, cones, HALF_PI)
    if turned is not None:
        return Avoidance((speed * math.cos(turned), speed * math.sin(turned)), "deflected")
    if escape:
        turned = _nearest_free(theta, cones, math.pi + 1e-9)
        if turned is not None:
            s = min(speed, params.escape_speed_mps)
            return Avoidance((s * math.cos(turned), s * math.sin(turned)), "escape")
    return Avoidance((0.0, 0.0), "blocked")


def separation_velocity(observations: Observations, params: ControlParams,
                        own_id: int | None = None) -> tuple[float, float]:
    """Away from every boat seen inside the keep-out radius, by separation_gain_per_s
    times how far inside it is, capped at escape_speed_mps (body frame)."""
    if params.separation_gain_per_s <= 0.0:
        return (0.0, 0.0)
    sx = sy = 0.0
    for j, value in observations.items():
        m = _finite_pair(value)
        if j == own_id or m is None:
            continue
        dist = math.hypot(*m)
        if 0.0 < dist < params.avoid_radius_m:
            push = params.separation_gain_per_s * (params.avoid_radius_m - dist)
            sx -= push * m[0] / dist
            sy -= push * m[1] / dist
    return _saturate((sx, sy), params.escape_speed_mps)


def join_velocity(observations: Observations, params: ControlParams,
                  own_id: int | None = None) -> tuple[float, float] | None:
    """None of its neighbours in view but other boats are: head for the nearest one,
    at join_speed_mps, until the neighbours come into view (None: nobody seen). The
    speed falls to 0 at join_standoff_m from it: a boat that had pressed on into a
    stranger it cannot place jostled it in its keep-out for hundreds of seconds (and
    once touched it, grid-5x5 seed 11), where waiting beside it costs nothing."""
    nearest = None
    for j, value in observations.items():
        m = _finite_pair(value)
        if j == own_id or m is None:
            continue
        dist = math.hypot(*m)
        if dist > 0 and (nearest is None or dist < nearest[0]):
            nearest = (dist, m)
    if nearest is None:
        return None
    dist, (x, y) = nearest
    if params.join_ramp_m > 0:
        speed = params.join_speed_mps * min(1.0, max(0.0, (dist - params.join_standoff_m) / params.join_ramp_m))
    else:
        speed = params.join_speed_mps if dist > params.join_standoff_m else 0.0
    return (speed * x / dist, speed * y / dist)


def braking_speed_limit(direction_rad: float, observations: Observations,
                        params: ControlParams, own_id: int | None = None) -> float:
    """Largest speed along direction_rad (body frame) inside the braking envelope."""
    limit = math.inf
    # With the mission's surge model, the speed follows a falling limit with its time
    # constant: it overshoots the envelope by about decel * lag, so that much is held back.
    lag = params.speed_time_constant_s if params.surge_model else 0.0
    for j, value in observations.items():
        if j == own_id:
            continue
        m = _finite_pair(value)
        if m is None:
            continue
        closing = math.cos(math.atan2(m[1], m[0]) - direction_rad)
        if closing <= 1e-9:
            continue
        gap = max(0.0, math.hypot(*m) - params.avoid_radius_m)
        v = math.sqrt(params.brake_decel_mps2 * gap) - params.brake_decel_mps2 * lag
        limit = min(limit, max(0.0, v) / closing)
    return limit


def limit_for_braking(velocity_body: tuple[float, float], observations: Observations,
                      params: ControlParams, own_id: int | None = None) -> tuple[float, float]:
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return (0.0, 0.0)
    limit = braking_speed_limit(math.atan2(vy, vx), observations, params, own_id)
    if speed <= limit:
        return (vx, vy)
    return (vx * limit / speed, vy * limit / speed)


def boat_command(velocity_body: tuple[float, float], observations: Observations,
                 params: ControlParams, mode: str, own_id: int | None = None,
                 reversing: bool = False,
                 axis_body: tuple[float, float] | None = None,
                 separation_body: tuple[float, float] = (0.0, 0.0)) -> FormationCommand:
    """Desired velocity -> heading change and signed speed for a boat that moves along
    its axis: ahead along the bow, or, when `reversing`, stern first (speed < 0, the
    heading change then points the STERN at the velocity). axis_body: aim the axis at
    this direction instead of the velocity's (the speed is the velocity's component
    along the bow either way). separation_body: the separation push in the velocity;
    an end that leads away from the boats inside the keep-out may move even while it
    points into a cone, within the braking envelope."""
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return FormationCommand(0.0, 0.0, mode, (0.0, 0.0))
    theta = math.atan2(vy, vx)
    aim = theta if axis_body is None or axis_body == (0.0, 0.0) else math.atan2(axis_body[1], axis_body[0])
    heading_rel = wrap_pi(aim - math.pi) if reversing else aim
    # The component of the velocity along the boat's axis. Ahead only, unless the boat
    # may back (then signed, whichever end the heading loop brings to the velocity).
    along = speed * math.cos(theta)
    if params.reverse_speed_mps <= 0.0:
        along = max(along, 0.0)
    cones = collision_cones(observations, params, own_id)
    # Wedged in a crowd with a boat inside the keep-out, both ends may point into cones;
    # zeroed, the speed left the boat to the wind, which pushed two such boats into a
    # graze (grid-5x5 seeds 3 and 16). An end that leads away from the intruders moves,
    # slowed by the braking envelope toward whatever is ahead of it.
    sep_along = separation_body[0]
    if along > 0.0:
        if _inside(0.0, cones) and sep_along <= 0.0:
            along = 0.0                      # the bow points at someone: turn first
        along = min(along, braking_speed_limit(0.0, observations, params, own_id),
                    params.max_speed_mps)
    elif along < 0.0:
        if _inside(math.pi, cones) and sep_along >= 0.0:
            along = 0.0                      # the stern points at someone: turn first
        along = max(along, -braking_speed_limit(math.pi, observations, params, own_id),
                    -params.reverse_speed_mps)
    return FormationCommand(heading_rel, along, mode, (vx, vy))


def wants_reverse(velocity_body: tuple[float, float], params: ControlParams,
                  reversing: bool) -> bool:
    """Stern-first or not, with hysteresis: back when the velocity is slow enough and
    more than (90 deg + hysteresis) off the bow; keep backing until it comes within
    (90 deg - hysteresis) of the bow or gets too fast (then the boat turns round)."""
    if params.reverse_speed_mps <= 0.0:
        return False
    vx, vy = velocity_body
    speed = math.hypot(vx, vy)
    if speed == 0.0:
        return reversing
    off_bow = abs(math.atan2(vy, vx))
    if reversing:
        return speed <= 1.5 * params.reverse_speed_mps and off_bow > HALF_PI - params.reverse_hysteresis_rad
    return speed <= params.reverse_speed_mps and off_bow > HALF_PI + params.reverse_hysteresis_rad


@dataclass
class FormationController:
    """One boat's controller: the pure law plus its little state (the gridlock timer,
    the loose-start clock, the boats seen in the last obstacle_hold_s, whether it is
    backing, the integral in its compass frame, and the search memory)."""
    gains: AgentGains
    params: ControlParams = field(default_factory=ControlParams)
    _blocked_since_s: float | None = None
    _escape_until_s: float | None = None
    _started_s: float | None = None
    _last_seen: dict = field(default_factory=dict)      # id -> (time_s, (x, y)) for avoidance
    _reversing: bool = False
    _integral: complex = 0j            # compass frame (north' + i east'), m; k_i times it is m/s
    _integral_time_s: float | None = None
    _row_seen_s: dict = field(default_factory=dict)     # row neighbour id -> last time seen
    _memory: NeighbourMemory = field(default_factory=NeighbourMemory)   # compass frame
    _lost_since_s: float | None = None     # since when the row's coverage is below search_coverage

    def scale(self, now_s: float) -> float:
        """Distance scale of the loose start at now_s (1 when it is off or over)."""
        p = self.params
        if p.loose_scale == 1.0:
            return 1.0
        if self._started_s is None:          # not started yet: the start is loose
            return p.loose_scale
        elapsed = now_s - self._started_s - p.loose_hold_s
        if elapsed <= 0:
            return p.loose_scale
        if p.loose_ramp_s == 0 or elapsed >= p.loose_ramp_s:
            return 1.0
        return p.loose_scale - (p.loose_scale - 1.0) * elapsed / p.loose_ramp_s

    def _valid(self, observations: Observations) -> dict[int, tuple[float, float]]:
        """The well-formed, finite measurements of other boats, as float pairs: everything
        after this in a step may take its input as clean."""
        valid = {}
        for j, value in observations.items():
            m = _finite_pair(value)
            if m is not None and j != self.gains.boat_id:
                valid[j] = m
        return valid

    def _note_row_seen(self, observations: Observations, now_s: float) -> None:
        for j in self.gains.gains:
            if j in observations:
                self._row_seen_s[j] = now_s

    def coverage(self, now_s: float) -> float:
        """The share of this boat's row it has seen within coverage_window_s."""
        window = self.params.coverage_window_s
        recent = sum(1 for t in self._row_seen_s.values() if now_s - t <= window)
        return recent / max(1, len(self.gains.gains))

    def coverage_factor(self, now_s: float) -> float:
        """How much of the cruise and the integral's push applies: 1 while this boat has
        seen at least coverage_full of its row within coverage_window_s, 0 at
        coverage_zero or less, linear between."""
        p = self.params
        return linear_fade(self.coverage(now_s), zero_at=p.coverage_zero, full_at=p.coverage_full)

    def _search_velocity(self, observations: Observations, now_s: float, heading_rad: float | None,
                         speed_mps: float | None) -> tuple[float, float] | None:
        """The search push (body frame, m/s), or None while the boat sees enough of its
        row, has not been short of it for search_after_s, or remembers none of the
        missing ones (module doc, 9). Keeps the memory up to date either way."""
        p = self.params
        if p.search_speed_mps <= 0.0 or heading_rad is None or not math.isfinite(heading_rad):
            return None
        self._memory.travel(0.0 if speed_mps is None else speed_mps, heading_rad, now_s)
        self._memory.observe(observations, heading_rad, now_s)
        if self.coverage(now_s) >= p.search_coverage:
            self._lost_since_s = None
            return None
        if self._lost_since_s is None:
            self._lost_since_s = now_s
        if now_s - self._lost_since_s < p.search_after_s:
            return None
        missing = self._memory.missing(now_s, p.coverage_window_s, p.search_memory_s)
        # Where a missing boat was is reached, and it is not there: give it up.
        arrived = [j for j, c in missing.items() if abs(c) < p.search_arrive_m]
        self._memory.forget(arrived)
        missing = {j: c for j, c in missing.items() if j not in arrived}
        # The row's own boats first; failing them, any boat lost from view (a boat that
        # never saw its row still saw where the crowd was).
        targets = {j: c for j, c in missing.items() if j in self.gains.gains} or missing
        if not targets:
            return None
        centre = sum(targets.values()) / len(targets)
        if abs(centre) < p.search_arrive_m:      # amid where they were: nowhere to go
            self._memory.forget(targets)
            return None
        return compass_to_body(p.search_speed_mps * centre / abs(centre), heading_rad)

    def escape_wait_s(self) -> float:
        return self.params.gridlock_wait_s + self.params.gridlock_stagger_s * (self.gains.boat_id % 10)

    @property
    def integral_push_compass(self) -> complex:
        """k_i times the integral: the steady push, m/s, compass frame (north' + i east')."""
        return self.params.integral_gain_per_s * self._integral

    @property
    def reversing(self) -> bool:
        return self._reversing

    def _with_recent(self, observations: Observations, now_s: float) -> dict:
        """Observations plus boats seen within obstacle_hold_s but not now (their last
        body-frame position, a little stale): one missed detection must not open a
        hole in the collision cones. Only avoidance uses them, never the formation."""
        for j, m in observations.items():
            self._last_seen[j] = (now_s, m)
        self._last_seen = {j: v for j, v in self._last_seen.items()
                           if now_s - v[0] <= self.params.obstacle_hold_s}
        return {j: m for j, (_, m) in self._last_seen.items()}

    def _push(self, heading_rad: float | None) -> tuple[float, float]:
        """The integral's steady push in the body frame now (zero without a heading)."""
        if self.params.integral_gain_per_s <= 0.0 or heading_rad is None or not math.isfinite(heading_rad):
            return (0.0, 0.0)
        return compass_to_body(self.integral_push_compass, heading_rad)

    def _accumulate(self, velocity: tuple[float, float], heading_rad: float | None, now_s: float,
                    active: bool) -> None:
        """Integral action: the law's velocity integrated in the compass frame. A steady
        relative drift (wind on hulls at different headings) needs a steady push, which
        a proportional law gets only from a steady formation error; the integral
        supplies it instead. Why the compass frame: the push belongs to the wind and the
        water, not to the bow, and a compass offset is a constant rotation of that frame,
        which the law does not mind (the velocity goes in and the push comes out through
        the same rotation). Only in plain formation mode (not joining, deflected, blocked
        or escaping) and only near the formation (|u| < integral_zone_mps)."""
        p = self.params
        if p.integral_gain_per_s <= 0.0 or heading_rad is None or not math.isfinite(heading_rad):
            return
        dt = 0.0 if self._integral_time_s is None else min(max(now_s - self._integral_time_s, 0.0), 0.5)
        self._integral_time_s = now_s
        if not active or math.hypot(*velocity) >= p.integral_zone_mps:
            return
        self._integral += body_to_compass(velocity, heading_rad) * dt
        cap = p.integral_limit_mps / p.integral_gain_per_s
        if abs(self._integral) > cap:
            self._integral *= cap / abs(self._integral)

    def step(self, observations: Observations, now_s: float,
             heading_rad: float | None = None, speed_mps: float | None = None) -> FormationCommand:
        """One control step. heading_rad: the boat's compass heading (any constant offset
        from north will do), used only by the integral action and the search; None:
        neither. speed_mps: the boat's speed through the water along the bow (< 0:
        astern), for the search memory's dead reckoning; None counts as 0."""
        p = self.params
        own = self.gains.boat_id
        observations = self._valid(observations)
        if self._started_s is None:
            self._started_s = now_s
        law, used = formation_velocity(self.gains, observations, p, self.scale(now_s))
        self._note_row_seen(observations, now_s)
        common = self.coverage_factor(now_s)      # share of the cruise and push that applies
        search = self._search_velocity(observations, now_s, heading_rad, speed_mps)
        observations = self._with_recent(observations, now_s)
        cruise = (0.0, 0.0)
        fit = 0.0                                 # how good this boat's fit of the shape is
        if used == 0:
            self._accumulate(law, heading_rad, now_s, active=False)
            velocity, mode = search, "search"
            if velocity is None:
                velocity, mode = join_velocity(observations, p, own), "join"
            if velocity is None:
                self._blocked_since_s = self._escape_until_s = None
                return FormationCommand(0.0, 0.0, "no_neighbours")
        else:
            mode = "formation"
            # The push, like the cruise, needs a good fit of the shape: in a tangle (x-5
            # seed 29: two corners in each other's places) the integral wound up to its
            # limit and pushed the swarm against itself for good.
            rot, fit = _oriented_fit(self.gains, observations, p) if common > 0.0 else (1 + 0j, 0.0)
            push = self._push(heading_rad)
            push = (fit * push[0], fit * push[1])
            cruise = _cruise_through_fit(rot, fit, p)
            velocity = (law[0] + common * (push[0] + cruise[0]), law[1] + common * (push[1] + cruise[1]))
            cruise = (common * cruise[0], common * cruise[1])
            if search is not None:
                mode = "search"
                velocity = _saturate((velocity[0] + search[0], velocity[1] + search[1]), p.max_speed_mps)
        separation = separation_velocity(observations, p, own)
        if math.hypot(*velocity) < p.deadband_mps:
            self._blocked_since_s = self._escape_until_s = None
            self._accumulate(law, heading_rad, now_s,
                             active=mode == "formation" and common >= 1.0 and fit >= 1.0)
            if separation != (0.0, 0.0):
                return self._command(separation, observations, "separating", cruise, separation)
            return FormationCommand(0.0, 0.0, "hold", velocity)
        avoidance = avoid_collisions(velocity, observations, p, escape=False, own_id=own)
        if avoidance.mode != "blocked":
            self._blocked_since_s = self._escape_until_s = None
            mode = mode if avoidance.mode == "clear" else avoidance.mode
            self._accumulate(law, heading_rad, now_s,
                             active=mode == "formation" and common >= 1.0 and fit >= 1.0)
            return self._finish(avoidance.velocity_body, separation, observations, mode, cruise)
        self._accumulate(law, heading_rad, now_s, active=False)
        if self._blocked_since_s is None:
            self._blocked_since_s = now_s
        if self._escape_until_s is None and now_s - self._blocked_since_s >= self.escape_wait_s():
            self._escape_until_s = now_s + p.escape_duration_s
        if self._escape_until_s is not None:
            if now_s < self._escape_until_s:
                avoidance = avoid_collisions(velocity, observations, p, escape=True, own_id=own)
            else:                            # escape spent: wait again before the next one
                self._blocked_since_s, self._escape_until_s = now_s, None
        mode = avoidance.mode
        if mode == "blocked" and separation != (0.0, 0.0):
            mode = "separating"
        return self._finish(avoidance.velocity_body, separation, observations, mode, cruise)

    def _finish(self, velocity, separation, observations, mode, cruise) -> FormationCommand:
        """The braking envelope, then the separation push (it points away from the boats
        it backs off from, so the envelope has nothing to add), then the boat command."""
        velocity = limit_for_braking(velocity, observations, self.params, self.gains.boat_id)
        if separation != (0.0, 0.0):
            velocity = (velocity[0] + separation[0], velocity[1] + separation[1])
        return self._command(velocity, observations, mode, cruise, separation)

    def _command(self, velocity: tuple[float, float], observations: Observations, mode: str,
                 cruise: tuple[float, float],
                 separation: tuple[float, float] = (0.0, 0.0)) -> FormationCommand:
        """Where the axis points and which end leads. In plain formation mode the axis aims
        at cruise + heading_correction_weight * (the rest): cruising, a boat corrects its
        lateral place by tilting a little off the common course, not by turning to every
        correction, and its surge still takes the whole correction along the bow."""
        p = self.params
        axis = None
        if mode == "formation" and cruise != (0.0, 0.0) and p.heading_correction_weight < 1.0:
            c = p.heading_correction_weight
            axis = (cruise[0] + c * (velocity[0] - cruise[0]), cruise[1] + c * (velocity[1] - cruise[1]))
        cruising = math.hypot(*cruise) >= 0.5 * p.cruise_speed_mps > 0.0
        # cruise bow first: backing is for corrections, not for the voyage
        self._reversing = (not cruising) and wants_reverse(velocity if axis is None else axis, p,
                                                           self._reversing)
        return boat_command(velocity, observations, p, mode, self.gains.boat_id, self._reversing, axis,
                            separation)
