"""End to end, the dock: `scarab swarm` on a short dock scenario
(tests/data/dock-short.yaml: GPS off, the cube 16 m away, 0.2 m/s
current): the real boat process localises on the rendered cube through the
real detector and EKF, reaches the stand-off point and holds it. Scored from
the simulator's truth and the boat's own log, not only from metrics.json."""
from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

# wall guards only: a loaded machine runs the camera path slowly, never differently
pytestmark = pytest.mark.timeout(620)
SCENARIO = Path(__file__).resolve().parents[1] / "data" / "dock-short.yaml"
PORT_BASE = 24350


def test_blind_bay_finds_the_cube_goes_to_the_standoff_point_and_holds(tmp_path):
    out = tmp_path / "run"
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", str(SCENARIO), "--out", str(out),
         "--port-base", str(PORT_BASE), "--no-plots"], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended_by"] == "station_held", metrics
    assert metrics["position_rmse_m"] < 0.2 and metrics["position_samples"] > 100
    assert metrics["tag_fix_rate_hz"] > 5.0
    assert "gps_only_position_rmse_m" not in metrics           # GPS off

    truth = [json.loads(line) for line in (out / "sim.jsonl").read_text().splitlines()]
    truth = [r for r in truth if r.get("boat") == 1]
    end = truth[-1]
    assert math.hypot(end["north_m"] + 5.0, end["east_m"]) < 1.0      # at the stand-off point (-5, 0)
    ticks = [json.loads(line) for line in (out / "boat-1.jsonl").read_text().splitlines()]
    ticks = [t for t in ticks if t.get("type") == "tick" and t.get("ready")]
    phases = [t["phase"] for t in ticks]
    assert "approach" in phases and phases[-1] == "hold"
    assert all(t["gps_fixes"] == 0 for t in ticks)
    # the estimate the boat steered by, against the truth at the same instants
    by_t = {round(r["t"] * 1000): r for r in truth}
    errors = [math.hypot(t["est_north_m"] - by_t[round(t["t_s"] * 1000)]["north_m"],
                         t["est_east_m"] - by_t[round(t["t_s"] * 1000)]["east_m"])
              for t in ticks if t["est_north_m"] is not None and round(t["t_s"] * 1000) in by_t]
    assert len(errors) > 200 and max(errors) < 0.5
