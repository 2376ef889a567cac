"""The scenario's `end.when` conditions, judged on the boats' truth.

Pure functions of the run's state at one control step. What carries from step
to step (how many steps the formation has held, since when every boat has been
on its station) stays with the runner, which calls these once a control step;
docs/scenarios.md "end" says what each condition means to a scenario author.
"""
from __future__ import annotations

import math
from typing import Mapping, Sequence

from hil_sim.scenario import BoatSpec, standoff_point_ned
from hil_sim.truth import VehicleTruth
from onboard.formation.metrics import formation_error
from onboard.formation.shapes import Shape
from onboard.formation.spares import scored_shape


def mission_complete(specs: Sequence[BoatSpec], truths: Mapping[int, VehicleTruth],
                     radius_m: float) -> bool:
    """Every boat within radius_m of the last waypoint of its mission."""
    for spec in specs:
        waypoints = spec.boat_config.get("mission", {}).get("waypoints_ned_m")
        if not waypoints:
            return False
        north, east = waypoints[-1]
        truth = truths[spec.boat_id]
        if math.hypot(truth.north_m - north, truth.east_m - east) > radius_m:
            return False
    return True


def on_stations(specs: Sequence[BoatSpec], truths: Mapping[int, VehicleTruth],
                cube: Mapping, radius_m: float) -> bool:
    """Every boat within radius_m of its dock stand-off point (False where a boat
    has none: it can never be on station)."""
    all_in = True
    for spec in specs:
        standoff = spec.boat_config.get("mission", {}).get("standoff_cube_m")
        if standoff is None:
            return False
        north, east = standoff_point_ned(cube, standoff)
        truth = truths[spec.boat_id]
        all_in &= math.hypot(truth.north_m - north, truth.east_m - east) <= radius_m
    return all_in


def station_hold_start(held_since_s: float | None, on_station: bool, now_s: float) -> float | None:
    """Since when the boats have been on station without a break (None: not now)."""
    if not on_station:
        return None
    return now_s if held_since_s is None else held_since_s


def scoring_shape(shape: Shape, disabled_at_s: Mapping[int, float], now_s: float) -> Shape | None:
    """The shape e_f is judged on now: for a shape with spares, the places filled
    once every bay to be disabled is out, and None until then (the formation
    cannot count as held while a bay is still to go)."""
    if not shape.spares:
        return shape
    if any(at_s > now_s for at_s in disabled_at_s.values()):
        return None
    return scored_shape(shape, disabled_at_s)


def formation_within(shape: Shape, truths: Mapping[int, VehicleTruth], tolerance_m: float) -> bool:
    """e_f (truth) of the shape's boats below tolerance_m."""
    positions = [(truths[i].north_m, truths[i].east_m) for i in shape.ids]
    return formation_error(positions, shape).e_f_m < tolerance_m
