"""Formation guidance: hold a place in a formation from what the boat sees.
Pure; the mission plug-in around it is onboard/mission/formation.py.

Each control tick it gets ONLY the boat's attitude (autopilot heading and gyro
yaw rate) and the neighbours in view as body-frame positions {id: (x_fwd_m,
y_stbd_m)}; there is no position, no velocity and no GPS in its inputs, so it
cannot use them (tests/hil_sim/test_swarm_formation.py: the same run converges with
the GPS off, with each boat's heading reference rotated by a random angle, and
with the simulator's world frame shifted).

The formation law (onboard/formation/controller.py) returns a heading change
relative to the bow and a signed speed along it (negative: stern first). The
heading command is the current heading plus that change: the heading loop then
sees an error of exactly heading_rel, so whatever fixed offset the compass has
cancels, and the mission never needs a true heading. The compass heading also
goes to the law for its integral action, which lives in the compass frame (a
constant rotation of the world's, whatever the offset).

The speed goes to the throttle through the feed-forward map only
(onboard/control/speed.py `open_loop`): without GPS there is no speed over
ground to close a loop on, and the formation law itself is the feedback (on
measured relative positions). With a surge model configured
(`surge_drag_linear_per_s`, `surge_drag_quadratic_per_m`), the speed handed to
the map is the model's demand (`SurgeModel`): it follows the law's speed with
time constant `speed_time_constant_s`, with quick starts and reverse thrust to
brake, which the hull's drag alone does not give.

Pure: no I/O. The mission plug-in builds it from the gains design its config loaded.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping

from onboard.control.own_state import AttitudeState
from onboard.control.speed import SurgeModel
from onboard.formation.controller import FormationController
from onboard.formation.gain_design import GainDesign
from onboard.formation.hull_command import FormationCommand
from onboard.formation.params import ControlParams, agent_gains, params_for_shape
from onboard.angles import wrap_pi

# Controller modes in which the boat is not driven at all (neutral command).
_IDLE_MODES = frozenset({"no_neighbours"})


@dataclass(frozen=True, slots=True)
class FormationStatus:
    """What the formation wants this tick. `active` False: send the neutral command."""
    mode: str                     # formation | join | search | deflected | hold | blocked | escape | no_neighbours
    active: bool
    heading_cmd_rad: float        # autopilot heading frame (whatever its offset), (-pi, pi]
    heading_rel_rad: float        # from the bow, starboard +
    speed_cmd_mps: float          # for the feed-forward map, along the bow (< 0: astern)
    neighbours: tuple[int, ...]   # ids used (seen and fresh this tick), ascending
    velocity_body_mps: tuple[float, float]   # the law's desired (x_fwd, y_stbd) after avoidance
    speed_target_mps: float = 0.0     # the law's speed along the bow (< 0: stern first)
    speed_estimate_mps: float | None = None   # the surge model's speed (None: no model)


class FormationGuidance:
    def __init__(self, design: GainDesign, boat_id: int,
                 control_overrides: Mapping[str, float] | None = None, reverse_thrust: bool = True):
        """reverse_thrust: whether the speed map can make reverse thrust (a negative
        throttle_min and reverse points). Without it the boat never backs and the
        surge model never counts on braking: a negative speed would only cut the
        throttle, and the model would believe in a deceleration that is not there."""
        self.boat_id = boat_id
        self.shape_name = design.shape.name
        overrides = dict(control_overrides or {})
        if not reverse_thrust:
            overrides["reverse_speed_mps"] = 0.0
        self.reverse_thrust = reverse_thrust
        self.params: ControlParams = params_for_shape(design.shape, **overrides)
        self.gains = agent_gains(design, boat_id)
        self.controller = FormationController(gains=self.gains, params=self.params)
        self.last: FormationCommand | None = None
        p = self.params
        self.surge: SurgeModel | None = None
        if p.surge_model:
            self.surge = SurgeModel(p.surge_drag_linear_per_s, p.surge_drag_quadratic_per_m,
                                    p.speed_time_constant_s, p.max_speed_mps, p.thrust_lag_s)
        self._last_demand_mps = 0.0
        self._last_step_s: float | None = None

    @property
    def neighbour_ids(self) -> tuple[int, ...]:
        return tuple(sorted(self.gains.gains))

    # The app steps the mission on every tick it is in control; a longer gap means
    # it sent neutral commands (not ready), i.e. no thrust, in between.
    _MAX_HELD_S = 0.25

    def _speed_demand(self, target_mps: float, active: bool, now_s: float) -> float:
        if self.surge is None:
            return target_mps
        if self._last_step_s is not None:
            gap = now_s - self._last_step_s
            self.surge.advance(self._last_demand_mps if gap <= self._MAX_HELD_S else 0.0, gap)
        dt = 0.1 if self._last_step_s is None else max(now_s - self._last_step_s, 1e-3)
        self._last_step_s = now_s
        demand = self.surge.demand(target_mps, dt) if active else 0.0
        if not self.reverse_thrust:
            demand = max(demand, 0.0)
        self._last_demand_mps = demand
        return demand

    @property
    def speed_through_water_mps(self) -> float:
        """The boat's speed through the water along the bow, as it knows it: the surge
        model's estimate, or without one the speed last asked for."""
        if self.surge is not None:
            return self.surge.speed_mps
        return 0.0 if self.last is None or self.last.mode in _IDLE_MODES else self.last.speed_mps

    def use_design(self, design: GainDesign) -> None:
        """Steer by another design of the same formation from now on (a spare took a
        place): this boat's new row; the controller keeps its state."""
        self.gains = agent_gains(design, self.boat_id)
        self.controller.use_gains(self.gains)

    def step(self, attitude: AttitudeState, neighbours: Mapping[int, tuple[float, float]],
             now_s: float, hazards: tuple = ()) -> FormationStatus:
        """hazards: the obstacles' nearest edge points this tick, body frame now
        (onboard/perception/hazard.py)."""
        # for the search memory's dead reckoning
        speed_mps = self.speed_through_water_mps
        command = self.controller.step(neighbours, now_s, attitude.heading_rad, speed_mps, hazards)
        self.last = command
        active = command.mode not in _IDLE_MODES
        heading_cmd = wrap_pi(attitude.heading_rad + command.heading_rel_rad)
        demand = self._speed_demand(command.speed_mps, active, now_s)
        return FormationStatus(
            mode=command.mode,
            active=active,
            heading_cmd_rad=heading_cmd,
            heading_rel_rad=command.heading_rel_rad,
            speed_cmd_mps=demand,
            neighbours=tuple(sorted(neighbours)),
            velocity_body_mps=tuple(command.velocity_body),
            speed_target_mps=command.speed_mps,
            speed_estimate_mps=None if self.surge is None else self.surge.speed_mps,
        )
