"""Helpers for the autopilot emulator tests: real pymavlink messages with a real
header (packed by one encoder, parsed by another), and a still-water truth."""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from hil_sim.autopilot.params import ParamTable, default_params_path
from hil_sim.autopilot.protocol import AutopilotCore
from hil_sim.truth import VehicleTruth

HOME = (47.3977, 8.5456, 400.0)
DT = 0.02
TYPE_MASK_VELOCITY = 0x0DE7   # Rover docs "Use Velocity"
TYPE_MASK_VELOCITY_VZ = 0x0DC7
TYPE_MASK_YAW = 0x09FF
TYPE_MASK_YAW_RATE = 0x05FF


def wire(msg, src_sys: int = 1, src_comp: int = 191):
    """Pack `msg` as (src_sys, src_comp) would and parse it back: a received message."""
    enc = mav.MAVLink(None, srcSystem=src_sys, srcComponent=src_comp)
    buf = msg.pack(enc)
    dec = mav.MAVLink(None)
    out = dec.parse_buffer(buf)
    assert out and len(out) == 1
    return out[0]


def still_truth(t: float = 0.0, north: float = 0.0, east: float = 0.0, heading: float = 0.0,
                speed: float = 0.0, yaw_rate: float = 0.0) -> VehicleTruth:
    return VehicleTruth(time_s=t, north_m=north, east_m=east, heading_rad=heading, surge_mps=speed,
                        sway_mps=0.0, yaw_rate_radps=yaw_rate,
                        vel_north_mps=speed * math.cos(heading), vel_east_mps=speed * math.sin(heading),
                        accel_body_x_mps2=0.0, accel_body_y_mps2=0.0)


def make_core(sysid: int = 1, gps: bool = True, seed: int = 0, **param_overrides) -> AutopilotCore:
    p = ParamTable()
    p.load_file(default_params_path())
    p.set("SYSID_THISMAV", sysid)
    p.set("SYSID_MYGCS", sysid)
    p.set("SIM_GPS_DISABLE", 0 if gps else 1)
    for k, v in param_overrides.items():
        p.set(k, v)
    return AutopilotCore(p, *HOME, seed=seed)


class Runner:
    """Drives an AutopilotCore at 50 Hz against a fixed or callable truth. Every
    message the core emits is packed and parsed again, as a client would see it."""

    def __init__(self, core: AutopilotCore, truth=None) -> None:
        self.core = core
        self._enc = mav.MAVLink(None, srcSystem=core.sysid, srcComponent=1)
        self._dec = mav.MAVLink(None)
        self.t = 0.0
        self.truth = truth or (lambda t: still_truth(t))
        self.sent: list = []     # everything the core emitted
        self.pwm = [0] * 16

    def run(self, seconds: float) -> list[int]:
        n = int(round(seconds / DT))
        for _ in range(n):
            tr = self.truth(self.t)
            self.pwm = self.core.update(self.t, DT, tr)
            self.sent.extend(self._wire_out(self.core.due_telemetry(self.t, tr)))
            self.t = round(self.t + DT, 9)
        return self.pwm

    def send(self, msg, src_sys: int = 1, src_comp: int = 191) -> list:
        self.core.handle_message(wire(msg, src_sys, src_comp), self.t)
        out = self._wire_out(self.core.take_outbox())
        self.sent.extend(out)
        return out

    def _wire_out(self, msgs: list) -> list:
        out = []
        for m in msgs:
            parsed = self._dec.parse_buffer(m.pack(self._enc))
            assert parsed and len(parsed) == 1
            out.append(parsed[0])
        return out

    def command(self, command: int, *params: float, src_sys: int = 1, target: int = 1) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        out = self.send(mav.MAVLink_command_long_message(target, 1, command, 0, *p), src_sys)
        acks = [m for m in out if m.get_type() == "COMMAND_ACK" and m.command == command]
        assert acks, f"no COMMAND_ACK for command {command}"
        return acks[-1].result

    def set_mode(self, mode: int) -> int:
        return self.command(mav.MAV_CMD_DO_SET_MODE, mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, mode)

    def arm(self, force: bool = False) -> int:
        return self.command(mav.MAV_CMD_COMPONENT_ARM_DISARM, 1, 2989 if force else 0)

    def texts(self) -> list[str]:
        return [m.text for m in self.sent if m.get_type() == "STATUSTEXT"]

    def of_type(self, name: str) -> list:
        return [m for m in self.sent if m.get_type() == name]


def spt_velocity(vn: float, ve: float, type_mask: int = TYPE_MASK_VELOCITY, frame: int = 1,
                 target: int = 1, yaw: float = 0.0, yaw_rate: float = 0.0):
    return mav.MAVLink_set_position_target_local_ned_message(
        0, target, 1, frame, type_mask, 0.0, 0.0, 0.0, vn, ve, 0.0, 0.0, 0.0, 0.0, yaw, yaw_rate)


def rc_override(ch1: int = 65535, ch3: int = 65535, target: int = 1):
    chans = [65535] * 8 + [0] * 10
    chans[0], chans[2] = ch1, ch3
    return mav.MAVLink_rc_channels_override_message(target, 1, *chans)
