"""`scarab preflight` against a healthy simulated boat (the simulator in real time:
autopilot emulator and camera), then with a camera missing, the wrong system id, and
a parameter changed on the autopilot: each fails, naming its line."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest
import yaml

from boat_harness import PYTHON, REPO, Proc, free_udp_port
from onboard.field.param_link import ParamLink

pytestmark = pytest.mark.timeout(180)
SCENARIO = REPO / "tests" / "data" / "preflight-dock.yaml"


def scarab(*args: str, timeout: float = 90.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "onboard.cli", *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def boat(tmp_path_factory):
    """The simulated boat, its parameters saved as the boat's field file, and a config for it."""
    tmp = tmp_path_factory.mktemp("preflight")
    port = free_udp_port()
    # in real time and not waiting for boats: the boat computer is not running yet
    sim = Proc([PYTHON, "-m", "onboard.cli", "sim", str(SCENARIO), "--speed", "1", "--quiet",
                "--port-base", str(port)])
    try:
        url = f"udpout:127.0.0.1:{port}"
        saved = scarab("params", "save", str(tmp / "autopilot.parm"), "--connect", url)
        assert saved.returncode == 0, saved.stderr
        config = {
            "boat_id": 1,
            "autopilot": {"url": url},
            "output_mode": "steer_throttle",
            "mission": {"type": "dock", "standoff_cube_m": [5.0, 0.0],
                        "cube": {"north_m": 0.0, "east_m": 0.0, "heading_deg": 180.0}},
            "perception": {"url": f"tcp:127.0.0.1:{port + 1}"},
            "log": {"path": str(tmp / "logs" / "boat1-{start}.jsonl")},
            # the emulator's GPS time starts at a fixed 2025-01-01, not at today
            "preflight": {"params_file": "autopilot.parm", "cameras": {"front": 5}, "sample_s": 3.0,
                          "max_clock_offset_s": 1_000_000_000},
        }
        yield tmp, config, url
    finally:
        sim.stop()


def preflight(tmp, config: dict, name: str) -> subprocess.CompletedProcess:
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(config))
    return scarab("preflight", "--config", str(path))


def lines_of(done: subprocess.CompletedProcess) -> dict[str, str]:
    found = {}
    for line in done.stdout.splitlines():
        status, _, rest = line.partition("  ")
        if status in ("PASS", "FAIL", "SKIP"):
            words = rest.split()
            name = " ".join(words[:2]) if words[0] == "camera" else words[0]
            found[name] = f"{status} {rest}"
    return found


def test_a_healthy_boat_passes(boat):
    tmp, config, _ = boat
    done = preflight(tmp, config, "healthy")
    assert done.returncode == 0, done.stdout + done.stderr
    lines = lines_of(done)
    for name in ("config", "autopilot", "parameters", "link", "position", "disk", "clock"):
        assert lines[name].startswith("PASS"), lines
    assert lines["camera front"].startswith("PASS") and "calibrated 320x240" in lines["camera front"]
    assert "GPS fix type 3" in lines["position"] and "cube fixes" in lines["position"]
    assert lines["battery"].startswith("SKIP")           # the emulator measures no battery
    assert done.stdout.splitlines()[-1].startswith("preflight: ") and " 0 failed" in done.stdout


def test_a_missing_camera_fails_naming_it(boat):
    tmp, config, _ = boat
    done = preflight(tmp, dict(config, preflight=dict(config["preflight"], cameras={"front": 5, "stern": 5})),
                     "stern")
    assert done.returncode == 1
    lines = lines_of(done)
    assert lines["camera stern"].startswith("FAIL") and "no frames" in lines["camera stern"]
    assert lines["camera front"].startswith("PASS")


def test_the_wrong_system_id_fails_naming_it(boat):
    tmp, config, _ = boat
    done = preflight(tmp, dict(config, autopilot=dict(config["autopilot"], system_id=2)), "sysid")
    assert done.returncode == 1
    assert "FAIL  autopilot" in done.stdout
    assert "answers as system 1, the config expects 2" in done.stdout


def test_a_parameter_changed_on_the_autopilot_fails_naming_it(boat):
    tmp, config, url = boat
    link = ParamLink(url)
    try:
        link.wait_autopilot(10)
        before = link.read("CRUISE_SPEED")
        assert link.set("CRUISE_SPEED", before.value + 1.0, before.param_type) is not None
    finally:
        link.close()
    done = preflight(tmp, config, "changed")
    assert done.returncode == 1
    parameters = lines_of(done)["parameters"]
    assert parameters.startswith("FAIL") and "1 of" in parameters and "CRUISE_SPEED" in parameters, parameters


def test_an_unreadable_config_is_one_failed_line(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("boat_id: 1\nmission: {type: dock}\n")
    done = scarab("preflight", "--config", str(bad))
    assert done.returncode == 1 and "Traceback" not in done.stderr
    assert done.stdout.splitlines()[0].startswith("FAIL  config") and "mission.standoff_cube_m" in done.stdout
