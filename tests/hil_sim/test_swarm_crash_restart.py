"""Crashes that lose nothing: `scarab swarm --kill-boat` SIGKILLs a boat process
mid-mission and starts it again at once, as systemd would. The waypoint boat
resumes where it stands (it does not go back to the first waypoint), and the
killed boat's log keeps everything up to the last second before the kill, the
last event it printed included, and counts its two runs. (The formation boat
killed mid-formation is in test_swarm_formation.py: its blind raft-2x3 run.)"""
from __future__ import annotations

from hil_sim.metrics_dock import read_boat_log
from rf_harness import free_port_block
from swarm_runs import killed_runs, run_swarm


def test_a_waypoint_boat_killed_mid_mission_resumes_where_it_stands(tmp_path):
    metrics = run_swarm("line", tmp_path, free_port_block(8), "--no-plots", "--kill-boat", "1:45")
    assert metrics["ended_by"] == "mission_complete"
    before, after, _ = killed_runs(tmp_path, 1, metrics)
    north_at_kill = [r["north_m"] for r in before if r["type"] == "tick" and r["north_m"] is not None][-1]
    assert 40.0 < north_at_kill < 190.0
    resumed = [r for r in after if r.get("event") == "mission_resumed"]
    assert resumed and resumed[0]["from_waypoint"] == 0
    norths = [r["north_m"] for r in after if r["type"] == "tick" and r["north_m"] is not None]
    assert min(norths) > north_at_kill - 3.0, "the restarted boat went back towards the first waypoint"
    _, ticks = read_boat_log(tmp_path / "boat-1.jsonl")       # the run after the last start
    assert ticks[-1]["north_m"] > 190.0                        # it went on to the last waypoint
