"""The messages the boat process sends its autopilot, one encoder each.

What to send and when is the control policy's (onboard/link/autopilot_client.py);
this module only says how each request is written in MAVLink for ArduPilot
Rover: the tick's command (RC_CHANNELS_OVERRIDE or a SET_POSITION_TARGET_LOCAL_NED
velocity), mode and arming, the companion's heartbeat, TIMESYNC requests and the
telemetry streams (SET_MESSAGE_INTERVAL, or the older REQUEST_DATA_STREAM groups).
"""
from __future__ import annotations

import time
from typing import Callable, Iterable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.control.output import Command, RcOverrideCommand, VelocityCommand
from onboard.link.config import AutopilotConfig
from onboard.link.mavlink_connection import MavlinkConnection

# Streams the boat asks for: those its control tick reads at autopilot.stream_rate_hz,
# the others at autopilot.monitor_rate_hz (SYSTEM_TIME and SYS_STATUS at 1 Hz).
STREAMS = (
    mavlink2.MAVLINK_MSG_ID_ATTITUDE,
    mavlink2.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink2.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    mavlink2.MAVLINK_MSG_ID_RAW_IMU,
    mavlink2.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
)
SLOW_STREAMS = (mavlink2.MAVLINK_MSG_ID_SYSTEM_TIME, mavlink2.MAVLINK_MSG_ID_SYS_STATUS)
# REQUEST_DATA_STREAM groups covering the same messages (ArduPilot's SRx_ groups:
# EXTRA1 = ATTITUDE, POSITION = LOCAL/GLOBAL_POSITION, RAW_SENSORS = RAW_IMU,
# RC_CHANNELS = SERVO_OUTPUT_RAW, EXTRA3 = SYSTEM_TIME, EXTENDED_STATUS = SYS_STATUS).
LEGACY_STREAMS = (
    mavlink2.MAV_DATA_STREAM_EXTRA1, mavlink2.MAV_DATA_STREAM_POSITION,
    mavlink2.MAV_DATA_STREAM_RAW_SENSORS, mavlink2.MAV_DATA_STREAM_RC_CHANNELS,
    mavlink2.MAV_DATA_STREAM_EXTRA3, mavlink2.MAV_DATA_STREAM_EXTENDED_STATUS,
)

UINT16_IGNORE = 65535


class AutopilotCommands:
    """Encoders of what the boat asks of its autopilot (autopilot.system_id and
    component_id), sent on `conn`.

    `set_mode_legacy` (set by the client when the autopilot answers DO_SET_MODE
    with UNSUPPORTED) sends modes as the SET_MODE message instead;
    `heartbeat_sent_wall` is when the latest heartbeat left, in wall time."""

    def __init__(self, autopilot: AutopilotConfig, conn: MavlinkConnection,
                 wall_clock: Callable[[], float] = time.monotonic):
        self.ap = autopilot
        self.conn = conn
        self.wall = wall_clock
        self.set_mode_legacy = False
        self.heartbeat_sent_wall = float("-inf")

    def _command_long(self, command: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.conn.send(mavlink2.MAVLink_command_long_message(
            self.ap.system_id, self.ap.component_id, command, 0, *p))

    def send_timesync(self, ts1_ns: int) -> None:
        """A TIMESYNC request: tc1 = 0, ts1 = our time (ns)."""
        self.conn.send(mavlink2.MAVLink_timesync_message(0, ts1_ns))

    def send_heartbeat(self) -> None:
        self.heartbeat_sent_wall = self.wall()
        self.conn.send(mavlink2.MAVLink_heartbeat_message(
            mavlink2.MAV_TYPE_ONBOARD_CONTROLLER, mavlink2.MAV_AUTOPILOT_INVALID, 0, 0,
            mavlink2.MAV_STATE_ACTIVE, 3))

    def request_streams(self, fast: Iterable[str], extra_streams_hz: dict[int, float], *,
                        legacy: bool) -> None:
        """Every stream at its interval: the messages named in `fast` at the stream
        rate, the other STREAMS at the monitor rate, SLOW_STREAMS at 1 Hz, the extra
        ones at theirs; with `legacy`, the REQUEST_DATA_STREAM groups as well."""
        fast = set(fast)
        for msg_id in STREAMS:
            # What the control tick reads at the stream rate; the rest (logged, watched)
            # at the monitor rate: on a 10 Hz formation tick that is under two messages
            # a tick to parse instead of five.
            rate_hz = (self.ap.stream_rate_hz if mavlink2.mavlink_map[msg_id].msgname in fast
                       else min(self.ap.monitor_rate_hz, self.ap.stream_rate_hz))
            self._command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, int(round(1e6 / rate_hz)))
        for msg_id in SLOW_STREAMS:
            self._command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, 1_000_000)
        if legacy:
            self.send_legacy_stream_requests()
        for msg_id, rate_hz in extra_streams_hz.items():
            self._command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, int(round(1e6 / rate_hz)))

    def send_legacy_stream_requests(self) -> None:
        rate = max(1, int(round(self.ap.stream_rate_hz)))
        for stream in LEGACY_STREAMS:
            self.conn.send(mavlink2.MAVLink_request_data_stream_message(
                self.ap.system_id, self.ap.component_id, stream, rate, 1))

    def send_set_mode(self, custom_mode: int) -> None:
        if self.set_mode_legacy:
            self.conn.send(mavlink2.MAVLink_set_mode_message(
                self.ap.system_id, mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode))
        else:
            self._command_long(mavlink2.MAV_CMD_DO_SET_MODE,
                               mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, custom_mode)

    def send_arm(self, arm: bool) -> None:
        self._command_long(mavlink2.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if arm else 0.0)

    def send_command(self, cmd: Command, ap_time_ms: int) -> None:
        """The one command message of a control tick."""
        if isinstance(cmd, RcOverrideCommand):
            channels = [UINT16_IGNORE] * 8
            channels[cmd.steering_channel - 1] = 0 if cmd.released else cmd.steering_pwm_us
            channels[cmd.throttle_channel - 1] = 0 if cmd.released else cmd.throttle_pwm_us
            # Channels 9..18: 0 means "ignore" there (MAVLink RC_CHANNELS_OVERRIDE).
            self.conn.send(mavlink2.MAVLink_rc_channels_override_message(
                self.ap.system_id, self.ap.component_id, *channels, *([0] * 10)))
        elif isinstance(cmd, VelocityCommand):
            # type_mask 0x0DE7: use vx, vy, vz only; ignore position, acceleration, yaw, yaw rate.
            self.conn.send(mavlink2.MAVLink_set_position_target_local_ned_message(
                ap_time_ms & 0xFFFFFFFF, self.ap.system_id, self.ap.component_id,
                mavlink2.MAV_FRAME_LOCAL_NED, 0x0DE7, 0.0, 0.0, 0.0,
                cmd.vel_north_mps, cmd.vel_east_mps, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
        else:
            raise TypeError(f"not a command: {cmd!r}")
