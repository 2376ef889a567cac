"""Fuzz at the boat process: between the boat and `scarab sim` (lockstep) a UDP
proxy forwards the real autopilot's traffic both ways and slips 100,000 random and
mutated MAVLink frames (tests/harness/mavlink_fuzz.py) into what the boat hears,
from the autopilot's own address: its telemetry with NaN, infinite or impossible
values, stamped anywhere on the clock, other systems posing as autopilots, and
broken frames of every kind. The boat must keep ticking on the real telemetry,
keep control, never see a reboot, and never send a NaN toward a thruster.
`--fuzz-frames N` (or SCARAB_FUZZ_FRAMES) sets the count; the slow variant sends
10 million."""
from __future__ import annotations

import math
import random
import select
import socket
import threading
import time

import yaml

from boat_harness import REPO, read_log, start_boat, start_sim, write_config
from fuzz_udp import fuzz_tests, udp_receive_drops
from hil_sim.run_log import read_run_log
from mavlink_fuzz import FrameMaker
from rf_harness import free_port_block

DATAGRAMS_PER_S = 1500


class JunkProxy(threading.Thread):
    """Boat <-> autopilot forwarder that also sends junk datagrams to the boat, out of
    the same socket the autopilot's traffic comes from."""

    def __init__(self, autopilot_port: int, maker: FrameMaker):
        super().__init__(daemon=True)
        self.front = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.front.bind(("127.0.0.1", 0))
        self.port = self.front.getsockname()[1]
        self.back = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.autopilot = ("127.0.0.1", autopilot_port)
        self.maker = maker
        self.boat: tuple[str, int] | None = None
        self.junk_frames = 0           # sent toward the boat
        self.junk_wanted = 0
        self.stopping = False
        self.forwarded = 0

    def fuzz(self, frames: int) -> None:
        self.junk_wanted += frames

    def run(self) -> None:
        junk = None
        period_s = 1.0 / DATAGRAMS_PER_S
        next_junk = time.monotonic()
        while not self.stopping:
            ready, _, _ = select.select([self.front, self.back], [], [], 0.001)
            if self.front in ready:
                data, self.boat = self.front.recvfrom(65535)
                self.back.sendto(data, self.autopilot)
            if self.back in ready:
                data = self.back.recv(65535)
                if self.boat is not None:
                    self.front.sendto(data, self.boat)
                    self.forwarded += 1
            now = time.monotonic()
            while self.boat is not None and self.junk_frames < self.junk_wanted and now >= next_junk:
                if junk is None:
                    junk = self.maker.datagrams(10**12)
                datagram, count = next(junk)
                try:
                    self.front.sendto(datagram, self.boat)
                except BlockingIOError:
                    break
                self.junk_frames += count
                next_junk += period_s
            if self.junk_frames >= self.junk_wanted:
                next_junk = max(next_junk, now)

    def close(self) -> None:
        self.stopping = True
        self.join(timeout=5)
        self.front.close()
        self.back.close()


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value)


def fuzz_the_boat(tmp_path, frames: int):
    port = free_port_block(1)
    maker = FrameMaker(random.Random(6), "boat")
    maker.valid()                      # the pool of well-formed frames, made before the clock runs
    proxy = JunkProxy(port, maker)
    proxy.start()
    log = tmp_path / "boat.jsonl"
    # a line that never ends, in a world that ends only by its duration: however fast
    # the machine runs the sim, the boat is still driving when the junk stops
    config = write_config(tmp_path, proxy.port, **{"autopilot.heartbeat_timeout_s": 5.0,
                                                   "mission.waypoints_ned_m": [[0, 0], [1_000_000, 0]]})
    scenario = yaml.safe_load((REPO / "hil_sim" / "scenarios" / "line.yaml").read_text())
    scenario["end"] = {"when": "duration"}
    scenario["duration_s"] = 1_000_000
    (tmp_path / "endless-line.yaml").write_text(yaml.safe_dump(scenario))
    sim = start_sim(port, "--speed", "max", "--out", str(tmp_path / "sim"),
                    scenario=str(tmp_path / "endless-line.yaml"))
    boat = start_boat(config)
    try:
        boat.wait_for("in control", 60)
        time.sleep(1.0)
        drops0 = udp_receive_drops()
        fuzz_start = time.time()
        proxy.fuzz(frames)
        while True:
            dropped = (udp_receive_drops() - drops0) * 16
            if proxy.junk_frames >= proxy.junk_wanted:
                if proxy.junk_frames - dropped >= frames:
                    break
                proxy.fuzz(frames - (proxy.junk_frames - dropped))
            assert boat.alive(), "the boat process died under the fuzz:\n" + "\n".join(boat.lines)
            assert sim.alive(), "\n".join(sim.lines)
            time.sleep(0.1)
        fuzz_end = time.time()
        time.sleep(2.0)                # the boat runs on after the junk stops
    finally:
        rc = boat.stop()
        sim.stop()
        proxy.close()
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    records = read_log(log)
    events = [r.get("event") for r in records if r["type"] == "event"]
    assert not {"control_taken_over", "autopilot_reboot", "link_lost", "error"} & set(events), \
        [r for r in records if r.get("event") in ("control_taken_over", "autopilot_reboot", "link_lost", "error")]
    assert "telemetry_rejected" in events and "stamp_rejected" in events
    ticks = [r for r in records if r["type"] == "tick"]
    first = next(i for i, r in enumerate(ticks) if r["in_control"])
    driving = ticks[first:]
    assert all(r["in_control"] for r in driving), "a forged frame took control away"
    times = [r["t_s"] for r in driving]
    assert times == sorted(times) and max(b - a for a, b in zip(times, times[1:])) <= 0.5, \
        "the boat stopped ticking on the real telemetry"
    during = [r for r in driving if fuzz_start <= r["wall_s"] <= fuzz_end]
    assert len(during) >= 10, "the boat did not tick while the junk came"
    after = [r for r in driving if r["wall_s"] > fuzz_end]
    assert after and after[-1]["t_s"] > during[-1]["t_s"]
    assert all(_finite(r["steering"]) and _finite(r["throttle"]) for r in driving)
    assert all(r["ready"] for r in during[len(during) // 2:]), "the boat stopped steering under the fuzz"
    steps, _ = read_run_log(tmp_path / "sim" / "sim.jsonl")
    assert all(_finite(c) for s in steps if s["boat"] == 1 for c in s["thrusters"])
    return len(during)


test_boat_survives_fuzz, test_boat_survives_ten_million_frames = fuzz_tests(fuzz_the_boat)
