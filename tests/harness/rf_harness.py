"""The RF tests' shared parts: free port blocks, a swarm run in the background,
the boat processes under it, and a process's own socket table read from /proc."""
from __future__ import annotations

import json
import os
import random
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

REPO = Path(__file__).resolve().parents[2]


def _free(port: int) -> bool:
    for kind in (socket.SOCK_DGRAM, socket.SOCK_STREAM):
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                return False
    return True


def free_port_block(boats: int, tries: int = 200) -> int:
    """A --port-base whose whole block (boat i: base + 10*(i-1) .. + 2, UDP and TCP)
    is free now."""
    rng = random.Random()
    for _ in range(tries):
        base = rng.randrange(20000, 60000 - 10 * boats, 10)
        if all(_free(base + 10 * i + k) for i in range(boats) for k in range(3)):
            return base
    raise RuntimeError("no free port block")


def free_tcp_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def start_swarm(scenario: str | Path, out: Path, port_base: int, *extra: str) -> subprocess.Popen:
    out.mkdir(parents=True, exist_ok=True)
    log = (out / "swarm.out").open("w")
    return subprocess.Popen([sys.executable, "-m", "onboard.cli", "swarm", str(scenario), "--out", str(out),
                             "--port-base", str(port_base), "--no-plots", *extra],
                            stdout=log, stderr=subprocess.STDOUT, cwd=REPO,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))


def stop(process: subprocess.Popen, timeout: float = 30.0) -> int:
    if process.poll() is None:
        process.send_signal(2)
    try:
        return process.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        process.kill()
        return process.wait()


def wait_until(condition: Callable[[], object], timeout: float, what: str, poll_s: float = 0.05):
    deadline = time.monotonic() + timeout
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"not within {timeout} s: {what}")
        time.sleep(poll_s)


def read_jsonl(path: Path) -> list[dict]:
    """A log being written: whole lines only."""
    try:
        text = path.read_text()
    except FileNotFoundError:
        return []
    records = []
    for line in text.splitlines():
        try:
            records.append(json.loads(line))
        except json.JSONDecodeError:
            pass
    return records


def boat_pids(swarm_pid: int) -> dict[int, int]:
    """boat id -> pid of the `scarab boat` processes a swarm started (from /proc)."""
    found = {}
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            argv = (entry / "cmdline").read_bytes().split(b"\0")
        except (OSError, IndexError, ValueError):
            continue
        if ppid == swarm_pid and b"boat" in argv and b"--config" in argv:
            config = argv[argv.index(b"--config") + 1].decode()
            found[int(Path(config).stem.split("-")[1])] = int(entry.name)
    return found


def _hex_address(text: str) -> tuple[str, int]:
    host, port = text.split(":")
    if len(host) == 8:
        address = socket.inet_ntop(socket.AF_INET, bytes.fromhex(host)[::-1])
    else:
        raw = bytes.fromhex(host)
        address = socket.inet_ntop(socket.AF_INET6, b"".join(raw[i:i + 4][::-1] for i in range(0, 16, 4)))
    return address, int(port, 16)


def _net_rows(net: Path, kind: str) -> list[list[str]]:
    try:
        return [line.split() for line in (net / kind).read_text().splitlines()[1:]]
    except OSError:
        return []


def socket_table(pid: int) -> list[dict]:
    """Every socket the process holds open: its kind (tcp, udp, unix, netlink, ...)
    and, for internet sockets, its local and remote address. /proc/PID/fd gives the
    process's socket inodes; /proc/PID/net/* says what each inode is."""
    inodes = set()
    for fd in Path(f"/proc/{pid}/fd").iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(int(target[8:-1]))
    table = []
    net = Path(f"/proc/{pid}/net")
    for kind in ("tcp", "tcp6", "udp", "udp6", "raw", "raw6", "udplite", "udplite6"):
        for cols in _net_rows(net, kind):
            inode = int(cols[9])
            if inode in inodes:
                inodes.discard(inode)
                table.append({"kind": kind, "local": _hex_address(cols[1]), "remote": _hex_address(cols[2]),
                              "state": cols[3]})
    for kind, inode_col in (("unix", 6), ("netlink", 9), ("packet", 8)):
        for cols in _net_rows(net, kind):
            if len(cols) > inode_col and cols[inode_col].isdigit() and int(cols[inode_col]) in inodes:
                inodes.discard(int(cols[inode_col]))
                table.append({"kind": kind, "path": cols[7] if kind == "unix" and len(cols) > 7 else None})
    table += [{"kind": "unknown", "inode": inode} for inode in sorted(inodes)]
    return table


def loaded_libraries(pid: int) -> str:
    return Path(f"/proc/{pid}/maps").read_text()
