"""Config of the formation mission and the perception stream: what loads, and
every way it can be wrong giving one line that names the key (exit code 2 from
the real process, nothing started, no traceback)."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest
import yaml

from boat_formation_helpers import formation_config, triangle_gains
from onboard.config import ConfigError, config_from_mapping


@pytest.fixture(scope="module")
def gains(tmp_path_factory):
    return triangle_gains(tmp_path_factory.mktemp("gains"))


def _error(data) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data, "boat.yaml")
    message = str(info.value)
    assert "\n" not in message and message.startswith("boat.yaml:")
    return message


def test_formation_config_loads_with_defaults(gains):
    cfg = config_from_mapping(formation_config(gains, boat_id=2), "boat.yaml")
    assert cfg.mission_type == "formation"
    assert cfg.mission.gains_file == str(gains)
    assert cfg.mission.shape_name == "triangle" and cfg.mission.neighbour_ids == (1, 3)
    assert cfg.mission.control_overrides == ()
    assert cfg.output_mode == "steer_throttle"
    # autopilot port + 1: 14560 + 1 for boat 2
    assert cfg.perception.url == "tcp:127.0.0.1:14561"
    assert cfg.perception.max_age_s == 0.5 and cfg.perception.startup_wait_s == 5.0


def test_perception_url_follows_the_autopilot_port_and_can_be_set(gains):
    cfg = config_from_mapping(formation_config(gains, autopilot={"url": "udpout:127.0.0.1:18550"}), "b")
    assert cfg.perception.url == "tcp:127.0.0.1:18551"
    cfg = config_from_mapping(formation_config(gains, perception={"url": "tcp:10.0.0.5:7000",
                                                                  "max_age_s": 0.3}), "b")
    assert cfg.perception.url == "tcp:10.0.0.5:7000" and cfg.perception.max_age_s == 0.3
    assert "perception.url" in _error(formation_config(gains, perception={"url": "udp:1.2.3.4:5"}))
    assert "tcp:HOST:PORT" in _error(formation_config(gains, perception={"url": "tcp:host"}))
    assert "perception.max_age_s" in _error(formation_config(gains, perception={"max_age_s": 0}))
    msg = _error(formation_config(gains, perception={"max_age": 0.3}))
    assert "perception.max_age" in msg and "did you mean 'max_age_s'" in msg


def test_control_overrides_are_checked_against_the_control_law(gains):
    cfg = config_from_mapping(formation_config(
        gains, mission={"type": "formation", "formation": {
            "gains_file": str(gains), "control": {"max_speed_mps": 1.0, "gain_per_s": 0.4}}}), "b")
    assert dict(cfg.mission.control_overrides) == {"max_speed_mps": 1.0, "gain_per_s": 0.4}
    msg = _error(formation_config(gains, mission={"type": "formation", "formation": {
        "gains_file": str(gains), "control": {"max_speed": 1.0}}}))
    assert "mission.formation.control.max_speed" in msg and "did you mean 'max_speed_mps'" in msg
    msg = _error(formation_config(gains, mission={"type": "formation", "formation": {
        "gains_file": str(gains), "control": {"gain_per_s": -1}}}))
    assert "mission.formation.control" in msg and "gain_per_s must be > 0" in msg
    # the triangle's spacing is 3 m: an avoid radius of 1.6 m would block the inner places
    msg = _error(formation_config(gains, mission={"type": "formation", "formation": {
        "gains_file": str(gains), "control": {"avoid_radius_m": 1.6, "detect_radius_m": 2.5}}}))
    assert "mission.formation.control" in msg and "avoid_radius_m" in msg


def test_formation_needs_steer_throttle(gains):
    msg = _error(formation_config(gains, output_mode="guided"))
    assert "output_mode" in msg and "mission.type formation needs output_mode steer_throttle" in msg
    assert "position estimate" in msg


def test_missing_or_bad_gains_file(gains, tmp_path):
    msg = _error(formation_config(tmp_path / "nope.json"))
    assert "mission.formation.gains_file" in msg and "nope.json" in msg and "no such file" in msg
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    assert "not valid JSON" in _error(formation_config(bad))
    other = tmp_path / "other.json"
    other.write_text(json.dumps({"format": "something-else"}))
    assert "not a scarab-formation-gains file" in _error(formation_config(other))
    msg = _error({"boat_id": 2, "mission": {"type": "formation"}})
    assert "mission.formation.gains_file: missing (required)" in msg


def test_boat_not_in_the_gains_file(gains):
    msg = _error(formation_config(gains, boat_id=7))
    assert "mission.formation.gains_file" in msg and "has no boat 7" in msg and "1, 2, 3" in msg


def test_waypoint_and_formation_keys_do_not_mix(gains):
    msg = _error(formation_config(gains, mission={"type": "formation", "waypoints_ned_m": [[0, 0]],
                                                   "formation": {"gains_file": str(gains)}}))
    assert "mission.waypoints_ned_m" in msg and "only for mission.type waypoints" in msg
    msg = _error({"boat_id": 2, "mission": {"waypoints_ned_m": [[0, 0]], "formation": {"gains_file": "x"}}})
    assert "mission.formation" in msg and "only for mission.type formation" in msg


@pytest.mark.parametrize("case", ["guided", "missing_gains", "not_in_gains"])
def test_the_process_exits_2_with_one_line(gains, tmp_path, case):
    data = {"guided": formation_config(gains, output_mode="guided"),
            "missing_gains": formation_config(tmp_path / "missing.gains.json"),
            "not_in_gains": formation_config(gains, boat_id=9)}[case]
    data["log"] = {"path": str(tmp_path / "boat.jsonl")}
    path = tmp_path / "boat.yaml"
    path.write_text(yaml.safe_dump(data))
    result = subprocess.run([sys.executable, "-m", "onboard.app", "--config", str(path)],
                            capture_output=True, text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("scarab boat: config error:"), result.stderr
    assert "Traceback" not in result.stderr and result.stdout == ""
    assert not (tmp_path / "boat.jsonl").exists()
