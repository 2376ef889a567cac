"""A tiny stand-in autopilot for the boat process's link tests: a separate
process speaking MAVLink 2 over real UDP (pymavlink codec), ArduPilot-Rover-like
only as far as the link tests need: HEARTBEAT (boat, custom_mode), mode and arm
commands with COMMAND_ACK, STATUSTEXT on refusal, the telemetry streams, and a
crude kinematic boat driven by the commands it receives (so a mission can finish).

It is NOT the autopilot emulator (hil_sim/autopilot/); it exists so the boat
process can be tested without it. Modes of time:
  realtime  (default) peer time = wall time since start * --speed
  lockstep  peer time advances one 100 ms step per command received from
            component 191 (or after --step-timeout s), as the simulator does.

Faults: --silent A:B stops all sending (and ignores input) between wall seconds A
and B, and SIGUSR1 toggles the same silence; --reboot-at S restarts time_boot_ms at 0 at peer time S; --refuse-arm N
answers the first N arm commands DENIED with a PreArm STATUSTEXT.

Events go to stdout as JSON lines; on SIGTERM a summary line {"summary": ...}.
"""
from __future__ import annotations

import argparse
import json
import math
import select
import signal
import socket
import sys
import time

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

ROVER_MANUAL, ROVER_HOLD, ROVER_GUIDED = 0, 4, 15


def log(**fields):
    print(json.dumps(fields), flush=True)


class Peer:
    def __init__(self, args):
        self.args = args
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", args.port))
        self.sock.setblocking(False)
        self.peers: set[tuple[str, int]] = set()
        self.mav = mavlink2.MAVLink(self, srcSystem=args.sysid, srcComponent=1)
        self.mode = args.start_mode
        self.armed = False
        self.arm_refusals_left = args.refuse_arm
        self.t_ms = 0
        self.boot_offset_ms = 0
        self.rebooted = False
        self.n = self.e = self.yaw = 0.0
        self.yaw_rate = 0.0
        self.vn = self.ve = 0.0
        self.steer = 0.0
        self.throttle = 0.0
        self.cmd_vel = (0.0, 0.0)
        self.counts: dict[str, int] = {}
        self.intervals_us: dict[int, int] = {}      # SET_MESSAGE_INTERVAL asked, by message id
        self.commands = 0
        self.first_companion_hb = None
        self.start_wall = time.monotonic()
        self.running = True
        self.muted = False          # toggled by SIGUSR1

    # pymavlink "file"
    def write(self, buf):
        for p in self.peers:
            try:
                self.sock.sendto(buf, p)
            except OSError:
                pass

    def silent(self) -> bool:
        if self.muted:
            return True
        if not self.args.silent:
            return False
        a, b = (float(x) for x in self.args.silent.split(":"))
        w = time.monotonic() - self.start_wall
        return a <= w < b

    def boot_ms(self) -> int:
        return self.t_ms - self.boot_offset_ms

    # ------------------------------------------------------------ receive
    def drain(self) -> bool:
        got_command = False
        while True:
            try:
                data, addr = self.sock.recvfrom(65535)
            except (BlockingIOError, InterruptedError):
                return got_command
            if self.silent():
                continue
            self.peers.add(addr)
            for msg in self.mav.parse_buffer(data) or []:
                got_command |= self.handle(msg)

    def handle(self, msg) -> bool:
        kind = msg.get_type()
        self.counts[kind] = self.counts.get(kind, 0) + 1
        if kind == "HEARTBEAT" and msg.get_srcComponent() == 191 and self.first_companion_hb is None:
            self.first_companion_hb = dict(type=msg.type, autopilot=msg.autopilot,
                                           sysid=msg.get_srcSystem(), compid=msg.get_srcComponent(),
                                           mavlink2=msg.get_msgbuf()[0] == 0xFD)
            log(event="companion_heartbeat", **self.first_companion_hb)
        if kind == "COMMAND_LONG":
            self.command_long(msg)
        elif kind == "SET_MODE":
            self.mode = msg.custom_mode
        elif kind == "RC_CHANNELS_OVERRIDE" and msg.get_srcComponent() == 191:
            self.commands += 1
            if self.mode == ROVER_MANUAL and self.armed and msg.chan1_raw not in (0, 65535):
                self.steer = (msg.chan1_raw - 1500) / 400.0
                self.throttle = (msg.chan3_raw - 1500) / 400.0
            else:
                self.steer = self.throttle = 0.0
            return True
        elif kind == "SET_POSITION_TARGET_LOCAL_NED" and msg.get_srcComponent() == 191:
            self.commands += 1
            if self.mode == ROVER_GUIDED and self.armed:
                self.cmd_vel = (msg.vx, msg.vy)
            else:
                self.cmd_vel = (0.0, 0.0)
            return True
        return False

    def ack(self, command, result):
        self.mav.send(mavlink2.MAVLink_command_ack_message(command, result))

    def command_long(self, msg):
        c = msg.command
        if c == mavlink2.MAV_CMD_DO_SET_MODE:
            self.mode = int(msg.param2)
            log(event="mode", mode=self.mode)
            self.ack(c, 0)
        elif c == mavlink2.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1 and self.arm_refusals_left > 0:
                self.arm_refusals_left -= 1
                self.mav.send(mavlink2.MAVLink_statustext_message(
                    mavlink2.MAV_SEVERITY_CRITICAL, b"PreArm: Hardware safety switch"))
                self.ack(c, mavlink2.MAV_RESULT_DENIED)
                log(event="arm_refused")
                return
            self.armed = msg.param1 == 1
            log(event="armed", armed=self.armed)
            self.ack(c, 0)
        elif c == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.intervals_us[int(msg.param1)] = int(msg.param2)
            self.ack(c, 0)
        else:
            self.ack(c, mavlink2.MAV_RESULT_UNSUPPORTED)

    # ------------------------------------------------------------ kinematics and telemetry
    def integrate(self, dt):
        if self.mode == ROVER_GUIDED and self.armed:
            vn, ve = self.cmd_vel
            speed = math.hypot(vn, ve)
            if speed > 0.05:
                want = math.atan2(ve, vn)
                err = math.atan2(math.sin(want - self.yaw), math.cos(want - self.yaw))
                self.yaw_rate = max(-0.6, min(0.6, 1.5 * err))
            else:
                self.yaw_rate = 0.0
            surge = speed
        elif self.mode == ROVER_MANUAL and self.armed:
            self.yaw_rate = 0.6 * self.steer
            surge = 2.5 * self.throttle
        else:
            self.yaw_rate = 0.0
            surge = 0.0
        self.yaw = math.atan2(math.sin(self.yaw + self.yaw_rate * dt), math.cos(self.yaw + self.yaw_rate * dt))
        self.vn = surge * math.cos(self.yaw) + self.args.current_north
        self.ve = surge * math.sin(self.yaw) + self.args.current_east
        self.n += self.vn * dt
        self.e += self.ve * dt

    def send_heartbeat(self):
        base = mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | (mavlink2.MAV_MODE_FLAG_SAFETY_ARMED if self.armed else 0)
        self.mav.send(mavlink2.MAVLink_heartbeat_message(
            mavlink2.MAV_TYPE_SURFACE_BOAT, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA, base, self.mode,
            mavlink2.MAV_STATE_ACTIVE, 3))

    def send_telemetry(self):
        t = self.boot_ms()
        self.mav.send(mavlink2.MAVLink_attitude_message(t, 0.0, 0.0, self.yaw, 0.0, 0.0, self.yaw_rate))
        self.mav.send(mavlink2.MAVLink_local_position_ned_message(t, self.n, self.e, 0.0, self.vn, self.ve, 0.0))
        self.mav.send(mavlink2.MAVLink_system_time_message(0, t))

    def maybe_reboot(self):
        if self.args.reboot_at is not None and not self.rebooted and self.t_ms >= self.args.reboot_at * 1000:
            self.rebooted = True
            self.boot_offset_ms = self.t_ms
            self.mode, self.armed = self.args.start_mode, False
            log(event="reboot", at_ms=self.t_ms)

    # ------------------------------------------------------------ loops
    def run_realtime(self):
        step_ms = int(round(1000 / self.args.rate_hz))
        next_tel = 0
        next_hb = 0
        while self.running:
            self.t_ms = int((time.monotonic() - self.start_wall) * 1000 * self.args.speed)
            if self.args.duration and self.t_ms > self.args.duration * 1000:
                break
            self.maybe_reboot()
            self.drain()
            if self.t_ms >= next_tel:
                self.integrate(step_ms / 1000.0)
                if not self.silent() and self.peers:
                    self.send_telemetry()
                next_tel += step_ms
            if self.t_ms >= next_hb:
                if not self.silent() and self.peers:
                    self.send_heartbeat()
                next_hb += 1000
            select.select([self.sock], [], [], 0.002)

    def run_lockstep(self):
        while self.running and not self.peers:
            self.drain()
            select.select([self.sock], [], [], 0.05)
        step_ms = 100
        while self.running:
            self.maybe_reboot()
            if self.args.duration and self.t_ms > self.args.duration * 1000:
                break
            if self.boot_ms() % 1000 == 0:
                self.send_heartbeat()
            self.send_telemetry()
            deadline = time.monotonic() + self.args.step_timeout
            answered = False
            while not answered and time.monotonic() < deadline and self.running:
                answered = self.drain()
                if not answered:
                    select.select([self.sock], [], [], 0.01)
            self.integrate(step_ms / 1000.0)
            self.t_ms += step_ms

    def summary(self):
        return dict(counts=self.counts, commands=self.commands, t_ms=self.t_ms, mode=self.mode,
                    intervals_us={str(k): v for k, v in self.intervals_us.items()},
                    armed=self.armed, north_m=self.n, east_m=self.e, companion=self.first_companion_hb)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--port", type=int, required=True)
    ap.add_argument("--sysid", type=int, default=1)
    ap.add_argument("--rate-hz", type=float, default=20.0)
    ap.add_argument("--speed", type=float, default=1.0)
    ap.add_argument("--lockstep", action="store_true")
    ap.add_argument("--step-timeout", type=float, default=0.5)
    ap.add_argument("--start-mode", type=int, default=ROVER_HOLD)
    ap.add_argument("--refuse-arm", type=int, default=0)
    ap.add_argument("--silent", default=None, help="A:B wall seconds")
    ap.add_argument("--reboot-at", type=float, default=None, help="peer seconds")
    ap.add_argument("--current-north", type=float, default=0.0)
    ap.add_argument("--current-east", type=float, default=0.0)
    ap.add_argument("--duration", type=float, default=None, help="peer seconds, then exit")
    args = ap.parse_args()
    peer = Peer(args)

    def stop(*_):
        peer.running = False
    def toggle_mute(*_):
        peer.muted = not peer.muted
        log(event="muted" if peer.muted else "unmuted")
    signal.signal(signal.SIGUSR1, toggle_mute)
    signal.signal(signal.SIGTERM, stop)
    signal.signal(signal.SIGINT, stop)
    log(event="listening", port=args.port)
    try:
        peer.run_lockstep() if args.lockstep else peer.run_realtime()
    finally:
        log(summary=peer.summary())


if __name__ == "__main__":
    sys.exit(main())
