"""Start the boat process and a MAVLink peer as real OS processes for tests."""
from __future__ import annotations

import json
import os
import queue
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import yaml

PYTHON = sys.executable
HERE = Path(__file__).resolve().parent
REPO = HERE.parents[1]


def free_udp_port() -> int:
    """A UDP port nobody listens on right now (bind to 0, read, release)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Proc:
    """A child process whose stdout lines are collected by a thread."""

    def __init__(self, args: list[str], cwd: Path | None = None):
        env = dict(os.environ, PYTHONUNBUFFERED="1")
        self.p = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                  cwd=cwd or REPO, env=env)
        self.lines: list[str] = []
        self._q: queue.Queue[str] = queue.Queue()
        self._t = threading.Thread(target=self._pump, daemon=True)
        self._t.start()
        self.stderr = ""

    def _pump(self) -> None:
        for line in self.p.stdout:
            self.lines.append(line.rstrip("\n"))
            self._q.put(line)

    def mark(self) -> int:
        """Position in the output; pass as `since` to wait only for newer lines."""
        return len(self.lines)

    def wait_for(self, text: str, timeout: float, since: int = 0) -> str:
        """First stdout line containing text (already seen or arriving within timeout)."""
        deadline = time.monotonic() + timeout
        seen = since
        while True:
            for line in self.lines[seen:]:
                if text in line:
                    return line
            seen = len(self.lines)
            remaining = deadline - time.monotonic()
            if remaining <= 0 or self.p.poll() is not None and self._q.empty():
                raise AssertionError(f"no line with {text!r} within {timeout} s; got:\n" + "\n".join(self.lines))
            try:
                self._q.get(timeout=min(0.05, remaining))
            except queue.Empty:
                pass

    def alive(self) -> bool:
        return self.p.poll() is None

    def stop(self, sig=signal.SIGTERM, timeout: float = 5.0) -> int:
        if self.p.poll() is None:
            self.p.send_signal(sig)
        try:
            rc = self.p.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            self.p.kill()
            rc = self.p.wait()
        self._t.join(timeout=2)
        self.stderr = self.p.stderr.read()
        return rc


def write_config(tmp: Path, port: int, **overrides) -> Path:
    cfg = {
        "boat_id": 1,
        "autopilot": {"url": f"udpout:127.0.0.1:{port}", "heartbeat_timeout_s": 1.0},
        "mission": {"waypoints_ned_m": [[0, 0], [40, 0]], "speed_mps": 1.5},
        "log": {"path": str(tmp / "boat.jsonl")},
    }
    for key, value in overrides.items():
        node = cfg
        parts = key.split(".")
        for p in parts[:-1]:
            node = node.setdefault(p, {})
        node[parts[-1]] = value
    path = tmp / "boat.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def start_boat(config: Path, log: Path | None = None) -> Proc:
    args = [PYTHON, "-m", "onboard.app", "--config", str(config)]
    if log is not None:
        args += ["--log", str(log)]
    return Proc(args)


def start_peer(port: int, *extra: str) -> Proc:
    proc = Proc([PYTHON, str(HERE / "mavlink_peer.py"), "--port", str(port), *extra])
    proc.wait_for('"listening"', 10)
    return proc


def read_log(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def peer_summary(peer: Proc) -> dict:
    for line in reversed(peer.lines):
        if line.startswith('{"summary"'):
            return json.loads(line)["summary"]
    raise AssertionError("peer printed no summary:\n" + "\n".join(peer.lines))


def start_emulator(port: int, truth: Path, boat_id: int = 1, *args: str) -> Proc:
    """One emulated autopilot in real time (hil_sim/autopilot/standalone.py), writing
    its truth (position, speed, mode, armed) as JSON lines at 10 Hz."""
    proc = Proc([PYTHON, "-m", "hil_sim.autopilot.standalone", "--port", str(port), "--truth-out", str(truth),
                 "--boat-id", str(boat_id), *args])
    proc.wait_for("listening", 15)
    return proc


def truth_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()]


def start_sim(port: int, *args: str, scenario: str = "line") -> Proc:
    """`scarab sim SCENARIO` waiting for its boats, on the port block at `port`."""
    return Proc([PYTHON, "-m", "onboard.cli", "sim", scenario, "--wait-for-boats", "--quiet",
                 "--port-base", str(port), *args])


def run_in_lockstep(config: Path, port: int, duration_s: float, log: Path, scenario: str = "line",
                    sim_args: tuple[str, ...] = ()) -> list[dict]:
    """The boat process against `scarab sim` at --speed max for duration_s of sim
    time (more `scarab sim` options in sim_args); both must stop cleanly. Returns the
    boat's log records."""
    sim = start_sim(port, "--speed", "max", "--duration", f"{duration_s:g}", *sim_args, scenario=scenario)
    boat = start_boat(config)
    try:
        sim.p.wait(timeout=90)
    finally:
        rc = boat.stop()
        sim.stop()
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    assert sim.p.returncode == 0, sim.stderr
    return read_log(log)

