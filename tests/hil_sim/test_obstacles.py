"""Obstacles in the scenario: their geometry, their loading, the sensor's reports
of them and the metrics of hulls against them."""
import math

import numpy as np
import pytest

from hil_sim.metrics import obstacle_figures
from hil_sim.obstacles import (Hazard, ObstacleError, Sandbar, nearest_obstacle_distance_m, obstacles_from_list,
                               silhouette_ends)
from hil_sim.scenario import ScenarioError, load_scenario
from hil_sim.sensing.relative_sensor import (RelativeSensor, RelativeSensorConfig, observations_header_json)
from onboard.perception.hazard import hazards_from_packet

BAR = Sandbar(1, ((3.0, -14.0), (6.0, -14.0), (6.0, 14.0), (3.0, 14.0)))


def test_sandbar_nearest_edge_point_outside_and_inside():
    north_of = BAR.nearest(10.0, 2.0)
    assert (north_of.north_m, north_of.east_m, north_of.distance_m, north_of.inside) == (6.0, 2.0, 4.0, False)
    past_the_end = BAR.nearest(4.0, 20.0)
    assert (past_the_end.north_m, past_the_end.east_m, past_the_end.distance_m) == (4.0, 14.0, 6.0)
    corner = BAR.nearest(9.0, 18.0)
    assert (corner.north_m, corner.east_m, corner.distance_m) == (6.0, 14.0, 5.0)
    on_it = BAR.nearest(5.0, 0.0)
    assert on_it.inside and on_it.distance_m == pytest.approx(1.0) and on_it.signed_distance_m == pytest.approx(-1.0)
    assert (on_it.north_m, on_it.east_m) == pytest.approx((6.0, 0.0))


def test_hazard_is_a_disc():
    rock = Hazard(2, 0.0, 0.0, 2.0)
    out = rock.nearest(0.0, 5.0)
    assert (out.north_m, out.east_m, out.distance_m, out.inside) == (0.0, 2.0, 3.0, False)
    assert rock.nearest(1.0, 0.0).inside and rock.nearest(1.0, 0.0).signed_distance_m == -1.0
    assert rock.nearest(0.0, 0.0).distance_m == 2.0
    assert nearest_obstacle_distance_m((BAR, rock), 0.0, 5.0) == 3.0
    assert nearest_obstacle_distance_m((), 0.0, 5.0) == math.inf


@pytest.mark.parametrize("raw,message", [
    ("rocks", "expected a list"),
    ([{"kind": "reef"}], r"obstacles\[0\].kind: expected sandbar or hazard"),
    ([{"kind": "sandbar", "points_ned_m": [[0, 0], [1, 1]]}], "at least 3"),
    ([{"kind": "sandbar", "points_ned_m": [[0, 0], [1, 1], [1, "x"]]}], r"points_ned_m\[2\]: expected a number"),
    ([{"kind": "hazard", "north_m": 1, "east_m": 2}], "radius_m: missing"),
    ([{"kind": "hazard", "north_m": 1, "east_m": 2, "radius_m": 0}], "radius_m: expected a number > 0"),
    ([{"kind": "hazard", "north_m": 1, "east_m": 2, "radius_m": 1, "depth_m": 2}], "depth_m: unknown key"),
])
def test_bad_obstacles_are_refused_naming_the_key(raw, message):
    with pytest.raises(ObstacleError, match=message):
        obstacles_from_list(raw)


def test_a_bad_obstacle_in_a_scenario_names_the_file(tmp_path):
    path = tmp_path / "s.yaml"
    path.write_text("duration_s: 10\nboats: [{id: 1}]\nobstacles: [{kind: hazard, north_m: 1, east_m: 1}]\n")
    with pytest.raises(ScenarioError, match=r"s.yaml: obstacles\[0\].radius_m: missing"):
        load_scenario(str(path))


def test_sandbar_scenario_starts_no_boat_near_the_bar_and_moves_it_with_the_world(tmp_path):
    for seed in range(1, 21):
        scenario = load_scenario("sandbar", seed)
        assert len(scenario.obstacles) == 2
        for boat in scenario.boats:
            assert nearest_obstacle_distance_m(scenario.obstacles, boat.start.north_m, boat.start.east_m) >= 5.0
    text = (load_scenario("sandbar").source_path)
    shifted = tmp_path / "shifted.yaml"
    shifted.write_text(open(text).read() + "world_offset_ned_m: [100.0, -50.0]\n")
    moved = load_scenario(str(shifted))
    assert moved.obstacles[0].points_ned_m[0] == (103.0, -64.0)
    assert (moved.obstacles[1].north_m, moved.obstacles[1].east_m) == (-9.0 + 100.0, -15.0 - 50.0)


def test_the_silhouette_ends_where_the_bar_ends_to_port_and_starboard_within_range():
    # from the north of its middle, facing it (south), the east end is to port
    port, stbd = silhouette_ends(BAR, 9.0, 0.0, 30.0)
    assert port == pytest.approx((6.0, 14.0)) and stbd == pytest.approx((6.0, -14.0))
    # from the south the near corners are the southern ones, and west is to port
    assert np.allclose(silhouette_ends(BAR, 0.0, 2.0, 30.0), ((3.0, -14.0), (3.0, 14.0)))
    # beyond the range the outline is cut where it leaves the range circle
    port, stbd = silhouette_ends(BAR, 9.0, 0.0, 10.0)
    assert port == pytest.approx((6.0, math.sqrt(91.0))) and stbd == pytest.approx((6.0, -math.sqrt(91.0)))
    # off its east end, looking west along it: the far corners bound it
    port, stbd = silhouette_ends(BAR, 4.5, 20.0, 60.0)
    assert port == pytest.approx((3.0, 14.0)) and stbd == pytest.approx((6.0, 14.0))
    # on it, or out of range: no extent
    assert silhouette_ends(BAR, 4.5, 0.0, 30.0) is None and silhouette_ends(BAR, 40.0, 0.0, 30.0) is None
    # a rock's extent is where the lines from the place touch it
    rock = Hazard(2, 0.0, 0.0, 1.0)
    port, stbd = silhouette_ends(rock, 0.0, 5.0, 30.0)
    for n, e in (port, stbd):
        assert math.hypot(n, e) == pytest.approx(1.0)
        assert abs(n) == pytest.approx(math.sqrt(24.0) / 5.0, abs=0.05)   # the tangent point's, on the 24-gon
    assert port[0] < 0.0 < stbd[0]          # facing west, port is south


def test_sensor_reports_the_nearest_edge_in_the_body_frame_within_range():
    sensor = RelativeSensor(RelativeSensorConfig(range_sigma_floor_m=0.0, range_sigma_per_m2=0.0,
                                                 bearing_sigma_rad=0.0, bearing_sigma_per_m_rad=0.0), seed=3)
    north, east = np.array([10.0, -30.0, 5.0]), np.array([0.0, 0.0, 0.0])
    heading = np.array([math.pi / 2, 0.0, 0.0])          # boat 1 faces east
    out = sensor.observe_obstacles(1.5, [1, 2, 3], north, east, heading, (BAR,))
    (h,) = out[1]
    # the bar's edge 4 m south: on boat 1's starboard side, heading east
    assert (h.obstacle_id, h.capture_ms, h.inside) == (1, 1500, False)
    assert (h.x_fwd_m, h.y_stbd_m) == pytest.approx((0.0, 4.0), abs=1e-9)
    assert out[2] == []                                     # 33 m away: beyond hazard_range_m
    # and where it ends: facing the bar (to starboard), the end on the left is the
    # north-east corner, ahead; the other is the north-west corner, astern
    assert np.allclose(h.ends, ((14.0, 4.0), (-14.0, 4.0)), atol=1e-9)
    (on_it,) = out[3]
    assert on_it.inside and (on_it.x_fwd_m, on_it.y_stbd_m) == pytest.approx((1.0, 0.0), abs=1e-9)
    assert on_it.ends is None


def test_obstacles_leave_the_neighbour_records_as_they_were():
    north, east, heading = np.array([10.0, 14.0]), np.array([0.0, 1.0]), np.array([0.3, -2.0])
    plain, with_bar = RelativeSensor(RelativeSensorConfig(), seed=5), RelativeSensor(RelativeSensorConfig(), seed=5)
    for t in range(20):
        a = plain.observe(t * 0.1, [1, 2], north, east, heading)
        with_bar.observe_obstacles(t * 0.1, [1, 2], north, east, heading, (BAR,))
        b = with_bar.observe(t * 0.1, [1, 2], north, east, heading)
        assert a == b


def test_hazards_ride_in_the_observations_packet_only_when_there_are_some():
    import json
    sensor = RelativeSensor(RelativeSensorConfig(), seed=1)
    hazards = sensor.observe_obstacles(2.0, [1], np.array([10.0]), np.array([0.0]), np.array([0.0]), (BAR,))[1]
    assert observations_header_json(2000, []) == b'{"type":"observations","time_boot_ms":2000,"records":[]}'
    assert observations_header_json(2000, [], []) == observations_header_json(2000, [])
    header = json.loads(observations_header_json(2000, [], hazards))
    back, problems = hazards_from_packet(header, offset_ms=100)
    assert problems == [] and len(back) == 1
    assert back[0].capture_ms == 2100 and back[0].x_fwd_m == pytest.approx(hazards[0].x_fwd_m, abs=1e-4)
    assert np.allclose(back[0].ends, hazards[0].ends, atol=1e-4)


def test_obstacle_metrics_count_contact_onsets_and_the_smallest_gap():
    # one boat walks south across the bar's north edge and back; another stays clear
    path = [(9.0, 0.0), (7.0, 0.0), (6.5, 0.0), (7.0, 0.0), (6.4, 0.0), (9.0, 0.0)]
    frames = [np.array([p, (20.0, 0.0)]) for p in path]
    figures = obstacle_figures((BAR,), frames, hull_radius_m=0.6)
    assert figures == {"obstacle_contacts": 2, "min_obstacle_distance_m": pytest.approx(-0.2)}
    clear = obstacle_figures((BAR,), [np.array([(9.0, 0.0)])], 0.6)
    assert clear == {"obstacle_contacts": 0, "min_obstacle_distance_m": 2.4}
