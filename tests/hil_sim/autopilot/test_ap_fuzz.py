"""Fuzz at the emulated autopilot: `scarab sim` (a real process, real UDP) takes
100,000 random and mutated MAVLink frames (tests/harness/mavlink_fuzz.py) from
several source ports while a ground station watches its telemetry. It must not
crash or stall, no frame may arm it, change its mode or move a thruster, and it
ends with its `end` record. `--fuzz-frames N` (or SCARAB_FUZZ_FRAMES) sets the
count; the slow variant sends 10 million."""
from __future__ import annotations

import random
import socket
import time

from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mav

from boat_harness import PYTHON, Proc
from fuzz_udp import Pacer, drain, fuzz_tests, udp_receive_drops
from hil_sim.run_log import read_run_log
from mavlink_fuzz import FrameMaker
from rf_harness import free_port_block

DATAGRAMS_PER_S = 1500       # about 24,000 frames a second: what one sim process parses while stepping


def _latest(conn, kind: str, timeout_s: float):
    """The newest `kind` message that arrives within timeout_s (None if none)."""
    latest = None
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        m = conn.recv_match(type=kind, blocking=True, timeout=0.05)
        if m is not None and m.get_srcSystem() == 1 and m.get_srcComponent() == 1:
            latest = m
    return latest


def fuzz_the_emulator(tmp_path, frames: int):
    port = free_port_block(1)
    out = tmp_path / "sim"
    sim = Proc([PYTHON, "-m", "onboard.cli", "sim", "line", "--quiet", "--speed", "1", "--port-base", str(port),
                "--duration", "100000", "--out", str(out)])
    sim.wait_for("listening on udp", 30)
    gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{port}", source_system=250, source_component=190,
                                     dialect="ardupilotmega")
    gcs.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    before = _latest(gcs, "ATTITUDE", 1.0)
    assert before is not None, "no telemetry before the fuzz"
    senders = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(4)]
    for s in senders:
        s.setblocking(False)
    maker = FrameMaker(random.Random(14), "emulator")
    drops0 = udp_receive_drops()
    pacer = Pacer(DATAGRAMS_PER_S)
    started = time.monotonic()
    sent = 0
    sent_datagrams = 0
    next_heartbeat = started
    try:
        # until `frames` frames have arrived: a datagram the kernel dropped is sent again
        while sent - (udp_receive_drops() - drops0) * 16 < frames:
            for datagram, count in maker.datagrams(min(frames, 20_000)):
                senders[sent_datagrams % len(senders)].sendto(datagram, ("127.0.0.1", port))
                sent += count
                sent_datagrams += 1
                if sent_datagrams % 64 == 0:
                    for s in senders:
                        drain(s)
                    if time.monotonic() >= next_heartbeat:
                        gcs.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
                        next_heartbeat += 1.0
                pacer.wait()
            assert sim.alive(), "scarab sim died under the fuzz:\n" + "\n".join(sim.lines)
        fuzz_s = time.monotonic() - started
        gcs.mav.heartbeat_send(mav.MAV_TYPE_GCS, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        after = _latest(gcs, "ATTITUDE", 1.5)
        heartbeat = _latest(gcs, "HEARTBEAT", 1.5)
        assert sim.alive(), "scarab sim died under the fuzz:\n" + "\n".join(sim.lines)
    finally:
        rc = sim.stop()
        for s in senders:
            s.close()
        gcs.close()
    assert rc == 0 and "Traceback" not in sim.stderr, sim.stderr
    # It kept stepping: on a loaded machine a real-time simulator falls behind the wall,
    # so ask for a second of its time over the fuzz, not for the wall's seconds.
    assert after is not None and after.time_boot_ms >= before.time_boot_ms + 1000, \
        "the emulator stopped stepping"
    assert heartbeat is not None and heartbeat.custom_mode == mav.ROVER_MODE_MANUAL
    assert not heartbeat.base_mode & mav.MAV_MODE_FLAG_SAFETY_ARMED
    steps, events = read_run_log(out / "sim.jsonl")
    assert events[-1]["event"] == "end"
    mine = [s for s in steps if s["boat"] == 1]
    assert mine and not any(s["armed"] for s in mine)
    assert all(c == 0.0 for s in mine for c in s["thrusters"]), "a forged frame moved a thruster"
    assert all(maker.counts[k] > frames // 20 for k in ("random", "valid", "bad_crc", "truncated",
                                                          "wrong_length", "wrong_length_good_crc", "unknown_id"))
    return fuzz_s, sent


test_emulator_survives_fuzz, test_emulator_survives_ten_million_frames = fuzz_tests(fuzz_the_emulator)
