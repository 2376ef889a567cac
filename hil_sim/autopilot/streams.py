"""Telemetry scheduling: ArduPilot's stream groups (SRn_* rates, REQUEST_DATA_STREAM)
and per-message intervals (MAV_CMD_SET_MESSAGE_INTERVAL), in sim time.

Groups and their members follow Rover/GCS_Mavlink.cpp (STREAM_*_msgs), restricted to
the messages this emulator produces.
"""
from __future__ import annotations

import math

from .params import ParamTable

# MAVLink message ids
HEARTBEAT = 0
SYS_STATUS = 1
SYSTEM_TIME = 2
GPS_RAW_INT = 24
SCALED_IMU = 26
RAW_IMU = 27
ATTITUDE = 30
LOCAL_POSITION_NED = 32
GLOBAL_POSITION_INT = 33
SERVO_OUTPUT_RAW = 36
RC_CHANNELS = 65
VFR_HUD = 74
AUTOPILOT_VERSION = 148
HOME_POSITION = 242

# stream name (SR0_<name>) -> members, in Rover's order
STREAM_GROUPS: dict[str, tuple[int, ...]] = {
    "RAW_SENS": (RAW_IMU,),
    "EXT_STAT": (SYS_STATUS, GPS_RAW_INT),
    "RC_CHAN": (SERVO_OUTPUT_RAW, RC_CHANNELS),
    "RAW_CTRL": (),
    "POSITION": (GLOBAL_POSITION_INT, LOCAL_POSITION_NED),
    "EXTRA1": (ATTITUDE,),
    "EXTRA2": (VFR_HUD,),
    "EXTRA3": (SYSTEM_TIME,),
}

# MAV_DATA_STREAM id -> stream name (GCS_MAVLINK::handle_request_data_stream)
DATA_STREAM_IDS = {
    1: "RAW_SENS",    # MAV_DATA_STREAM_RAW_SENSORS
    2: "EXT_STAT",    # MAV_DATA_STREAM_EXTENDED_STATUS
    3: "RC_CHAN",     # MAV_DATA_STREAM_RC_CHANNELS
    4: "RAW_CTRL",    # MAV_DATA_STREAM_RAW_CONTROLLER
    6: "POSITION",    # MAV_DATA_STREAM_POSITION
    10: "EXTRA1",
    11: "EXTRA2",
    12: "EXTRA3",
}
MAV_DATA_STREAM_ALL = 0

# every message the emulator can send (for SET_MESSAGE_INTERVAL / REQUEST_MESSAGE)
SENDABLE = {HEARTBEAT, SYS_STATUS, SYSTEM_TIME, GPS_RAW_INT, SCALED_IMU, RAW_IMU, ATTITUDE,
            LOCAL_POSITION_NED, GLOBAL_POSITION_INT, SERVO_OUTPUT_RAW, RC_CHANNELS, VFR_HUD,
            AUTOPILOT_VERSION, HOME_POSITION}


def _group_of(msg_id: int) -> str | None:
    for name, members in STREAM_GROUPS.items():
        if msg_id in members:
            return name
    return None


class StreamScheduler:
    """Interval per message id (seconds; None = not sent) and the next due time."""

    def __init__(self, params: ParamTable) -> None:
        self.interval_s: dict[int, float | None] = {m: None for m in SENDABLE}
        self.next_due_s: dict[int, float] = {}
        self.stream_rate_hz: dict[str, float] = {}
        self.interval_s[HEARTBEAT] = 1.0
        self._earliest_due_s = -math.inf     # no stream due before this: due() returns at once
        for name in STREAM_GROUPS:
            self.set_stream_rate(name, params.get(f"SR0_{name}"), now_s=0.0)

    def default_interval_s(self, msg_id: int, params: ParamTable) -> float | None:
        """What MAV_CMD_SET_MESSAGE_INTERVAL with interval 0 ('default') restores."""
        if msg_id == HEARTBEAT:
            return 1.0
        group = _group_of(msg_id)
        if group is None:
            return None
        rate = params.get(f"SR0_{group}")
        return 1.0 / rate if rate > 0 else None

    def set_stream_rate(self, name: str, rate_hz: float, now_s: float) -> None:
        self.stream_rate_hz[name] = rate_hz
        for msg_id in STREAM_GROUPS[name]:
            self.set_interval(msg_id, (1.0 / rate_hz) if rate_hz > 0 else None, now_s)

    def set_interval(self, msg_id: int, interval_s: float | None, now_s: float) -> None:
        if interval_s is not None and not (math.isfinite(interval_s) and interval_s > 0.0):
            raise ValueError(f"stream interval must be a positive number of seconds, got {interval_s!r}")
        self.interval_s[msg_id] = interval_s
        if interval_s is not None:
            self.next_due_s[msg_id] = now_s
            self._earliest_due_s = min(self._earliest_due_s, now_s)
        else:
            self.next_due_s.pop(msg_id, None)

    def due(self, now_s: float) -> list[int]:
        """Message ids due at now_s, advancing their schedule (no drift, no catch-up bursts).

        After the first send a stream falls on the multiples of its interval
        (a 20 Hz stream at ..., 0.05, 0.10, 0.15 s), whenever it was requested, so
        every control-step boundary of the lockstep carries fresh telemetry."""
        # Called for every boat at every 50 Hz substep, and most of them nothing is due.
        if now_s + 1e-9 < self._earliest_due_s:
            return []
        out: list[int] = []
        earliest = math.inf
        for msg_id, interval in self.interval_s.items():
            if interval is None:
                continue
            nxt = self.next_due_s.get(msg_id, now_s)
            if now_s + 1e-9 >= nxt:
                out.append(msg_id)
                nxt = self.next_due_s[msg_id] = (math.floor(now_s / interval + 1e-6) + 1) * interval
            earliest = min(earliest, nxt)
        self._earliest_due_s = earliest
        return out
