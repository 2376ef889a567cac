"""The run-end conditions on hand-placed truths."""
from __future__ import annotations

import pytest

from hil_sim.end_conditions import (formation_within, mission_complete, on_stations, scoring_shape,
                                    station_hold_start)
from hil_sim.scenario import BoatSpec, BoatStart, standoff_point_ned
from hil_sim.truth import VehicleTruth
from onboard.formation.shapes import load_shape


def truth_at(north_m: float, east_m: float) -> VehicleTruth:
    return VehicleTruth(time_s=0.0, north_m=north_m, east_m=east_m, heading_rad=0.0,
                        surge_mps=0.0, sway_mps=0.0, yaw_rate_radps=0.0,
                        vel_north_mps=0.0, vel_east_mps=0.0,
                        accel_body_x_mps2=0.0, accel_body_y_mps2=0.0)


def spec(boat_id: int, mission: dict) -> BoatSpec:
    return BoatSpec(boat_id=boat_id, model="m", start=BoatStart(0.0, 0.0, 0.0), gps_enabled=True,
                    params_file=None, boat_config={"mission": mission})


def shape_truths(shape, offset_m: dict[int, float] | None = None) -> dict[int, VehicleTruth]:
    """Every boat on its place (shape plane: real east, imaginary north), some pushed north."""
    offset_m = offset_m or {}
    return {i: truth_at(p.imag + offset_m.get(i, 0.0), p.real) for i, p in zip(shape.ids, shape.positions_m)}


def test_mission_complete_needs_every_boat_at_its_last_waypoint():
    specs = [spec(1, {"waypoints_ned_m": [[0, 0], [10, 0]]}), spec(2, {"waypoints_ned_m": [[0, 5]]})]
    assert mission_complete(specs, {1: truth_at(9.0, 0.5), 2: truth_at(0.0, 4.0)}, radius_m=2.0)
    assert not mission_complete(specs, {1: truth_at(9.0, 0.5), 2: truth_at(0.0, 1.0)}, radius_m=2.0)
    # a boat without waypoints never completes
    assert not mission_complete([spec(1, {})], {1: truth_at(0.0, 0.0)}, radius_m=100.0)


def test_on_stations_in_the_cubes_frame():
    cube = {"north_m": 20.0, "east_m": 0.0, "heading_deg": 90.0}
    specs = [spec(1, {"standoff_cube_m": [5.0, 0.0]}), spec(2, {"standoff_cube_m": [5.0, 2.0]})]
    stations = {s.boat_id: standoff_point_ned(cube, s.boat_config["mission"]["standoff_cube_m"]) for s in specs}
    assert stations[1] == pytest.approx((20.0, 5.0))   # the cube faces east: x out of its face is east
    there = {i: truth_at(*p) for i, p in stations.items()}
    assert on_stations(specs, there, cube, radius_m=0.5)
    there[2] = truth_at(stations[2][0] + 0.6, stations[2][1])
    assert not on_stations(specs, there, cube, radius_m=0.5)
    assert not on_stations([spec(1, {})], {1: truth_at(0.0, 0.0)}, cube, radius_m=100.0)


def test_station_hold_is_unbroken():
    since = station_hold_start(None, True, 3.0)
    assert since == 3.0
    assert station_hold_start(since, True, 7.5) == 3.0
    assert station_hold_start(since, False, 8.0) is None


def test_formation_within_tolerance():
    shape = load_shape("raft-2x3")
    assert formation_within(shape, shape_truths(shape), tolerance_m=0.1)
    assert not formation_within(shape, shape_truths(shape, {3: 1.0}), tolerance_m=0.1)


def test_a_shape_with_spares_is_scored_on_the_filled_places_once_every_bay_is_out():
    shape = load_shape("raft-2x3-spares")
    plain = load_shape("raft-2x3")
    assert scoring_shape(plain, {}, 0.0) is plain
    assert scoring_shape(shape, {3: 60.0, 6: 90.0}, 75.0) is None    # bay 6 still to go
    scored = scoring_shape(shape, {3: 60.0, 6: 90.0}, 90.0)
    assert set(scored.ids) == {1, 2, 4, 5, 7, 8}
    assert scored.n == 6
