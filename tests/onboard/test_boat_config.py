"""Boat config: valid files load into typed objects; every kind of mistake gets
one message naming the file, the key path and what was expected."""
from __future__ import annotations

import dataclasses
from importlib import resources
from pathlib import Path

import pytest
import yaml

from onboard.config import (BoatConfig, ConfigError, config_from_mapping, default_autopilot_url,
                            load_config)

MINIMAL = {"boat_id": 3, "mission": {"waypoints_ned_m": [[0, 0], [100, 0]]}}


def _with(path: str, value, base=None):
    data = yaml.safe_load(yaml.safe_dump(base or MINIMAL))
    node = data
    keys = path.split(".")
    for k in keys[:-1]:
        node = node.setdefault(k, {})
    node[keys[-1]] = value
    return data


def _error(data) -> str:
    with pytest.raises(ConfigError) as info:
        config_from_mapping(data, "boat.yaml")
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith("boat.yaml:")
    return message


def test_installed_config_is_safe_and_otherwise_the_defaults():
    text = resources.files("onboard").joinpath("defaults/boat.yaml").read_text()
    installed = config_from_mapping(yaml.safe_load(text), "boat.yaml")
    # Safe as installed: no mission, no mode change, no arming; HOLD and disarm at a mission's end.
    assert installed.mission_type == "idle"
    assert (installed.autopilot.manage_mode, installed.autopilot.auto_arm) == (False, False)
    assert installed.mission_end == "hold_disarm"
    # Every other line documents the code's default.
    minimal = config_from_mapping({"boat_id": 1, "mission": {"type": "idle"}}, "boat.yaml")
    assert (minimal.autopilot.manage_mode, minimal.autopilot.auto_arm, minimal.mission_end) == (True, True,
                                                                                                "continue")
    safe = dataclasses.replace(minimal, source_file="x", mission_end="hold_disarm",
                               autopilot=dataclasses.replace(minimal.autopilot, manage_mode=False, auto_arm=False),
                               preflight=dataclasses.replace(minimal.preflight, params_file="autopilot.parm"))
    assert dataclasses.replace(installed, source_file="x") == safe
    assert text.count("# installed:") == 5        # the five lines that differ say so


def test_minimal_config_gets_defaults_derived_from_boat_id():
    cfg = config_from_mapping(MINIMAL, "boat.yaml")
    assert isinstance(cfg, BoatConfig)
    assert cfg.autopilot.url == "udpout:127.0.0.1:14570" == default_autopilot_url(3)
    assert cfg.autopilot.system_id == 3
    assert cfg.log.path == "scarab-boat3.jsonl"
    assert cfg.output_mode == "steer_throttle"
    assert cfg.control.period_s == 0.1
    assert cfg.mission.waypoints_ned_m == ((0.0, 0.0), (100.0, 0.0))
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.boat_id = 4  # type: ignore[misc]


def test_wrong_type_names_key_path_and_expectation():
    msg = _error(_with("control.heading.kp", "abc"))
    assert "control.heading.kp" in msg and "expected a number > 0, got 'abc'" in msg


def test_out_of_range_number():
    msg = _error(_with("autopilot.heartbeat_timeout_s", -1))
    assert "autopilot.heartbeat_timeout_s" in msg and "expected a number > 0, got -1" in msg


def test_missing_required_key():
    msg = _error({"boat_id": 1, "mission": {"speed_mps": 1.0}})
    assert "mission.waypoints_ned_m" in msg and "missing" in msg
    msg = _error({"mission": {"waypoints_ned_m": [[0, 0], [1, 1]]}})
    assert "boat_id" in msg and "missing" in msg


def test_misspelt_required_key_is_pointed_out():
    msg = _error({"boat_id": 1, "mision": {"waypoints_ned_m": [[0, 0], [1, 1]]}})
    assert "mission.waypoints_ned_m: missing" in msg and "is 'mision' a typo for 'mission'?" in msg
    msg = _error({"boat_id": 1, "mission": {"waypoint_ned_m": [[0, 0], [1, 1]]}})
    assert "is 'waypoint_ned_m' a typo for 'waypoints_ned_m'?" in msg


def test_unknown_key_is_an_error_with_a_suggestion():
    msg = _error(_with("control.heading.kpp", 1.0))
    assert "control.heading.kpp" in msg and "unknown key" in msg and "did you mean 'kp'" in msg
    msg = _error(_with("outputmode", "guided"))
    assert "outputmode" in msg and "did you mean 'output_mode'" in msg


def test_bad_enum_lists_the_choices():
    msg = _error(_with("output_mode", "auto"))
    assert "output_mode" in msg and "expected one of steer_throttle, guided, got 'auto'" in msg
    msg = _error(_with("mission.at_end", "loiter"))
    assert "mission.at_end" in msg and "hold, stop" in msg


def test_boat_id_must_be_a_positive_integer():
    assert "expected an integer >= 1" in _error(_with("boat_id", 0))
    assert "expected an integer >= 1" in _error(_with("boat_id", True))
    assert "expected an integer >= 1" in _error(_with("boat_id", 1.5))


def test_waypoint_shapes():
    msg = _error(_with("mission.waypoints_ned_m", [[0, 0], [1, "x"]]))
    assert "mission.waypoints_ned_m[1]" in msg and "expected a number" in msg
    msg = _error(_with("mission.waypoints_ned_m", [[0, 0, 0]]))
    assert "mission.waypoints_ned_m[0]" in msg and "pair" in msg
    msg = _error(_with("mission.waypoints_ned_m", "north"))
    assert "mission.waypoints_ned_m" in msg


def test_feedforward_must_increase_and_limits_must_be_ordered():
    msg = _error(_with("control.speed.feedforward", [[0, 0], [2, 0.5], [1, 0.6]]))
    assert "control.speed.feedforward[2]" in msg and "increasing" in msg
    msg = _error(_with("control.speed.throttle_max", -0.5))
    assert "control.speed.throttle_max" in msg and "throttle_min" in msg


def test_bad_url():
    msg = _error(_with("autopilot.url", "http://127.0.0.1:5760"))
    assert "autopilot.url" in msg and "udpout:HOST:PORT" in msg and "serial:///dev/DEVICE:BAUD" in msg
    msg = _error(_with("autopilot.url", "udpout:127.0.0.1:99999"))
    assert "autopilot.url" in msg and "1..65535" in msg


def test_section_must_be_a_mapping():
    msg = _error(_with("control", 5))
    assert "control" in msg and "expected a mapping" in msg


def test_file_errors_are_one_line(tmp_path: Path):
    with pytest.raises(ConfigError, match="no such file"):
        load_config(tmp_path / "missing.yaml")
    bad = tmp_path / "bad.yaml"
    bad.write_text("boat_id: 1\nmission: [unclosed\n")
    with pytest.raises(ConfigError) as info:
        load_config(bad)
    assert str(bad) in str(info.value) and "not valid YAML" in str(info.value) and "line" in str(info.value)
    empty = tmp_path / "empty.yaml"
    empty.write_text("")
    with pytest.raises(ConfigError, match="empty"):
        load_config(empty)


def test_log_path_placeholders():
    from onboard.app import resolve_log_path
    cfg = config_from_mapping(_with("log.path", "/var/log/scarab/boat{boat_id}-{start}.jsonl"), "boat.yaml")
    path = resolve_log_path(cfg.log.path, cfg.boat_id, now=0.0)
    assert path.name.startswith("boat3-19") and path.suffix == ".jsonl"
    msg = _error(_with("log.path", "boat{id}.jsonl"))
    assert "log.path" in msg and "{boat_id}" in msg


def test_a_key_given_twice_is_refused_with_its_line(tmp_path: Path):
    """Plain YAML keeps a repeated key's last value; a field file with two
    `stream_rate_hz:` lines would run on whichever came last, unnoticed."""
    twice = tmp_path / "twice.yaml"
    twice.write_text("boat_id: 1\nautopilot:\n  stream_rate_hz: 10\n  stream_rate_hz: 20\n")
    with pytest.raises(ConfigError, match=r"line 4, column 3: not valid YAML \(key 'stream_rate_hz' is given twice\)"):
        load_config(twice)
