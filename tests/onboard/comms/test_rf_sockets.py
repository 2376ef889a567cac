"""RF off (the default) is checked from outside the boat: its own socket table
(/proc/PID/fd against /proc/PID/net/*) holds the autopilot link and the
perception stream and nothing else that reaches a network, and no Zenoh library
is loaded. The same check on a boat with RF allowed finds its bus listener, so
the check can see a radio socket when there is one."""
from __future__ import annotations

import pytest

from boat_formation_helpers import TRIANGLE_SCENARIO
from rf_harness import (boat_pids, free_port_block, loaded_libraries, read_jsonl, socket_table,
                        start_swarm, stop, wait_until)

pytestmark = pytest.mark.timeout(120)
INET = ("tcp", "tcp6", "udp", "udp6", "raw", "raw6", "udplite", "udplite6")


def _running_boats(tmp_path, *extra):
    base = free_port_block(3)
    out = tmp_path / "run"
    swarm = start_swarm(TRIANGLE_SCENARIO, out, base, "--speed", "1", "--duration", "60", *extra)

    def all_in_control():
        return all(any(r.get("event") == "in_control" for r in read_jsonl(out / f"boat-{b}.jsonl"))
                   for b in (1, 2, 3))
    try:
        wait_until(all_in_control, 40, "three boats in control")
        pids = wait_until(lambda: (p := boat_pids(swarm.pid)) and len(p) == 3 and p, 5, "the boat processes")
    except BaseException:
        stop(swarm)
        raise
    return swarm, out, base, pids


def test_rf_off_opens_only_the_autopilot_link_and_the_perception_stream(tmp_path):
    swarm, out, base, pids = _running_boats(tmp_path)
    try:
        for boat, pid in pids.items():
            autopilot_port = base + 10 * (boat - 1)
            table = socket_table(pid)
            inet = sorted((s["kind"], s["remote"]) for s in table if s["kind"] in INET)
            assert inet == [("tcp", ("127.0.0.1", autopilot_port + 1)),
                            ("udp", ("127.0.0.1", autopilot_port))], table
            others = [s for s in table if s["kind"] not in INET]
            # asyncio's self-pipe: one unnamed AF_UNIX socket pair; nothing bound, no netlink, no packet
            assert [s["kind"] for s in others] == ["unix", "unix"], table
            assert all(s["path"] is None for s in others), table
            assert "zenoh" not in loaded_libraries(pid)
        start = read_jsonl(out / "boat-1.jsonl")[0]
        assert start["type"] == "start" and start["rf"] == {"allowed": False, "bus": "off"}
    finally:
        stop(swarm)


def test_the_same_check_sees_the_bus_when_rf_is_allowed(tmp_path):
    swarm, out, base, pids = _running_boats(tmp_path, "--rf")
    try:
        for boat, pid in pids.items():
            table = socket_table(pid)
            listening = [s for s in table if s["kind"] in ("tcp", "tcp6") and s["state"] == "0A"]
            assert [s["local"] for s in listening] == [("127.0.0.1", base + 10 * (boat - 1) + 2)], table
            assert "zenoh" in loaded_libraries(pid)
        start = read_jsonl(out / "boat-2.jsonl")[0]
        assert start["rf"]["allowed"] is True and start["rf"]["bus"] == "open"
    finally:
        stop(swarm)
