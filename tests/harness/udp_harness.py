"""Starts the emulator's protocol test harness (python -m hil_sim.autopilot.standalone)
in a subprocess on a free UDP port and gives a pymavlink client to it."""
from __future__ import annotations

import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def free_udp_port(lo: int = 15550, hi: int = 16550) -> int:
    ports = list(range(lo, hi))
    random.Random(os.getpid() ^ int(time.time() * 1000)).shuffle(ports)
    for port in ports:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            s.bind(("127.0.0.1", port))
        except OSError:
            continue
        finally:
            s.close()
        return port
    raise RuntimeError("no free UDP port in 15550..16549")


class Harness:
    def __init__(self, *extra_args: str, boat_id: int = 1, truth_out: Path | None = None) -> None:
        self.port = free_udp_port()
        self.boat_id = boat_id
        cmd = [sys.executable, "-m", "hil_sim.autopilot.standalone", "--port", str(self.port),
               "--boat-id", str(boat_id), "--duration", "60", *extra_args]
        if truth_out is not None:
            cmd += ["--truth-out", str(truth_out)]
        self.proc = subprocess.Popen(cmd, cwd=REPO, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                     text=True)
        line = self.proc.stdout.readline()
        if "listening on udp" not in line:
            err = self.proc.stderr.read() if self.proc.poll() is not None else ""
            self.close()
            raise RuntimeError(f"harness did not start: {line!r} {err}")
        self.ready_line = line.strip()

    def client(self, source_system: int | None = None, source_component: int = 191):
        from pymavlink import mavutil
        sysid = self.boat_id if source_system is None else source_system
        return mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}", source_system=sysid,
                                          source_component=source_component, dialect="ardupilotmega")

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.terminate()
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        for f in (self.proc.stdout, self.proc.stderr):
            if f is not None:
                f.close()


def wait_for(conn, msg_type: str, timeout: float = 3.0, cond=None):
    """Next message of msg_type (satisfying cond) within timeout, else None."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        m = conn.recv_match(type=msg_type, blocking=True, timeout=max(0.01, deadline - time.monotonic()))
        if m is not None and (cond is None or cond(m)):
            return m
    return None
