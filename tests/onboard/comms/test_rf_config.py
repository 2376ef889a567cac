"""The `rf:` section: off by default, a fleet name required to turn it on, one-line
errors; the policy as the start record and preflight state it."""
from __future__ import annotations

import pytest

from onboard.comms.config import RfConfig, load_rf_file
from onboard.comms.policy import rf_preflight, rf_start_fields
from onboard.config import ConfigError, config_from_mapping

BASE = {"boat_id": 2, "mission": {"waypoints_ned_m": [[0, 0]]}}


def test_rf_is_off_by_default_and_says_so():
    rf = config_from_mapping(BASE).rf
    assert rf.allowed is False
    assert rf_start_fields(rf, "off") == {"allowed": False, "bus": "off"}
    ok, line = rf_preflight(rf)
    assert ok and line.startswith("RF off") and "no socket but its autopilot link and its cameras" in line


@pytest.mark.parametrize("rf,message", [
    ({"allowed": True}, "rf.fleet: missing (required when rf.allowed is true"),
    ({"allowed": True, "fleet": "a/b"}, "rf.fleet: expected 1-32 letters"),
    ({"allowed": True, "fleet": "x", "listen": ["7447"]}, "rf.listen[0]: expected a Zenoh endpoint"),
    ({"allowed": True, "fleet": "x", "connect": "tcp/127.0.0.1:7447"}, "rf.connect: expected a list"),
    ({"allowed": True, "fleet": "x", "mode": "client"}, "rf.connect: missing (a client session"),
    ({"allowed": True, "fleet": "x", "state_rate_hz": 0}, "rf.state_rate_hz: expected a number > 0"),
    ({"alowed": True}, "rf.alowed: unknown key (did you mean 'allowed'?)"),
])
def test_bad_rf_sections_are_one_line_errors(rf, message):
    with pytest.raises(ConfigError) as info:
        config_from_mapping(dict(BASE, rf=rf), "boat.yaml")
    assert str(info.value).startswith(f"boat.yaml: {message}"), str(info.value)
    assert "\n" not in str(info.value)


def test_allowed_rf_is_stated_whole():
    rf = config_from_mapping(dict(BASE, rf={"allowed": True, "fleet": "lake-crew", "listen": ["tcp/0.0.0.0:7447"],
                                            "multicast_scouting": False})).rf
    fields = rf_start_fields(rf, "open")
    assert fields["fleet"] == "lake-crew" and fields["bus"] == "open" and fields["listen"] == ["tcp/0.0.0.0:7447"]
    ok, line = rf_preflight(rf)
    assert ok and "fleet lake-crew" in line and "multicast scouting off" in line


def test_the_shore_reads_the_same_section_and_refuses_rf_off(tmp_path):
    path = tmp_path / "shore.yaml"
    path.write_text("rf: {allowed: true, fleet: f1, connect: ['tcp/127.0.0.1:7447']}\n")
    assert load_rf_file(path) == RfConfig(allowed=True, fleet="f1", connect=("tcp/127.0.0.1:7447",))
    path.write_text("rf: {allowed: false}\n")
    with pytest.raises(ConfigError, match="rf.allowed: false"):
        load_rf_file(path)
