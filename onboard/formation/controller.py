"""One boat's formation controller: each step, which velocity it makes, and its state.

`FormationController.step` takes the boats seen this step, in the boat's own body
frame (x forward, y starboard; per boat id an (x, y) pair or a neighbour record,
observations.py), the compass heading and the speed through the water, and returns
a `FormationCommand`. It cleans the observations and gathers the surroundings
(collision cones included) once, then arbitrates between the modes: formation
(law + integral push + cruise, and the search push when lost), search, join,
no_neighbours, hold, separating, keeping_off, deflected, blocked and escape. The
pieces are law.py, avoidance.py, closing.py, hull_command.py and search.py; the
order of one step and what each mode means: docs/formation.md, "Control law".
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Mapping

from onboard.formation.avoidance import (Gridlock, ObstacleMemory, Surroundings, avoid_collisions,
                                         escape_wait_s, limit_for_braking, separation_velocity,
                                         surge_lag_s, surroundings)
from onboard.formation.closing import RangeWatch, closing_push, keep_off_command
from onboard.formation.hazards import (HazardPoint, HazardSkirt, clean_hazards, hazard_push,
                                       with_hazard_cones)
from onboard.formation.hull_command import FormationCommand, steer
from onboard.formation.law import (CompassIntegral, cruise_through_fit, formation_velocity, linear_fade,
                                   loose_scale, oriented_fit, saturate)
from onboard.formation.observations import clean_observations
from onboard.formation.params import AgentGains, ControlParams
from onboard.formation.search import Search, near_ghosts


def join_velocity(around: Surroundings, params: ControlParams) -> tuple[float, float] | None:
    """None of its neighbours in view but other boats are: head for the nearest one,
    at join_speed_mps, until the neighbours come into view (None: nobody seen). The
    speed falls to 0 over join_ramp_m down to join_standoff_m from it: beside a
    stranger it cannot place, a boat waits rather than jostle it in its keep-out."""
    nearest = None
    for o in around.obstacles:
        if o.distance_m > 0 and (nearest is None or o.distance_m < nearest.distance_m):
            nearest = o
    if nearest is None:
        return None
    dist, x, y = nearest.distance_m, nearest.x_fwd_m, nearest.y_stbd_m
    if params.join_ramp_m > 0:
        speed = params.join_speed_mps * min(1.0, max(0.0, (dist - params.join_standoff_m) / params.join_ramp_m))
    else:
        speed = params.join_speed_mps if dist > params.join_standoff_m else 0.0
    return (speed * x / dist, speed * y / dist)


@dataclass
class FormationController:
    """One boat's controller: the pure law plus its little state (the loose-start clock,
    when each row neighbour was last seen, the integral in its compass frame, the
    search memory, the boats seen in the last obstacle_hold_s, the gridlock timer and
    whether it is backing)."""
    gains: AgentGains
    params: ControlParams = field(default_factory=ControlParams)
    integral: CompassIntegral = field(init=False)
    _started_s: float | None = field(default=None, init=False)
    _row_seen_s: dict = field(default_factory=dict, init=False)   # row neighbour id -> last time seen
    _search: Search = field(init=False)
    _obstacles: ObstacleMemory = field(init=False)
    _gridlock: Gridlock = field(init=False)
    _reversing: bool = field(default=False, init=False)
    _skirt: HazardSkirt = field(init=False)
    _ranges: RangeWatch = field(init=False)
    _hazards: tuple[HazardPoint, ...] = field(default=(), init=False)   # this step's

    def __post_init__(self):
        p = self.params
        self._skirt = HazardSkirt(p, surge_lag_s(p))
        self._ranges = RangeWatch(p)
        self.integral = CompassIntegral(p)
        self._search = Search(p)
        self._obstacles = ObstacleMemory(p.obstacle_hold_s)
        self._gridlock = Gridlock(self.escape_wait_s(), p.escape_duration_s)

    def use_gains(self, gains: AgentGains) -> None:
        """Another row for this boat (a spare took a place): the rest of the state is
        kept; the row's sightings only for the boats still in it."""
        self.gains = gains
        self._row_seen_s = {j: t for j, t in self._row_seen_s.items() if j in gains.gains}

    def scale(self, now_s: float) -> float:
        """Distance scale of the loose start at now_s (1 when it is off or over)."""
        return loose_scale(self.params, self._started_s, now_s)

    def coverage(self, now_s: float) -> float:
        """The share of this boat's row it has seen within coverage_window_s."""
        window = self.params.coverage_window_s
        recent = sum(1 for t in self._row_seen_s.values() if now_s - t <= window)
        return recent / max(1, len(self.gains.gains))

    def coverage_factor(self, now_s: float) -> float:
        """How much of the cruise and the integral's push applies: 1 while this boat has
        seen at least coverage_full of its row within coverage_window_s, 0 at
        coverage_zero or less, linear between."""
        return self._coverage_fade(self.coverage(now_s))

    def _coverage_fade(self, coverage: float) -> float:
        return linear_fade(coverage, zero_at=self.params.coverage_zero, full_at=self.params.coverage_full)

    def escape_wait_s(self) -> float:
        return escape_wait_s(self.params, self.gains.boat_id)

    @property
    def integral_push_compass(self) -> complex:
        """k_i times the integral: the steady push, m/s, compass frame (north' + i east')."""
        return self.integral.push_compass

    @property
    def reversing(self) -> bool:
        return self._reversing

    def step(self, observations: Mapping[int, object], now_s: float,
             heading_rad: float | None = None, speed_mps: float | None = None,
             hazards: tuple = ()) -> FormationCommand:
        """One control step. observations: per boat id an (x_fwd_m, y_stbd_m) pair or a
        record with x_fwd_m / y_stbd_m / cov_m2; malformed ones are left out.
        heading_rad: the boat's compass heading (any constant offset from north will
        do), used only by the integral action and the search; None: neither.
        speed_mps: the boat's speed through the water along the bow (< 0: astern), for
        the search memory's dead reckoning; None counts as 0.
        hazards: the obstacles seen this step (records with obstacle_id, x_fwd_m,
        y_stbd_m, inside and optionally ends; hazards.py)."""
        p = self.params
        self._hazards = clean_hazards(hazards) if hazards else ()
        seen = clean_observations(observations, self.gains.boat_id)
        if self._started_s is None:
            self._started_s = now_s
        law, used = formation_velocity(self.gains, seen, p, self.scale(now_s))
        for j in self.gains.gains:
            if j in seen:
                self._row_seen_s[j] = now_s
        coverage = self.coverage(now_s)
        common = self._coverage_fade(coverage)       # share of the cruise and push that applies
        search = self._search.push(seen, self.gains.gains, coverage, now_s, heading_rad, speed_mps)
        rates = self._ranges.update(seen, now_s)
        recalled = self._obstacles.recall(seen, now_s)
        around = surroundings(recalled | near_ghosts(self._search.memory, recalled, p, now_s, heading_rad), p)
        if self._hazards:
            around = with_hazard_cones(around, self._hazards, p)
        closing = closing_push(around, rates, p)
        command, integrate = self._arbitrate(law, used, common, search, around, heading_rad, now_s, closing)
        if closing != (0.0, 0.0):
            # a hull closes faster than the braking envelope allows: speed away along the axis
            command, integrate = keep_off_command(command, closing, around, p), False
        self.integral.accumulate(law, heading_rad, now_s, active=integrate)
        return command

    def _arbitrate(self, law: tuple[float, float], used: int, common: float,
                   search: tuple[float, float] | None, around: Surroundings,
                   heading_rad: float | None, now_s: float,
                   closing: tuple[float, float]) -> tuple[FormationCommand, bool]:
        """This step's command, and whether the integral grows this step. closing: the
        closing push, which goes with the separation push."""
        p = self.params
        cruise = (0.0, 0.0)
        fit = 0.0
        if used == 0:
            velocity, mode = search, "search"
            if velocity is None:
                velocity, mode = join_velocity(around, p), "join"
            if velocity is None:
                self._gridlock.clear()
                push = hazard_push(self._hazards, p) if self._hazards else (0.0, 0.0)
                if push != (0.0, 0.0):
                    return self._steer(push, around, "separating", (0.0, 0.0), push), False
                return FormationCommand(0.0, 0.0, "no_neighbours"), False
        else:
            mode = "formation"
            # The cruise and the integral's push are common pushes, scaled by the row's
            # coverage (common) and by the boat's fit of the shape (fit). The fit reads
            # the surroundings: boats held for obstacle_hold_s count there too.
            rot, fit = oriented_fit(self.gains, around.seen, p) if common > 0.0 else (1 + 0j, 0.0)
            push = self.integral.push_body(heading_rad)
            push = (fit * push[0], fit * push[1])
            cruise = cruise_through_fit(rot, fit, p)
            velocity = (law[0] + common * (push[0] + cruise[0]), law[1] + common * (push[1] + cruise[1]))
            cruise = (common * cruise[0], common * cruise[1])
            if search is not None:
                mode = "search"
                velocity = saturate((velocity[0] + search[0], velocity[1] + search[1]), p.max_speed_mps)
        separation = separation_velocity(around, p)
        if closing != (0.0, 0.0):
            separation = saturate((separation[0] + closing[0], separation[1] + closing[1]), p.escape_speed_mps)
        skirting = False
        if self._hazards:
            seen_xy = {j: o.xy for j, o in around.seen.items()}
            velocity, skirting = self._skirt.limit(velocity, self._hazards, now_s, seen_xy, self.gains.boat_id)
            push = hazard_push(self._hazards, p)
            separation = saturate((separation[0] + push[0], separation[1] + push[1]), p.escape_speed_mps)
        # The integral grows only in plain formation mode (held, or clear of the cones),
        # with the whole row in view and a good fit of the shape: near a tangle the law
        # is slow, and a wound-up push would hold the tangle for good.
        settled = common >= 1.0 and fit >= 1.0
        if math.hypot(*velocity) < p.deadband_mps:
            self._gridlock.clear()
            if separation != (0.0, 0.0):
                command = self._steer(separation, around, "separating", cruise, separation)
            else:
                command = FormationCommand(0.0, 0.0, "hold", velocity)
            return command, mode == "formation" and settled
        avoidance = avoid_collisions(velocity, around, p)
        if avoidance.mode != "blocked":
            self._gridlock.clear()
            mode = mode if avoidance.mode == "clear" else avoidance.mode
            if skirting and avoidance.mode == "clear":
                mode = "skirting"
            command = self._finish(avoidance.velocity_body, separation, around, mode, cruise)
            return command, mode == "formation" and settled
        if self._gridlock.escaping(now_s):
            avoidance = avoid_collisions(velocity, around, p, escape=True)
        mode = avoidance.mode
        if mode == "blocked" and separation != (0.0, 0.0):
            mode = "separating"
        return self._finish(avoidance.velocity_body, separation, around, mode, cruise), False

    def _finish(self, velocity, separation, around: Surroundings, mode: str, cruise) -> FormationCommand:
        """The braking envelope (and the obstacles' approach limit), then the separation
        push (it points away from the boats and obstacles it backs off from, so the
        envelope has nothing to add), then the hull command."""
        velocity = limit_for_braking(velocity, around, self.params)
        if self._hazards:
            # the cones' deflection may have turned it towards an obstacle: cut again
            velocity = self._skirt.cut(velocity, self._hazards)
        if separation != (0.0, 0.0):
            velocity = (velocity[0] + separation[0], velocity[1] + separation[1])
        return self._steer(velocity, around, mode, cruise, separation)

    def _steer(self, velocity, around: Surroundings, mode: str, cruise, separation) -> FormationCommand:
        command, self._reversing = steer(velocity, around, self.params, mode, cruise, separation,
                                         self._reversing)
        return command
