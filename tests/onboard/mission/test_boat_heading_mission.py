"""The heading mission (onboard/mission/heading.py), the example plug-in of
docs/boat-process.md: the real boat process against the real simulator, over UDP."""
from __future__ import annotations

import math

import pytest

from boat_harness import free_udp_port, run_in_lockstep, write_config
from onboard.config import ConfigError, config_from_mapping

pytestmark = pytest.mark.timeout(120)


def test_it_reads_its_own_section():
    cfg = config_from_mapping({"boat_id": 1, "mission": {"type": "heading", "heading_deg": 90}}, "t")
    assert cfg.mission_type == "heading"
    assert (cfg.mission.heading_deg, cfg.mission.speed_mps, cfg.mission.duration_s) == (90.0, 0.5, 30.0)
    with pytest.raises(ConfigError, match=r"mission.heading_deg: missing \(required\)"):
        config_from_mapping({"boat_id": 1, "mission": {"type": "heading"}}, "t")
    with pytest.raises(ConfigError, match="mission.speed_mps: expected a number >= 0 and <= 5, got 9"):
        config_from_mapping({"boat_id": 1, "mission": {"type": "heading", "heading_deg": 0, "speed_mps": 9}}, "t")
    with pytest.raises(ConfigError, match="output_mode"):
        config_from_mapping({"boat_id": 1, "output_mode": "guided",
                             "mission": {"type": "heading", "heading_deg": 0}}, "t")


def test_it_turns_to_the_heading_runs_and_stops(tmp_path):
    port = free_udp_port()
    mission = {"type": "heading", "heading_deg": 90.0, "speed_mps": 1.0, "duration_s": 25.0}
    log = run_in_lockstep(write_config(tmp_path, port, mission=mission), port, 40, tmp_path / "boat.jsonl")
    ticks = [r for r in log if r["type"] == "tick" and r.get("elapsed_s") is not None]
    assert ticks and all(r["mission_type"] == "heading" for r in ticks)
    settled = [r for r in ticks if 10.0 <= r["elapsed_s"] < 25.0]
    # into the line scenario's 5 m/s wind, with gusts and waves: on the heading once turned
    errors = [r["heading_error_rad"] for r in settled]
    rms = math.sqrt(sum(e * e for e in errors) / len(errors))
    assert rms < math.radians(3.0) and max(map(abs, errors)) < math.radians(10.0), (rms, max(map(abs, errors)))
    # driving ahead at the default map's throttle for 1 m/s (0.3), a little less in a turn
    throttles = sorted(r["throttle"] for r in settled)
    assert throttles[len(throttles) // 2] == pytest.approx(0.3, abs=0.03) and throttles[0] > 0.05
    done = [r for r in ticks if r["mission_complete"]]
    assert done and all(r["throttle"] == 0.0 and r["steering"] == 0.0 for r in done)
    assert [r["event"] for r in log if r.get("event") == "mission_complete"] == ["mission_complete"]
