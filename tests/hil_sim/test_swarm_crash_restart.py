"""Crashes that lose nothing: `scarab swarm --kill-boat` SIGKILLs a boat process
mid-mission and starts it again at once, as systemd would. The waypoint boat
resumes where it stands (it does not go back to the first waypoint), the
formation boat finds its place again from what it sees and the raft converges,
and each killed boat's log keeps everything up to the last second before the
kill, the last event it printed included, and counts its two runs."""
from __future__ import annotations

import json
import subprocess
import sys

import pytest

from hil_sim.metrics_dock import read_boat_log
from onboard.boat_log import read_records, split_runs
from rf_harness import free_port_block

FLUSH_S = 1.0        # log.flush_interval_s: the most a kill may lose


def run_swarm(scenario: str, out, *extra: str) -> dict:
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", scenario, "--out", str(out), "--speed", "max",
         "--port-base", str(free_port_block(8)), "--no-plots", *extra],
        capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return json.loads((out / "metrics.json").read_text())


def killed_runs(out, boat_id: int, metrics: dict) -> tuple[list[dict], list[dict], float]:
    """(run before the kill, run after it, wall time of the kill) of a boat's log."""
    kills = [k for k in metrics["boats_killed"] if k["boat"] == boat_id]
    assert len(kills) == 1, metrics["boats_killed"]
    runs = split_runs(list(read_records(out / f"boat-{boat_id}.jsonl")))
    assert len(runs) == 2 and all(run[0]["type"] == "start" for run in runs)
    before, after = runs
    kill_wall = kills[0]["wall_s"]
    last = max(r["wall_s"] for r in before if "wall_s" in r)
    assert kill_wall - last <= FLUSH_S + 0.2, f"the kill lost {kill_wall - last:.2f} s of log"
    # An event is written and flushed before its line is printed: every line the
    # killed process printed after its two start-up lines, the last one before the
    # kill included, is an event in its log.
    lines = (out / f"boat-{boat_id}.out").read_text().splitlines()
    starts = [i for i, line in enumerate(lines) if " starting: output " in line]
    assert len(starts) == 2
    said = [line.split("] ", 1)[1] for line in lines[starts[0] + 2:starts[1]] if line.startswith("[boat")]
    messages = {r.get("message") for r in before if r["type"] == "event"}
    assert said and all(m in messages for m in said), [m for m in said if m not in messages]
    return before, after, kill_wall


def test_a_waypoint_boat_killed_mid_mission_resumes_where_it_stands(tmp_path):
    metrics = run_swarm("line", tmp_path, "--kill-boat", "1:45")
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


@pytest.mark.timeout(900)
def test_a_formation_boat_killed_mid_formation_finds_its_place_and_the_raft_converges(tmp_path):
    metrics = run_swarm("raft-2x3", tmp_path, "--kill-boat", "3:25")
    assert metrics["converged"] is True and metrics["e_f_final_m"] < 0.1, metrics
    assert metrics["collisions"] == 0
    before, after, _ = killed_runs(tmp_path, 3, metrics)
    assert any(r["type"] == "tick" and r["in_control"] for r in after)
    assert metrics["boats_killed"][0]["at_sim_s"] >= 25.0
