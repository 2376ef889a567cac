"""A camera run is a function of its seed: the simulator waits for a boat
running its frames through the detector rather than time it out (slow: two
camera runs of the six-boat raft)."""
import json
import subprocess
import sys

import pytest

from tools.behaviour_check import VOLATILE_KEYS


def comparable_lines(path):
    """The simulator log without the fields that measure the machine."""
    return [{k: v for k, v in json.loads(line).items() if k not in VOLATILE_KEYS}
            for line in path.read_text().splitlines()]


def camera_run(out, port_base):
    subprocess.run([sys.executable, "-m", "onboard.cli", "swarm", "raft-2x3", "--fidelity", "camera",
                    "--seed", "3", "--duration", "8", "--no-plots", "--out", str(out),
                    "--port-base", str(port_base)], check=True, capture_output=True, timeout=900)
    return json.loads((out / "sim-summary.json").read_text())


@pytest.mark.slow
def test_the_same_camera_seed_gives_the_same_run(tmp_path):
    first = camera_run(tmp_path / "a", 24550)
    second = camera_run(tmp_path / "b", 25550)
    for summary in (first, second):
        assert summary["lockstep_timeouts"] == 0 and summary["unconfirmed_sends"] == 0
    assert comparable_lines(tmp_path / "a" / "sim.jsonl") == comparable_lines(tmp_path / "b" / "sim.jsonl")
