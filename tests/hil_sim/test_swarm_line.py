"""End to end: `scarab swarm line` starts the simulator and a real boat process,
which drives the emulated autopilot over UDP along the 200 m line in wind,
gusts, waves and cross current. Checks the path keeping and the run's files."""
import json
import subprocess
import sys

import pytest

MODES = {"steer_throttle": 16550, "guided": 16650}


@pytest.mark.parametrize("output_mode", sorted(MODES))
def test_line_crossing_keeps_to_the_line(tmp_path, output_mode):
    out = tmp_path / output_mode
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", "line", "--out", str(out), "--speed", "max",
         "--output-mode", output_mode, "--port-base", str(MODES[output_mode])],
        capture_output=True, text=True, timeout=240)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]
    assert "Traceback" not in result.stderr
    metrics = json.loads((out / "metrics.json").read_text())
    for key in ("scenario", "boats", "sim_time_s", "wall_time_s", "rtf", "cross_track_rms_m",
                "cross_track_max_m"):
        assert key in metrics, key
    assert metrics["scenario"] == "line" and metrics["boats"] == 1
    assert metrics["ended_by"] == "mission_complete", metrics
    assert metrics["output_modes"] == [output_mode]
    assert metrics["cross_track_rms_m"] < 0.5, metrics
    assert metrics["per_boat"]["1"]["cross_track_samples"] > 500
    assert (out / "track.png").stat().st_size > 10_000
    assert (out / "cross_track.png").exists()
    assert (out / "boat-1.jsonl").stat().st_size > 0


def test_lockstep_runs_are_repeatable_for_a_seed(tmp_path):
    logs = []
    for run in ("first", "second"):
        out = tmp_path / run
        result = subprocess.run(
            [sys.executable, "-m", "onboard.cli", "swarm", "line", "--out", str(out), "--speed", "max",
             "--port-base", "16750", "--no-plots", "--duration", "40"],
            capture_output=True, text=True, timeout=240)
        assert result.returncode == 0, result.stderr[-2000:]
        # every line but the timing summary (wall clock) must match
        logs.append([line for line in (out / "sim.jsonl").read_text().splitlines() if "wall" not in line])
    assert len(logs[0]) > 400
    assert logs[0] == logs[1]


def test_interrupt_stops_every_process_and_keeps_the_logs(tmp_path):
    import signal
    import time

    out = tmp_path / "interrupted"
    launcher = subprocess.Popen(
        [sys.executable, "-m", "onboard.cli", "swarm", "line", "--out", str(out), "--speed", "1",
         "--port-base", "16850", "--no-plots"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 60
    while not (out / "boat-1.jsonl").exists() or (out / "boat-1.jsonl").stat().st_size == 0:
        assert time.monotonic() < deadline, "the boat never started logging"
        time.sleep(0.2)
    time.sleep(2.0)
    launcher.send_signal(signal.SIGINT)
    stdout, stderr = launcher.communicate(timeout=60)
    assert launcher.returncode == 130
    assert "Traceback" not in stderr and "interrupted" in stderr
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["ended_by"] == "stopped" and metrics["completed"] is False
    assert metrics["sim_time_s"] > 1.0
    assert "Traceback" not in (out / "boat-1.out").read_text()
    leftover = subprocess.run(["pgrep", "-f", str(out)], capture_output=True, text=True)
    assert leftover.stdout.strip() == ""
