"""`scarab swarm` as a test runs it: lockstep, its own port block, metrics.json back."""
import json
import subprocess
import sys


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
