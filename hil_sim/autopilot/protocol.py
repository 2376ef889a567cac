"""MAVLink side of the emulated autopilot: turns received messages into vehicle
actions and replies, and says which telemetry is due (the messages themselves are
built in telemetry.py). Pure: takes decoded pymavlink messages and sim time, returns
pymavlink message objects (the shell packs and sends them).

ArduPilot sources followed: libraries/GCS_MAVLink/GCS_Common.cpp (heartbeat,
commands, params, streams, RC override, MANUAL_CONTROL, SET_MODE, TIMESYNC),
Rover/GCS_Mavlink.cpp (SET_POSITION_TARGET_LOCAL_NED, SET_ATTITUDE_TARGET),
Rover/defines.h (type-mask bits).
"""
from __future__ import annotations

import math

from pymavlink.dialects.v20 import ardupilotmega as mav

from onboard.angles import wrap_pi
from onboard.link.message_checks import non_finite_field

from ..truth import VehicleTruth
from . import streams as S
from . import telemetry
from .extnav_intake import handle_vision_position_estimate, set_origin
from .mode_numbers import ModeNumber
from .params import ParamTable, ParamType
from .rc import manual_control_to_pwm
from .vehicle import FORCE_ARM_MAGIC, Vehicle

COMPANION_COMPID = 191
AUTOPILOT_COMPID = 1

# Rover/defines.h: Rover's own (x/y only) SET_POSITION_TARGET mask groups
POS_IGNORE = (1 << 0) | (1 << 1)
VEL_IGNORE = (1 << 3) | (1 << 4)
ACC_IGNORE = (1 << 6) | (1 << 7)
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11
ATT_YAW_RATE_IGNORE = 1 << 2
ATT_THROTTLE_IGNORE = 1 << 6

FRAME_LOCAL_NED = 1
FRAME_LOCAL_OFFSET_NED = 7
FRAME_BODY_NED = 8
FRAME_BODY_OFFSET_NED = 9

def _text_bytes(text: str, length: int) -> bytes:
    return text.encode("ascii", "replace")[:length]


COMMAND_MESSAGES = frozenset({"RC_CHANNELS_OVERRIDE", "MANUAL_CONTROL", "SET_POSITION_TARGET_LOCAL_NED",
                              "SET_POSITION_TARGET_GLOBAL_INT", "SET_ATTITUDE_TARGET"})
# Messages whose float fields become targets or measurements, and which of their
# fields the vehicle uses (None: every float field): one that carries a NaN or an
# infinity there is dropped whole, so no such value reaches a controller or a motor.
# (A pose estimate's attitude and covariance may be NaN: MAVLink's "unknown".)
FINITE_FIELDS: dict[str, tuple[str, ...] | None] = {
    "SET_POSITION_TARGET_LOCAL_NED": None, "SET_POSITION_TARGET_GLOBAL_INT": None,
    "SET_ATTITUDE_TARGET": None, "VISION_POSITION_ESTIMATE": ("x", "y"),
}
INT32_MAX = 2**31 - 1
# ArduPilot schedules streams in whole milliseconds: a shorter interval is 1 ms
MIN_INTERVAL_US = 1000.0


def int_param(value: float, low: int, high: int) -> int | None:
    """A COMMAND_LONG float parameter that carries an integer (a mode, a message id, an
    interval in us), or None when it is not a finite number in [low, high]: ArduPilot
    casts these to integers, which for NaN or infinity is undefined, so they are refused."""
    if not math.isfinite(value) or not low <= value <= high:
        return None
    return int(value)


class AutopilotCore:
    """One emulated autopilot: vehicle + MAVLink protocol, no I/O."""

    def __init__(self, params: ParamTable, home_lat_deg: float, home_lon_deg: float,
                 home_alt_m: float, seed: int = 0) -> None:
        self.params = params
        self.home_lat_deg = home_lat_deg
        self.home_lon_deg = home_lon_deg
        self.home_alt_m = home_alt_m
        self.vehicle = Vehicle(params, seed=seed)
        # identity is read at boot, like ArduPilot (SYSID_THISMAV needs a reboot)
        self.sysid = params.get_int("SYSID_THISMAV")
        self.compid = AUTOPILOT_COMPID
        self.streams = S.StreamScheduler(params)
        self.outbox: list[mav.MAVLink_message] = []
        self.param_queue: list[int] = []
        self.companion_message_count = 0
        # control commands from the companion: what a lockstep step waits for (a
        # boat may send other things, stream requests say, at any moment)
        self.companion_command_count = 0
        self.now_s = 0.0
        self.home_sent = False

    # ================================================================ inbound
    def handle_message(self, msg: mav.MAVLink_message, now_s: float) -> None:
        self.now_s = max(self.now_s, now_s)
        if msg.get_srcComponent() == COMPANION_COMPID:
            self.companion_message_count += 1
            if msg.get_type() in COMMAND_MESSAGES:
                self.companion_command_count += 1
        if msg.get_type() == "BAD_DATA":
            return
        if not self._addressed_to_us(msg):
            return
        kind = msg.get_type()
        if kind in FINITE_FIELDS and non_finite_field(msg, FINITE_FIELDS[kind]) is not None:
            return
        handler = getattr(self, "_on_" + msg.get_type().lower(), None)
        if handler is not None:
            handler(msg)
        self._flush_vehicle_events()

    def _addressed_to_us(self, msg: mav.MAVLink_message) -> bool:
        """MAVLink routing (GCS_MAVLINK routing): process locally only broadcasts and
        messages for our system / component."""
        fields = msg.get_fieldnames()
        if "target_system" in fields:
            ts = msg.target_system
            if ts not in (0, self.sysid):
                return False
            if "target_component" in fields and msg.target_component not in (0, self.compid):
                return False
        return True

    def _from_gcs(self, msg: mav.MAVLink_message) -> bool:
        return msg.get_srcSystem() == self.params.get_int("SYSID_MYGCS")

    # --- heartbeat / RC
    def _on_heartbeat(self, msg) -> None:
        if self._from_gcs(msg):
            self.vehicle.gcs_last_seen_s = self.now_s

    def _on_rc_channels_override(self, msg) -> None:
        if not self._from_gcs(msg):
            return   # "Only accept control from our gcs"
        chans = [getattr(msg, f"chan{i}_raw") for i in range(1, 19)]
        self.vehicle.rc.apply_rc_override_message(chans, self.now_s)
        # an RC override counts as a GCS heartbeat for failsafe purposes
        self.vehicle.gcs_last_seen_s = self.now_s

    def _on_manual_control(self, msg) -> None:
        if msg.target != self.sysid:
            return
        if not self._from_gcs(msg):
            return
        v = self.vehicle
        for axis, rcmap in ((msg.y, "RCMAP_ROLL"), (msg.z, "RCMAP_THROTTLE")):
            ch = self.params.get_int(rcmap)
            pwm = manual_control_to_pwm(axis, self.params.get_int(f"RC{ch}_MIN"),
                                        self.params.get_int(f"RC{ch}_MAX"))
            v.rc.set_override(ch - 1, pwm, self.now_s)
        v.gcs_last_seen_s = self.now_s

    # --- TIMESYNC
    def _on_timesync(self, msg) -> None:
        """GCS_MAVLINK::handle_timesync: a request (tc1 = 0) is answered with ts1 as
        it came and tc1 our time at its receipt, in ns since boot; anything else is
        an answer to a request of our own, which the emulator never sends."""
        if msg.tc1 != 0:
            return
        self.outbox.append(mav.MAVLink_timesync_message(int(round(self.now_s * 1e9)), int(msg.ts1)))

    # --- modes
    def _on_set_mode(self, msg) -> None:
        result = self._set_mode_common(msg.base_mode, msg.custom_mode)
        # ArduPilot acks SET_MODE with a COMMAND_ACK whose command is the message id (11)
        self._ack(11, result, msg)

    def _set_mode_common(self, base_mode: int, custom_mode: int) -> int:
        if int(base_mode) & mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            if not self.vehicle.set_mode(int(custom_mode), "GCS"):
                return mav.MAV_RESULT_FAILED
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_DENIED

    # --- guided targets
    def _on_set_position_target_local_ned(self, msg) -> None:
        v = self.vehicle
        if v.mode != ModeNumber.GUIDED:
            return
        if not v.origin_set:
            return   # need EKF origin
        frame = msg.coordinate_frame
        if frame not in (FRAME_LOCAL_NED, FRAME_LOCAL_OFFSET_NED, FRAME_BODY_NED, FRAME_BODY_OFFSET_NED):
            return
        tm = msg.type_mask
        pos_ignore = bool(tm & POS_IGNORE)
        vel_ignore = bool(tm & VEL_IGNORE)
        acc_ignore = bool(tm & ACC_IGNORE)
        yaw_ignore = bool(tm & YAW_IGNORE)
        yaw_rate_ignore = bool(tm & YAW_RATE_IGNORE)
        est = v.est
        yaw = est.yaw_rad if est is not None else 0.0
        body = frame in (FRAME_BODY_NED, FRAME_BODY_OFFSET_NED)

        target_n = target_e = None
        if not pos_ignore:
            if est is None or not est.has_position:
                cur_n = cur_e = 0.0
            else:
                cur_n, cur_e = est.north_m, est.east_m
            if body:
                target_n = cur_n + msg.x * math.cos(yaw) - msg.y * math.sin(yaw)
                target_e = cur_e + msg.x * math.sin(yaw) + msg.y * math.cos(yaw)
            elif frame == FRAME_LOCAL_OFFSET_NED:
                target_n, target_e = cur_n + msg.x, cur_e + msg.y
            else:
                target_n, target_e = msg.x, msg.y   # offset from the EKF origin

        target_speed = 0.0
        target_yaw = 0.0
        if not vel_ignore:
            speed_max = v.speed_default()
            target_speed = max(-speed_max, min(speed_max, math.hypot(msg.vx, msg.vy)))
            target_yaw = math.atan2(msg.vy, msg.vx)
            if body:
                target_yaw = wrap_pi(target_yaw + yaw)
        if not yaw_ignore:
            target_yaw = msg.yaw
            if body:
                target_yaw = wrap_pi(target_yaw + yaw)
        target_rate = 0.0 if yaw_rate_ignore else msg.yaw_rate
        speed_dir = 1.0
        if not vel_ignore and (not yaw_ignore or not yaw_rate_ignore) and msg.vx < 0:
            speed_dir = -1.0

        if not pos_ignore:
            v.guided_set_location(target_n, target_e)
        elif not vel_ignore and acc_ignore and yaw_ignore and yaw_rate_ignore:
            v.guided_set_heading_and_speed(target_yaw, speed_dir * target_speed)
        elif not vel_ignore and acc_ignore and yaw_ignore and not yaw_rate_ignore:
            v.guided_set_turn_rate_and_speed(target_rate, speed_dir * target_speed)
        elif not vel_ignore and acc_ignore and not yaw_ignore and yaw_rate_ignore:
            v.guided_set_heading_and_speed(target_yaw, speed_dir * target_speed)
        elif vel_ignore and acc_ignore and not yaw_ignore and yaw_rate_ignore:
            v.guided_set_heading_and_speed(target_yaw, 0.0)
        elif vel_ignore and acc_ignore and yaw_ignore and not yaw_rate_ignore:
            v.guided_set_turn_rate_and_speed(target_rate, 0.0)
        # any other combination is silently ignored, as in Rover

    def _on_set_attitude_target(self, msg) -> None:
        v = self.vehicle
        if v.mode != ModeNumber.GUIDED:
            return
        if msg.type_mask & ATT_THROTTLE_IGNORE:
            return
        thrust = max(-1.0, min(1.0, msg.thrust))
        target_speed = v.speed_default() * thrust
        if msg.type_mask & ATT_YAW_RATE_IGNORE:
            q0, q1, q2, q3 = msg.q
            yaw = math.atan2(2.0 * (q0 * q3 + q1 * q2), 1.0 - 2.0 * (q2 * q2 + q3 * q3))
            v.guided_set_heading_and_speed(yaw, target_speed)
        else:
            v.guided_set_turn_rate_and_speed(msg.body_yaw_rate, target_speed)

    # --- ExternalNav and the EKF origin
    def _on_vision_position_estimate(self, msg) -> None:
        handle_vision_position_estimate(self.vehicle, int(msg.usec), float(msg.x), float(msg.y),
                                        list(msg.covariance), self.now_s)

    def _on_set_gps_global_origin(self, msg) -> None:
        # GCS_MAVLINK::handle_set_gps_global_origin: a bad location is dropped silently
        if not (abs(msg.latitude) <= 900_000_000 and abs(msg.longitude) <= 1_800_000_000):
            return
        if set_origin(self.vehicle):
            self.home_lat_deg = msg.latitude * 1e-7
            self.home_lon_deg = msg.longitude * 1e-7
            self.home_alt_m = msg.altitude * 1e-3
            self.outbox.append(mav.MAVLink_gps_global_origin_message(
                int(msg.latitude), int(msg.longitude), int(msg.altitude), telemetry.time_usec(self)))

    # --- commands
    def _on_command_long(self, msg) -> None:
        p = [msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7]
        result = self._command(msg.command, p, msg)
        self._ack(msg.command, result, msg)

    def _on_command_int(self, msg) -> None:
        p = [msg.param1, msg.param2, msg.param3, msg.param4, float(msg.x), float(msg.y), msg.z]
        result = self._command(msg.command, p, msg)
        self._ack(msg.command, result, msg)

    def _ack(self, command: int, result: int, msg) -> None:
        self.outbox.append(mav.MAVLink_command_ack_message(
            command, result, 0, 0, msg.get_srcSystem(), msg.get_srcComponent()))

    def _command(self, command: int, p: list[float], msg) -> int:
        v = self.vehicle
        if command == mav.MAV_CMD_COMPONENT_ARM_DISARM:
            if p[0] == 1.0:
                if v.armed:
                    return mav.MAV_RESULT_ACCEPTED
                return mav.MAV_RESULT_ACCEPTED if v.arm(do_checks=p[1] != FORCE_ARM_MAGIC) \
                    else mav.MAV_RESULT_FAILED
            if p[0] == 0.0:
                if not v.armed:
                    return mav.MAV_RESULT_ACCEPTED
                return mav.MAV_RESULT_ACCEPTED if v.disarm() else mav.MAV_RESULT_FAILED
            return mav.MAV_RESULT_UNSUPPORTED
        if command == mav.MAV_CMD_DO_SET_MODE:
            base_mode, custom_mode = int_param(p[0], 0, 255), int_param(p[1], 0, INT32_MAX)
            if base_mode is None or custom_mode is None:
                return mav.MAV_RESULT_DENIED
            return self._set_mode_common(base_mode, custom_mode)
        if command == mav.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return mav.MAV_RESULT_ACCEPTED if v.set_mode(ModeNumber.RTL) else mav.MAV_RESULT_FAILED
        if command == mav.MAV_CMD_SET_MESSAGE_INTERVAL:
            msg_id = int_param(p[0], 0, 0xFFFFFF)
            if msg_id is None or not math.isfinite(p[1]):
                return mav.MAV_RESULT_DENIED
            return self._set_message_interval(msg_id, p[1])
        if command == mav.MAV_CMD_GET_MESSAGE_INTERVAL:
            msg_id = int_param(p[0], 0, 0xFFFFFF)
            if msg_id is None:
                return mav.MAV_RESULT_DENIED
            interval = self.streams.interval_s.get(msg_id)
            us = -1 if interval is None else int(round(interval * 1e6))
            self.outbox.append(mav.MAVLink_message_interval_message(msg_id, us))
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_REQUEST_MESSAGE:
            msg_id = int_param(p[0], 0, 0xFFFFFF)
            if msg_id is None:
                return mav.MAV_RESULT_DENIED
            if msg_id == 22:   # PARAM_VALUE by index (param2)
                index = int_param(p[1], 0, 0xFFFF)
                if index is None:
                    return mav.MAV_RESULT_DENIED
                self._send_param(index)
                return mav.MAV_RESULT_ACCEPTED
            out = telemetry.build(self, msg_id) if msg_id in S.SENDABLE else None
            if out is None:
                return mav.MAV_RESULT_FAILED
            self.outbox.append(out)
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            if p[0] == 1.0:
                self.outbox.append(telemetry.autopilot_version(self))
            return mav.MAV_RESULT_ACCEPTED
        if command == mav.MAV_CMD_GET_HOME_POSITION:
            home = telemetry.home_position(self)
            if home is None:
                return mav.MAV_RESULT_FAILED
            self.outbox.append(home)
            return mav.MAV_RESULT_ACCEPTED
        return mav.MAV_RESULT_UNSUPPORTED

    def _set_message_interval(self, msg_id: int, interval_us: float) -> int:
        if msg_id not in S.SENDABLE:
            return mav.MAV_RESULT_FAILED
        if interval_us < 0:
            interval = None           # -1: stop sending
        elif interval_us == 0:
            interval = self.streams.default_interval_s(msg_id, self.params)
        elif interval_us > INT32_MAX:
            return mav.MAV_RESULT_DENIED   # beyond the int32 ArduPilot stores it in
        else:
            interval = max(interval_us, MIN_INTERVAL_US) * 1e-6
        self.streams.set_interval(msg_id, interval, self.now_s)
        return mav.MAV_RESULT_ACCEPTED

    def _on_request_data_stream(self, msg) -> None:
        if msg.start_stop == 0:
            rate = 0.0
        elif msg.start_stop == 1:
            rate = float(msg.req_message_rate)
        else:
            return
        if msg.req_stream_id == S.MAV_DATA_STREAM_ALL:
            for name in S.STREAM_GROUPS:
                self.streams.set_stream_rate(name, rate, self.now_s)
        elif msg.req_stream_id in S.DATA_STREAM_IDS:
            self.streams.set_stream_rate(S.DATA_STREAM_IDS[msg.req_stream_id], rate, self.now_s)

    # --- parameters
    def _on_param_request_list(self, msg) -> None:
        self.param_queue = list(range(len(self.params)))

    def _on_param_request_read(self, msg) -> None:
        if msg.param_index >= 0:
            self._send_param(msg.param_index)
            return
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        name = name.rstrip("\x00")
        if name in self.params:
            self._send_param(self.params.index_of(name))
        # unknown name or index: no reply (the GCS times out)

    def _on_param_set(self, msg) -> None:
        # GCS_Param.cpp handle_param_set: a name AP_Param::find does not know is
        # dropped without a reply
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
        name = name.rstrip("\x00")
        if name not in self.params:
            return
        value = float(msg.param_value)
        if math.isnan(value) or math.isinf(value):
            return
        self.params.set(name, value)
        # AP_Param::set_and_notify: the new value goes out with index -1, which the
        # uint16 param_index field carries as 65535
        self._send_param(self.params.index_of(name), reported_index=0xFFFF)

    def _send_param(self, index: int, reported_index: int | None = None) -> None:
        name = self.params.name_at(index)
        if name is None:
            return
        self.outbox.append(mav.MAVLink_param_value_message(
            _text_bytes(name, 16), float(self.params.get(name)), int(self.params.type_of(name)),
            len(self.params), index if reported_index is None else reported_index))

    # ================================================================ vehicle
    def update(self, now_s: float, dt_s: float, truth: VehicleTruth) -> list[int]:
        self.now_s = max(self.now_s, now_s)
        pwm = self.vehicle.update(now_s, dt_s, truth)
        self._flush_vehicle_events()
        return pwm

    def _flush_vehicle_events(self) -> None:
        v = self.vehicle
        for t in v.texts:
            self.outbox.append(mav.MAVLink_statustext_message(t.severity, _text_bytes(t.text, 50)))
        v.texts.clear()
        if v.mode_changed:
            v.mode_changed = False
            self.outbox.append(telemetry.heartbeat(self))   # set_mode sends a heartbeat at once
        if v.home_set and not self.home_sent:
            self.home_sent = True
            home = telemetry.home_position(self)
            if home is not None:
                self.outbox.append(home)

    def take_outbox(self) -> list[mav.MAVLink_message]:
        out, self.outbox = self.outbox, []
        return out

    def due_telemetry(self, now_s: float, truth: VehicleTruth | None, max_params: int = 50
                      ) -> list[mav.MAVLink_message]:
        """Outbox plus the streams due at now_s plus a slice of a pending param list."""
        self.now_s = max(self.now_s, now_s)
        if self.vehicle.est is None and truth is not None:
            # telemetry before the first autopilot loop: sample the sensors once
            self.vehicle.sample_estimate(truth, now_s)
        out = self.take_outbox()
        for msg_id in self.streams.due(now_s):
            m = telemetry.build(self, msg_id)
            if m is not None:
                out.append(m)
        for _ in range(min(max_params, len(self.param_queue))):
            index = self.param_queue.pop(0)
            self._send_param(index)
        out.extend(self.take_outbox())
        return out

    # convenience for tests and logs
    def param_type(self, name: str) -> ParamType:
        return self.params.type_of(name)
