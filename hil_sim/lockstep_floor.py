"""The lockstep floor: how fast N+1 processes can step in lockstep when they do
nothing but exchange a swarm run's MAVLink traffic.

`scarab bench swarm` runs it next to each real run and reports the real run's
real-time factor as a share of the floor's. The floor keeps, per boat:
- on the simulator's side, the real autopilot emulator: the same telemetry
  streams at the same intervals, built and sent at every physics instant, and
  the same parsing of what the boat sends; the same lockstep wait (telemetry
  of a boundary out, every boat's command in, then the next step);
- on the boat's side, its own process that asks for the streams a formation
  boat asks for (onboard/link/autopilot_commands.py), parses every message and
  answers each control boundary with an RC_CHANNELS_OVERRIDE, as the
  steer_throttle output does.
It leaves out the hulls' physics, the autopilots' control loops, sensing and
perception, and the boats' estimation and control. What the floor costs is the
price of the process-per-boat design itself; what the real run costs above it
is the work that could be made faster.

    python -m hil_sim.lockstep_floor sim --boats N --duration S [--port-base P]
    python -m hil_sim.lockstep_floor boat --boat-id I [--port-base P]
"""
from __future__ import annotations

import argparse
import json
import math
import os
import select
import subprocess
import sys
import time

from hil_sim.scenario import autopilot_port

CONTROL_PERIOD_S = 0.1
PHYSICS_RATE_HZ = 50.0
STREAM_RATE_HZ = 10.0          # the formation scenarios' autopilot.stream_rate_hz
MONITOR_RATE_HZ = 2.0          # the boat's default autopilot.monitor_rate_hz
STARTUP_TIMEOUT_S = 60.0
ANSWER_TIMEOUT_S = 2.0
READY = "floor: ready"


def run_floor_sim(boats: int, duration_s: float, port_base: int) -> dict:
    from hil_sim.autopilot import AutopilotEmulator
    from hil_sim.truth import VehicleTruth

    autopilots = [AutopilotEmulator(boat_id=i, listen_port=autopilot_port(port_base, i), seed=i)
                  for i in range(1, boats + 1)]
    still = VehicleTruth(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    fds = [a.fileno() for a in autopilots]
    print(READY, flush=True)            # bound: the boats may talk
    waited_since = time.monotonic()
    while any(a.companion_message_count == 0 for a in autopilots):    # every boat said hello
        if time.monotonic() - waited_since > STARTUP_TIMEOUT_S:
            raise RuntimeError("floor: not every boat process connected")
        for fd in select.select(fds, [], [], 0.5)[0]:
            autopilots[fds.index(fd)].handle_incoming(0.0)
    substeps = round(CONTROL_PERIOD_S * PHYSICS_RATE_HZ)
    dt_s = 1.0 / PHYSICS_RATE_HZ
    steps = math.ceil(duration_s / CONTROL_PERIOD_S - 1e-9)
    answers = [a.companion_command_count for a in autopilots]
    timeouts = 0
    wall_start, cpu_start = time.monotonic(), time.process_time()
    for autopilot in autopilots:
        autopilot.send_due_telemetry(0.0, still)
    for step in range(steps):
        waiting = set(range(boats))
        deadline = time.monotonic() + ANSWER_TIMEOUT_S
        while waiting:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                timeouts += len(waiting)
                if timeouts > 3 * boats:
                    raise RuntimeError(f"floor: boats {sorted(i + 1 for i in waiting)} stopped answering")
                break
            readable = select.select([fds[i] for i in waiting], [], [], remaining)[0]
            for i in list(waiting):
                if fds[i] in readable:
                    autopilots[i].handle_incoming(step * CONTROL_PERIOD_S)
                if autopilots[i].companion_command_count > answers[i]:
                    answers[i] = autopilots[i].companion_command_count
                    waiting.discard(i)
        for j in range(substeps):
            now_s = (step * substeps + j + 1) * dt_s
            for autopilot in autopilots:
                autopilot.send_due_telemetry(now_s, still)
    wall_s = time.monotonic() - wall_start
    cpu_s = time.process_time() - cpu_start
    for autopilot in autopilots:
        autopilot.close()
    sim_s = steps * CONTROL_PERIOD_S
    return {"boats": boats, "sim_time_s": round(sim_s, 3), "wall_time_s": round(wall_s, 3),
            "rtf": round(sim_s / wall_s, 2), "sim_cpu_pct": round(100.0 * cpu_s / wall_s, 1),
            "lockstep_timeouts": timeouts}


def run_floor_boat(boat_id: int, port_base: int) -> None:
    """A boat that only talks: a UDP socket and pymavlink's MAVLink 2 parser, as
    the boat process's link (onboard/link/mavlink_connection.py) has."""
    import socket

    from pymavlink.dialects.v20 import ardupilotmega as mavlink2

    from onboard.link.autopilot_commands import SLOW_STREAMS, STREAMS

    mav = mavlink2.MAVLink(None, srcSystem=boat_id, srcComponent=191)
    mav.robust_parsing = True
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    autopilot = ("127.0.0.1", autopilot_port(port_base, boat_id))

    def send(message) -> None:
        sock.sendto(message.pack(mav), autopilot)

    def heartbeat() -> None:
        send(mavlink2.MAVLink_heartbeat_message(mavlink2.MAV_TYPE_ONBOARD_CONTROLLER,
                                                mavlink2.MAV_AUTOPILOT_INVALID, 0, 0, mavlink2.MAV_STATE_ACTIVE, 3))

    def interval(msg_id: int, rate_hz: float) -> None:
        send(mavlink2.MAVLink_command_long_message(boat_id, 1, mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0,
                                                   msg_id, int(round(1e6 / rate_hz)), 0, 0, 0, 0, 0))

    def hello() -> None:
        heartbeat()
        for msg_id in STREAMS:
            attitude = msg_id == mavlink2.MAVLINK_MSG_ID_ATTITUDE     # what a formation tick reads
            interval(msg_id, STREAM_RATE_HZ if attitude else MONITOR_RATE_HZ)
        for msg_id in SLOW_STREAMS:
            interval(msg_id, 1.0)

    hello()
    last_tick = last_beat_s = -1
    neutral = [1500, 0, 1500, 0, 0, 0, 0, 0] + [0] * 10
    period_ms = round(CONTROL_PERIOD_S * 1000)
    heard = False
    while True:
        sock.settimeout(10.0 if heard else 1.0)
        try:
            data = sock.recv(65536)
        except (socket.timeout, ConnectionRefusedError):
            if heard:
                return                  # the floor simulator is done
            hello()                     # not heard yet: say hello again
            continue
        heard = True
        for message in mav.parse_buffer(data) or ():
            if message.get_type() != "ATTITUDE" or message.time_boot_ms // period_ms <= last_tick:
                continue
            last_tick = message.time_boot_ms // period_ms
            send(mavlink2.MAVLink_rc_channels_override_message(boat_id, 1, *neutral))
            if message.time_boot_ms // 1000 > last_beat_s:
                last_beat_s = message.time_boot_ms // 1000
                heartbeat()


def measure_floor(boats: int, duration_s: float, port_base: int) -> dict:
    """Run the floor with its own processes (one simulator, one per boat)."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    module = [sys.executable, "-m", "hil_sim.lockstep_floor"]
    sim = subprocess.Popen([*module, "sim", "--boats", str(boats), "--duration", str(duration_s),
                            "--port-base", str(port_base)], stdout=subprocess.PIPE, text=True, env=env)
    if sim.stdout.readline().strip() != READY:
        sim.wait()
        raise RuntimeError(f"the lockstep floor with {boats} boats did not start (exit {sim.returncode})")
    boat_processes = [subprocess.Popen([*module, "boat", "--boat-id", str(i), "--port-base", str(port_base)],
                                       stdout=subprocess.DEVNULL, env=env) for i in range(1, boats + 1)]
    try:
        output, _ = sim.communicate(timeout=STARTUP_TIMEOUT_S + 60 * duration_s)
    finally:
        for process in boat_processes:
            process.terminate()
        for process in boat_processes:
            process.wait()
    if sim.returncode != 0:
        raise RuntimeError(f"the lockstep floor with {boats} boats failed (exit {sim.returncode})")
    return json.loads(output.strip().splitlines()[-1])


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil_sim.lockstep_floor")
    sub = parser.add_subparsers(dest="role", required=True)
    sim = sub.add_parser("sim")
    sim.add_argument("--boats", type=int, required=True)
    sim.add_argument("--duration", type=float, required=True)
    sim.add_argument("--port-base", type=int, default=14550)
    boat = sub.add_parser("boat")
    boat.add_argument("--boat-id", type=int, required=True)
    boat.add_argument("--port-base", type=int, default=14550)
    args = parser.parse_args(argv)
    if args.role == "sim":
        print(json.dumps(run_floor_sim(args.boats, args.duration, args.port_base)), flush=True)
    else:
        run_floor_boat(args.boat_id, args.port_base)
    return 0


if __name__ == "__main__":
    sys.exit(main())
