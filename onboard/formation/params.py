"""The formation controller's parameters and one boat's row of the gain design.

`ControlParams` holds every setting of the per-boat controller with its default and
its bounds (checked on construction); `params_for_shape` adds a shape's loose start
and checks the keep-out radius against the shape's spacing. `AgentGains` is what a
boat carries of the gain design: its row of A, the desired distances and offsets
(shape plane, docs/formation.md "Conventions"). What each parameter does and how to
turn it off: docs/formation.md, "Parameters".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from onboard.formation.gain_design import GainDesign
from onboard.formation.shapes import Shape


@dataclass(frozen=True)
class ControlParams:
    gain_per_s: float = 0.5           # k in u = k A q (A normalised: eigenvalues in [-1, -margin])
    distance_gain_mps: float = 0.3    # g: slope of the distance term near d*, m/s per m
    distance_saturation_m: float = 0.5   # e0 in g*e0*atan((|q_ij| - d*_ij)/e0): caps it at g*e0*pi/2
    # A boat with more neighbours than this in its row has its distance term's slope
    # scaled by this / neighbours, its cap kept (0: off); see law.formation_velocity.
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
    # A boat within detect_radius_m whose range falls faster than the braking envelope
    # allows, by more than closing_margin_mps (rate over closing_window_s), pushes this
    # one away at closing_gain times the excess (0: off; onboard/formation/closing.py).
    closing_gain: float = 3.0
    closing_margin_mps: float = 0.05
    closing_window_s: float = 1.0
    # Loose start (off at 1.0): the distance term first aims at loose_scale times the
    # desired distances for loose_hold_s, then shrinks to 1 over loose_ramp_s.
    loose_scale: float = 1.0
    loose_hold_s: float = 60.0
    loose_ramp_s: float = 40.0
    rebalance_missing: bool = True    # re-balance the row when neighbours are missing
    apart_non_neighbours: bool = True  # a seen non-neighbour beyond the longest edge, nearer than its place in the shape, is pushed off
    join_speed_mps: float = 0.8       # no neighbour in view, others are: close on them
    # ... up to this far from the nearest (full speed join_ramp_m beyond it): a boat
    # among strangers waits near them instead of pressing on into their keep-out
    join_standoff_m: float = 3.0
    join_ramp_m: float = 2.0
    # Search (0: off): seen less than search_coverage of the row (within
    # coverage_window_s) for search_after_s -> head at search_speed_mps for where the
    # missing ones were last seen (docs/formation.md, "Search").
    search_speed_mps: float = 0.6
    search_coverage: float = 0.5
    search_after_s: float = 10.0
    search_arrive_m: float = 5.0
    search_memory_s: float = 300.0
    # A boat that has seen nobody for explore_after_s (0: off) and remembers nobody
    # sweeps an expanding square at search_speed_mps, legs growing by explore_leg_m
    # every second leg (docs/formation.md, "Search").
    explore_after_s: float = 30.0
    explore_leg_m: float = 20.0
    obstacle_hold_s: float = 0.3      # a boat that drops out of view still counts for avoidance
    # A boat lost from view within detect_radius_m (a neighbour too close, or across
    # two cameras' edges) still counts for avoidance this long, where the boat's own
    # dead-reckoned travel says it is (docs/formation.md, "Near memory"); 0: off.
    near_hold_s: float = 3.0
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
    # Obstacles (sandbars, point hazards; onboard/formation/hazards.py): the hull's
    # centre keeps hazard_clearance_m from an obstacle's edge, braking towards it from
    # hazard_influence_m; a boat whose way an obstacle blocks (the approach limit would
    # leave it less than hazard_slide_fraction of its speed) goes round it, keeping to
    # the side it chose for hazard_commit_s; inside the clearance it is pushed out at
    # hazard_gain_per_s per metre.
    hazard_clearance_m: float = 3.0
    hazard_influence_m: float = 8.0
    hazard_slide_fraction: float = 0.5
    hazard_commit_s: float = 10.0
    hazard_gain_per_s: float = 1.0

    @property
    def surge_model(self) -> bool:
        """Whether the mission runs its surge model (onboard/control/speed.py SurgeModel)."""
        return self.surge_drag_linear_per_s > 0.0 or self.surge_drag_quadratic_per_m > 0.0

    def __post_init__(self):
        for name in ("gain_per_s", "max_speed_mps", "avoid_radius_m", "detect_radius_m",
                     "distance_saturation_m", "escape_speed_mps", "brake_decel_mps2",
                     "join_speed_mps", "hazard_clearance_m", "explore_leg_m",
                     "closing_window_s"):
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
                     "search_memory_s", "explore_after_s", "near_hold_s", "hazard_commit_s",
                     "hazard_gain_per_s",
                     "surge_drag_quadratic_per_m", "speed_time_constant_s", "thrust_lag_s",
                     "closing_gain", "closing_margin_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0):
                raise ValueError(f"formation control: {name} must be >= 0, got {value!r}")
        if not math.isfinite(self.cruise_direction_deg):
            raise ValueError(f"formation control: cruise_direction_deg must be finite, got "
                             f"{self.cruise_direction_deg!r}")
        if not (math.isfinite(self.loose_scale) and self.loose_scale >= 1.0):
            raise ValueError(f"formation control: loose_scale must be >= 1, got {self.loose_scale!r}")
        if self.reverse_hysteresis_rad >= math.pi / 2:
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
        if not (math.isfinite(self.hazard_influence_m) and self.hazard_influence_m > self.hazard_clearance_m):
            raise ValueError("formation control: hazard_influence_m must exceed hazard_clearance_m "
                             f"({self.hazard_influence_m} <= {self.hazard_clearance_m})")
        if not 0.0 <= self.hazard_slide_fraction <= 1.0:
            raise ValueError("formation control: hazard_slide_fraction must be in [0, 1], got "
                             f"{self.hazard_slide_fraction!r}")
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
    apart_m: Mapping[int, float] = field(default_factory=dict)  # pushed-off non-neighbour id -> |z_j - z_i| (m)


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
    """boat_id's row of the design, with its desired distances and offsets."""
    row = design.row(boat_id)
    shape = design.shape
    z_i = shape.positions_m[shape.index_of(boat_id)]
    return AgentGains(boat_id=int(boat_id), gains=row,
                      desired_distance_m={j: shape.desired_distance_m(boat_id, j) for j in row},
                      desired_offset={j: complex(shape.positions_m[shape.index_of(j)] - z_i)
                                      for j in row},
                      apart_m=push_off_within_m(shape, boat_id, row))


def push_off_within_m(shape: Shape, boat_id: int, row: Mapping[int, complex]) -> dict[int, float]:
    """The boats boat_id is pushed off while nearer than their distance in the shape:
    for a shape with `push_off_folds`, those outside its row farther apart in the
    shape than the design's longest edge (none for other shapes).
    No edge spans such a pair, and only the whole distance opens a fold (a push that
    stopped short left it half open). A pair nearer than the longest edge was left
    out because a boat sits between them in the shape, and a push along their bearing
    does not bring that boat between them (docs/formation.md, "The non-neighbour
    push, swept")."""
    if not shape.push_off_folds:
        return {}
    coords = shape.coords
    longest = max(abs(coords[a] - coords[b]) for a, b in shape.sensed_pairs()) * shape.spacing_m
    within = {}
    for j in shape.ids:
        if j != boat_id and j not in row:
            apart_m = shape.desired_distance_m(boat_id, j)
            if apart_m > longest:
                within[j] = apart_m
    return within
