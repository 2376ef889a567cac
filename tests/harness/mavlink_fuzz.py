"""Random and mutated MAVLink 2 frames for the fuzz tests, packed several to a UDP
datagram: random bytes, valid frames with a flipped byte (bad CRC), truncated,
with a wrong length (and, longer than the message, with a CRC that matches it), unknown message ids,
forged system ids, and well-formed frames with NaN and infinite fields.

`target` says who receives them and so which well-formed frames are fair game:
- "emulator": frames no autopilot may obey. RC_CHANNELS_OVERRIDE and
  MANUAL_CONTROL from systems other than its GCS (ArduPilot takes control only
  from SYSID_MYGCS), any command addressed to another system, and, from anyone
  including the companion, guided targets and COMMAND_LONGs whose fields are NaN
  or infinite. (A well-formed COMMAND_LONG with good values is obeyed from any
  sender by ArduPilot; signing is the answer to that, not parsing.)
- "boat": telemetry as from the boat's autopilot (its system and component) with
  NaN, infinite or impossible values, or stamped anywhere on the 32-bit clock
  (replayed or forward-dated), and anything from other systems.
"""
from __future__ import annotations

import math
import random
import struct
from typing import Iterator

from pymavlink.dialects.v20 import ardupilotmega as mav

NON_FINITE = (math.nan, math.inf, -math.inf)
KNOWN_IDS = frozenset(mav.mavlink_map)


def _crc(frame: bytes, crc_extra: int) -> int:
    crc = mav.x25crc(frame[1:])
    crc.accumulate(bytes([crc_extra]))
    return crc.crc


def _recrc(frame: bytearray, crc_extra: int) -> bytes:
    """A MAVLink 2 frame (unsigned) with its CRC made right for its header and payload."""
    body = bytes(frame[:10 + frame[1]])
    return body + struct.pack("<H", _crc(body, crc_extra))


class FrameMaker:
    def __init__(self, rng: random.Random, target: str, boat_sysid: int = 1):
        if target not in ("emulator", "boat"):
            raise ValueError(f"target must be 'emulator' or 'boat', got {target!r}")
        self.rng = rng
        self.target = target
        self.boat_sysid = boat_sysid
        self._encoders: dict[tuple[int, int], mav.MAVLink] = {}
        self.counts: dict[str, int] = {}
        self._pool: list[bytes] = []

    def _pack(self, msg, sysid: int, compid: int) -> bytes:
        enc = self._encoders.get((sysid, compid))
        if enc is None:
            enc = self._encoders[(sysid, compid)] = mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        return msg.pack(enc, force_mavlink1=False)

    def _other_sysid(self) -> int:
        sysid = self.rng.randint(1, 255)
        return sysid if sysid != self.boat_sysid else 255

    def _bad(self) -> float:
        return self.rng.choice(NON_FINITE)

    def _num(self) -> float:
        return self.rng.choice((0.0, 1.0, -1.0, 1e38, -1e38, self.rng.uniform(-1e4, 1e4))) \
            if self.rng.random() < 0.7 else self._bad()

    # ------------------------------------------------------------ well-formed frames
    def _emulator_frame(self) -> bytes:
        r, me = self.rng, self.boat_sysid
        pick = r.randrange(8)
        if pick == 0:
            chans = [r.randint(0, 65535) for _ in range(18)]
            return self._pack(mav.MAVLink_rc_channels_override_message(me, 1, *chans), self._other_sysid(), 191)
        if pick == 1:
            return self._pack(mav.MAVLink_manual_control_message(me, *(r.randint(-1000, 1000) for _ in range(4)), 0),
                              self._other_sysid(), r.randint(0, 255))
        if pick == 2:      # a command for another system: routing must drop it
            return self._pack(mav.MAVLink_command_long_message(
                self._other_sysid(), 1, r.choice((400, 176, 11, 511, 512, 20)), 0, 1.0, 1.0, 0, 0, 0, 0, 0),
                self._other_sysid(), 191)
        if pick == 3:      # the integer-parameter commands, with a NaN or infinity in them
            p = [r.choice((1.0, 30.0, 0.0)) for _ in range(7)]
            p[r.randrange(2)] = self._bad()
            cmd = r.choice((mav.MAV_CMD_DO_SET_MODE, mav.MAV_CMD_SET_MESSAGE_INTERVAL,
                            mav.MAV_CMD_GET_MESSAGE_INTERVAL, mav.MAV_CMD_REQUEST_MESSAGE))
            return self._pack(mav.MAVLink_command_long_message(me, 1, cmd, 0, *p),
                              r.choice((me, self._other_sysid())), 191)
        if pick == 4:      # guided targets with a non-finite field, from the companion itself
            f = [self._num() for _ in range(11)]
            f[r.randrange(11)] = self._bad()
            return self._pack(mav.MAVLink_set_position_target_local_ned_message(
                0, me, 1, 1, r.choice((0x0DE7, 0x09FF, 0x05FF, 0)), *f), me, 191)
        if pick == 5:
            q = [1.0, 0.0, 0.0, 0.0]
            values = [self._num() for _ in range(4)]
            values[r.randrange(4)] = self._bad()
            return self._pack(mav.MAVLink_set_attitude_target_message(0, me, 1, r.choice((0, 4, 0x40)), q, *values),
                              me, 191)
        if pick == 6:
            return self._pack(mav.MAVLink_param_set_message(me, 1, b"CRUISE_SPEED", self._bad(), 9), me, 191)
        return self._pack(mav.MAVLink_heartbeat_message(r.randint(0, 40), r.randint(0, 20), r.randint(0, 255),
                                                        r.randint(0, 20), r.randint(0, 8), 3),
                          self._other_sysid(), r.randint(0, 255))

    def _boat_frame(self) -> bytes:
        r, me = self.rng, self.boat_sysid
        pick = r.randrange(5)
        stamp = r.randint(0, 2**32 - 1)
        if pick == 0:      # the autopilot's ATTITUDE with a NaN, an infinity or an impossible rate
            values = [r.uniform(-3.0, 3.0) for _ in range(6)]
            values[r.choice((2, 5, r.randrange(6)))] = r.choice(NON_FINITE + (1e6, -400.0))
            return self._pack(mav.MAVLink_attitude_message(stamp, *values), me, 1)
        if pick == 1:
            values = [r.uniform(-50.0, 50.0) for _ in range(6)]
            values[r.randrange(6)] = r.choice(NON_FINITE + (1e9,))
            return self._pack(mav.MAVLink_local_position_ned_message(stamp, *values), me, 1)
        if pick == 2:      # well-formed, finite, stamped anywhere: replayed or forward-dated
            return self._pack(r.choice((
                mav.MAVLink_attitude_message(stamp, 0.0, 0.0, r.uniform(-3, 3), 0.0, 0.0, r.uniform(-1, 1)),
                mav.MAVLink_local_position_ned_message(stamp, r.uniform(-50, 50), r.uniform(-50, 50), 0.0,
                                                       0.0, 0.0, 0.0),
                mav.MAVLink_system_time_message(r.randint(0, 2**63), stamp))), me, 1)
        if pick == 3:      # other systems speaking as autopilots
            return self._pack(mav.MAVLink_attitude_message(stamp, 0.0, 0.0, self._num(), 0.0, 0.0, self._num()),
                              self._other_sysid(), r.randint(0, 255))
        return self._pack(mav.MAVLink_heartbeat_message(r.randint(0, 40), r.randint(0, 20), r.randint(0, 255),
                                                        r.randint(0, 20), r.randint(0, 8), 3),
                          self._other_sysid(), r.randint(0, 255))

    # Packing is most of the cost of a frame: well-formed frames come from a pool this
    # big, made once, and every broken one is a fresh mutation of one of them.
    POOL_SIZE = 4000

    def valid(self) -> bytes:
        if not self._pool:
            make = self._emulator_frame if self.target == "emulator" else self._boat_frame
            self._pool = [make() for _ in range(self.POOL_SIZE)]
        return self.rng.choice(self._pool)

    # ------------------------------------------------------------ broken frames
    def frame(self) -> bytes:
        """One fuzz frame (counted by kind in `counts`)."""
        r = self.rng
        roll = r.random()
        if roll < 0.15:
            n = r.randint(1, 280)
            kind, data = "random", r.getrandbits(8 * n).to_bytes(n, "little")
            if r.random() < 0.5:
                data = b"\xfd" + data
        elif roll < 0.45:
            kind, data = "valid", self.valid()
        else:
            frame = bytearray(self.valid())
            how = r.randrange(5)
            if how == 0:
                kind = "bad_crc"
                i = r.randrange(1, len(frame))
                frame[i] ^= 1 << r.randrange(8)
            elif how == 1:
                kind = "truncated"
                del frame[r.randrange(1, len(frame)):]
            elif how == 2:
                kind = "wrong_length"
                frame[1] = r.randint(0, 255)
            elif how == 3:
                # Longer than the message, with a CRC that fits: the parser must cope.
                # (A shorter payload with a good CRC is a real MAVLink 2 frame, its
                # missing tail read as zeros: a command to another system cut before
                # its target becomes a broadcast the autopilot rightly obeys.)
                kind = "wrong_length_good_crc"
                msgid = frame[7] | frame[8] << 8 | frame[9] << 16
                extra = mav.mavlink_map[msgid].crc_extra
                payload = frame[1]
                grow = r.randint(1, 255 - payload) if payload < 255 else 0
                frame = frame[:10 + payload] + bytearray(r.getrandbits(8 * grow).to_bytes(grow, "little"))
                frame[1] = payload + grow
                frame = bytearray(_recrc(frame, extra))
            else:
                kind = "unknown_id"
                msgid = r.choice([m for m in (r.randint(0, 2**24 - 1), r.randint(0, 400)) if m not in KNOWN_IDS]
                                 or [16777215])
                frame[7:10] = bytes((msgid & 0xFF, msgid >> 8 & 0xFF, msgid >> 16))
                frame = bytearray(_recrc(frame, r.randint(0, 255)))
            data = bytes(frame)
        self.counts[kind] = self.counts.get(kind, 0) + 1
        return data

    def datagrams(self, n_frames: int, per_datagram: int = 16, max_bytes: int = 1400) -> Iterator[tuple[bytes, int]]:
        """(datagram, frames in it) until n_frames frames have been made."""
        made = 0
        while made < n_frames:
            parts, size = [], 0
            while made < n_frames and len(parts) < per_datagram:
                f = self.frame()
                if parts and size + len(f) > max_bytes:
                    break
                parts.append(f)
                size += len(f)
                made += 1
            yield b"".join(parts), len(parts)
