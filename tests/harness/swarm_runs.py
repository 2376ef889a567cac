"""`scarab swarm` as a test runs it: lockstep, its own port block, metrics.json back;
and what a test reads of a run in which `--kill-boat` killed a boat."""
import json
import subprocess
import sys

from onboard.boat_log import read_records, split_runs

FLUSH_S = 1.0        # log.flush_interval_s: the most a kill may lose


def run_swarm(scenario, out, port_base, *extra, timeout_s=600):
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", str(scenario), "--out", str(out), "--speed", "max",
         "--port-base", str(port_base), *extra],
        capture_output=True, text=True, timeout=timeout_s)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return json.loads((out / "metrics.json").read_text())


def assert_converged(metrics):
    assert metrics["converged"] is True, metrics
    assert metrics["e_f_final_m"] < 0.1
    assert metrics["e_t_s"] is not None and metrics["e_t_s"] > 0
    assert metrics["collisions"] == 0
    assert metrics["min_separation_m"] > 0


def killed_runs(out, boat_id: int, metrics: dict) -> tuple[list[dict], list[dict], float]:
    """(run before the kill, run after it, wall time of the kill) of a boat's log,
    checking that the kill lost at most the last second of it."""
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
