"""mission.type dock and the `vision:` / `estimation:` sections of the boat config."""
from __future__ import annotations

import math

import pytest

from onboard.config import ConfigError, config_from_mapping

CUBE = {"north_m": 2.0, "east_m": -3.0, "heading_deg": 90.0, "height_m": 0.1}


def dock(**mission):
    m = {"type": "dock", "standoff_cube_m": [5.0, 1.0], "cube": dict(CUBE)}
    m.update(mission)
    return {"boat_id": 4, "mission": m}


def test_dock_mission_with_defaults():
    cfg = config_from_mapping(dock(), "b.yaml")
    assert cfg.mission_type == "dock"
    d = cfg.mission.dock
    assert d.standoff_cube_m == (5.0, 1.0) and d.hold_s == 60.0
    assert d.cube.heading_rad == pytest.approx(math.pi / 2)
    # 5 m out of tag 0's face (east), 1 m to its right (south)
    assert d.standoff_ned == pytest.approx((1.0, 2.0))
    # the camera pipeline's cube is the mission's cube
    c = cfg.vision.cube
    assert (c.enabled, c.north_m, c.east_m, c.yaw_rad, c.down_m) == (True, 2.0, -3.0, pytest.approx(math.pi / 2), -0.1)
    assert cfg.estimation.ekf.estimate_current and cfg.estimation.gps_only_baseline
    assert cfg.perception.url == "tcp:127.0.0.1:14581"          # boat 4: autopilot port + 1


def test_dock_overrides_reach_the_mission_the_vision_and_the_filter():
    cfg = config_from_mapping({**dock(hold_s=30, hold={"kp_per_s": 0.3}, search={"yaw_rate_radps": -0.2}),
                               "vision": {"detector": {"kind": "aruco"}, "fix": {"method": "bearing"}},
                               "estimation": {"ekf": {"process": {"yaw_accel_noise_radps2_per_rthz": 0.5},
                                                      "gates": {"probability": {"cube_pose": 0.99}}},
                                              "ewma": {"alpha": 0.5}, "gps_only_baseline": False}}, "b.yaml")
    d = cfg.mission.dock
    assert d.hold_s == 30 and d.hold.kp_per_s == 0.3 and d.hold.ki_per_s2 == 0.04 and d.search.yaw_rate_radps == -0.2
    assert cfg.vision.detector.kind == "aruco" and cfg.vision.fix.method == "bearing"
    e = cfg.estimation
    assert e.ekf.process.yaw_accel_noise_radps2_per_rthz == 0.5 and e.ekf.process.surge_accel_noise_mps2_per_rthz == 0.15
    assert e.ekf.gates.probability["cube_pose"] == 0.99 and e.ekf.gates.probability["heading"] == 0.999
    assert e.ewma.alpha == 0.5 and not e.gps_only_baseline


@pytest.mark.parametrize("data, where", [
    (dock(standoff_cube_m=[5.0]), "mission.standoff_cube_m: expected a pair"),
    (dock(cube={"north_m": 0.0}), "mission.cube.east_m: missing"),
    (dock(hold={"kp_per_s": 0.0}), "mission.hold.kp_per_s: expected a number > 0"),
    (dock(hold={"kp": 0.4}), "mission.hold.kp: unknown key"),
    (dock(waypoints_ned_m=[[1, 1]]), "mission.waypoints_ned_m: not a key of mission.type dock"),
    ({**dock(), "output_mode": "guided"}, "output_mode: mission.type dock needs output_mode steer_throttle"),
    ({**dock(), "vision": {"cube": {"north_m": 1.0}}}, "vision.cube.north_m: set by mission.cube"),
    ({**dock(), "vision": {"detector": {"kind": "yolo"}}}, "vision.detector.kind: must be one of"),
    ({**dock(), "estimation": {"ekf": {"history_s": -1}}}, "estimation.ekf: EkfConfig.history_s must be"),
    ({**dock(), "estimation": {"ekf": {"procss": {}}}}, "estimation.ekf.procss: unknown key"),
    ({**dock(), "estimation": {"ewma": {"alpha": "high"}}}, "estimation.ewma.alpha: expected a number"),
])
def test_bad_dock_config_names_file_and_key(data, where):
    with pytest.raises(ConfigError) as err:
        config_from_mapping(data, "b.yaml")
    assert str(err.value).startswith("b.yaml:") and where in str(err.value), str(err.value)


def test_waypoint_boats_carry_no_vision_and_no_estimator():
    cfg = config_from_mapping({"boat_id": 1, "mission": {"waypoints_ned_m": [[10.0, 0.0]]}})
    assert cfg.vision is None and cfg.estimation is None and cfg.mission_type != "dock"
