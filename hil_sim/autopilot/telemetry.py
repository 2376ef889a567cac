"""The emulated autopilot's outbound telemetry: one builder per message it streams or
sends on request, each reading the autopilot's state (vehicle, parameters, home, sim
time) and returning a pymavlink message object, or None where ArduPilot sends
nothing. Pure: AutopilotCore (protocol.py) decides when a message is due and sends it.

ArduPilot sources followed: libraries/GCS_MAVLink/GCS_Common.cpp (the send_*
functions), Rover/GCS_Mavlink.cpp (base_mode, vehicle_system_status, frame_type,
capabilities).
"""
from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from pymavlink.dialects.v20 import ardupilotmega as mav

from . import streams as S
from .geo import ned_to_latlon
from .mode_numbers import HAS_MANUAL_INPUT, IS_AUTOPILOT_MODE, ModeNumber

if TYPE_CHECKING:
    from .protocol import AutopilotCore

# emulated firmware identity: ArduRover 4.5.7, official release
FW_MAJOR, FW_MINOR, FW_PATCH = 4, 5, 7
FIRMWARE_VERSION_TYPE_OFFICIAL = 255
# arbitrary but fixed UTC at boot for SYSTEM_TIME once GPS has a fix: 2025-01-01T00:00:00Z
GPS_EPOCH_AT_BOOT_US = 1735689600 * 1_000_000

MAG_FIELD_MGAUSS = (200.0, 0.0, 400.0)   # earth field in NED used for RAW_IMU mag (illustrative)


def time_boot_ms(core: AutopilotCore) -> int:
    return int(round(core.now_s * 1000.0)) & 0xFFFFFFFF


def time_usec(core: AutopilotCore) -> int:
    return int(round(core.now_s * 1e6))


def build(core: AutopilotCore, msg_id: int):
    """The message `msg_id` (one of streams.SENDABLE) as the autopilot would send it now."""
    return BUILDERS[msg_id](core)


def base_mode(core: AutopilotCore) -> int:
    v = core.vehicle
    bm = mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if v.mode in HAS_MANUAL_INPUT or core.params.get_int("STICK_MIXING") > 0:
        bm |= mav.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
    if v.mode in IS_AUTOPILOT_MODE:
        bm |= mav.MAV_MODE_FLAG_GUIDED_ENABLED
    if v.armed:
        bm |= mav.MAV_MODE_FLAG_SAFETY_ARMED
    return bm


def system_status(core: AutopilotCore) -> int:
    v = core.vehicle
    if v.failsafe.triggered != 0 or v.failsafe.ekf:
        return mav.MAV_STATE_CRITICAL
    if v.mode == ModeNumber.HOLD:
        return mav.MAV_STATE_STANDBY
    return mav.MAV_STATE_ACTIVE


def heartbeat(core: AutopilotCore):
    mav_type = mav.MAV_TYPE_SURFACE_BOAT if core.vehicle.is_boat() else mav.MAV_TYPE_GROUND_ROVER
    return mav.MAVLink_heartbeat_message(mav_type, mav.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                         base_mode(core), int(core.vehicle.mode),
                                         system_status(core), 3)


def sys_status(core: AutopilotCore):
    v = core.vehicle
    e = v.est
    gyro, acc, mag, gps = 1, 2, 4, 32
    rate_ctl, att, yawpos = 0x400, 0x800, 0x1000
    motors, ahrs, prearm = 0x8000, 0x200000, 0x10000000
    present = gyro | acc | mag | rate_ctl | att | yawpos | motors | ahrs | prearm
    if v.sensors.gps_enabled(core.params):
        present |= gps
    enabled = present
    health = gyro | acc | mag | rate_ctl | att | yawpos | motors
    if e is not None and e.gps_fix is not None:
        health |= gps
    if not v.failsafe.ekf:
        health |= ahrs
    return mav.MAVLink_sys_status_message(present, enabled, health, 0, 65535, -1, -1,
                                          0, 0, 0, 0, 0, 0)


def system_time(core: AutopilotCore):
    have_time = core.vehicle.utc_known   # UTC comes from the GPS
    unix_us = GPS_EPOCH_AT_BOOT_US + time_usec(core) if have_time else 0
    return mav.MAVLink_system_time_message(unix_us, time_boot_ms(core))


def _latlon_e7(core: AutopilotCore, north_m: float, east_m: float) -> tuple[int, int]:
    lat, lon = ned_to_latlon(core.home_lat_deg, core.home_lon_deg, north_m, east_m)
    return int(round(lat * 1e7)), int(round(lon * 1e7))


def gps_raw_int(core: AutopilotCore):
    e = core.vehicle.est
    fix = e.gps_fix if e is not None else None
    if fix is None:
        return mav.MAVLink_gps_raw_int_message(time_usec(core), mav.GPS_FIX_TYPE_NO_GPS, 0, 0, 0,
                                               65535, 65535, 0, 65535, 0, 0, 0, 0, 0, 0, 0)
    lat, lon = _latlon_e7(core, fix.north_m, fix.east_m)
    speed = math.hypot(fix.vel_north_mps, fix.vel_east_mps)
    cog_deg = math.degrees(math.atan2(fix.vel_east_mps, fix.vel_north_mps)) % 360.0
    alt_mm = int(round(core.home_alt_m * 1000))
    sd = max(core.params.get("SIM_GPS_NOISE"), 0.0)
    return mav.MAVLink_gps_raw_int_message(
        int(round(fix.time_s * 1e6)), mav.GPS_FIX_TYPE_3D_FIX, lat, lon, alt_mm, 121, 200,
        int(round(speed * 100)), int(round(cog_deg * 100)) % 36000,
        core.params.get_int("SIM_GPS_NUMSATS"), alt_mm, int(max(sd, 0.3) * 1000),
        int(max(sd, 0.3) * 1500), int(max(core.params.get("EMU_GPS_VNOISE"), 0.1) * 1000), 0, 0)


def _imu_values(core: AutopilotCore):
    e = core.vehicle.est
    if e is None:
        return (0, 0, 0, 0, 0, 0, 0, 0, 0)
    g = 9.80665
    ax, ay, az = (int(round(a * 1000.0 / g)) for a in e.accel_mps2)
    gx, gy, gz = (int(round(w * 1000.0)) for w in e.gyro_radps)
    # earth field rotated into the body by the heading (roll, pitch zero)
    c, s = math.cos(e.yaw_rad), math.sin(e.yaw_rad)
    fn, fe, fd = MAG_FIELD_MGAUSS
    mx, my = fn * c + fe * s, -fn * s + fe * c
    return (ax, ay, az, gx, gy, gz, int(round(mx)), int(round(my)), int(round(fd)))


def raw_imu(core: AutopilotCore):
    return mav.MAVLink_raw_imu_message(time_usec(core), *_imu_values(core), 0, 4500)


def scaled_imu(core: AutopilotCore):
    return mav.MAVLink_scaled_imu_message(time_boot_ms(core), *_imu_values(core), 4500)


def attitude(core: AutopilotCore):
    e = core.vehicle.est
    if e is None:
        return mav.MAVLink_attitude_message(time_boot_ms(core), 0, 0, 0, 0, 0, 0)
    return mav.MAVLink_attitude_message(time_boot_ms(core), 0.0, 0.0, e.yaw_rad,
                                        e.gyro_radps[0], e.gyro_radps[1], e.gyro_radps[2])


def local_position_ned(core: AutopilotCore):
    e = core.vehicle.est
    if e is None or not e.has_position or not (core.vehicle.origin_set or e.position_from_extnav):
        return None   # ArduPilot skips LOCAL_POSITION_NED without a relative position
    return mav.MAVLink_local_position_ned_message(time_boot_ms(core), e.north_m, e.east_m, 0.0,
                                                  e.vel_north_mps, e.vel_east_mps, 0.0)


def global_position_int(core: AutopilotCore):
    e = core.vehicle.est
    hdg = 65535
    if e is not None:
        hdg = int(round(math.degrees(e.yaw_rad) * 100)) % 36000
    if e is None or not e.has_position or not core.vehicle.origin_set:
        # no location: ArduPilot still sends the message with an unset position
        return mav.MAVLink_global_position_int_message(time_boot_ms(core), 0, 0, 0, 0, 0, 0, 0, hdg)
    lat, lon = _latlon_e7(core, e.north_m, e.east_m)
    return mav.MAVLink_global_position_int_message(
        time_boot_ms(core), lat, lon, int(round(core.home_alt_m * 1000)), 0,
        int(round(e.vel_north_mps * 100)), int(round(e.vel_east_mps * 100)), 0, hdg)


def servo_output_raw(core: AutopilotCore):
    pwm = core.vehicle.last_pwm
    return mav.MAVLink_servo_output_raw_message(time_usec(core) & 0xFFFFFFFF, 0, *pwm[:16])


def rc_channels(core: AutopilotCore):
    r = core.vehicle.rc.radio_in
    vals = list(r[:16]) + [0, 0]
    return mav.MAVLink_rc_channels_message(time_boot_ms(core), 0, *vals, 255)


def vfr_hud(core: AutopilotCore):
    e = core.vehicle.est
    gs = e.ground_speed() if e is not None else 0.0
    hdg = int(round(math.degrees(e.yaw_rad))) % 360 if e is not None else 0
    # VFR_HUD.throttle is unsigned: report the magnitude of a reverse throttle
    return mav.MAVLink_vfr_hud_message(gs, gs, hdg, int(round(abs(core.vehicle.motors.throttle))),
                                       core.home_alt_m, 0.0)


def autopilot_version(core: AutopilotCore):
    caps = (mav.MAV_PROTOCOL_CAPABILITY_MISSION_FLOAT | mav.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
            | mav.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mav.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
            | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
            | mav.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
            | mav.MAV_PROTOCOL_CAPABILITY_SET_ATTITUDE_TARGET
            | mav.MAV_PROTOCOL_CAPABILITY_MAVLINK2 | mav.MAV_PROTOCOL_CAPABILITY_COMPASS_CALIBRATION)
    version = (FW_MAJOR << 24) | (FW_MINOR << 16) | (FW_PATCH << 8) | FIRMWARE_VERSION_TYPE_OFFICIAL
    return mav.MAVLink_autopilot_version_message(caps, version, 0, 0, 0, [0] * 8, [0] * 8, [0] * 8,
                                                 0, 0, core.sysid)


def home_position(core: AutopilotCore):
    if not core.vehicle.home_set:
        return None
    lat = int(round(core.home_lat_deg * 1e7))
    lon = int(round(core.home_lon_deg * 1e7))
    return mav.MAVLink_home_position_message(lat, lon, int(round(core.home_alt_m * 1000)),
                                             0.0, 0.0, 0.0, [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0,
                                             time_usec(core))


BUILDERS: dict[int, Callable[[AutopilotCore], mav.MAVLink_message | None]] = {
    S.HEARTBEAT: heartbeat,
    S.SYS_STATUS: sys_status,
    S.SYSTEM_TIME: system_time,
    S.GPS_RAW_INT: gps_raw_int,
    S.SCALED_IMU: scaled_imu,
    S.RAW_IMU: raw_imu,
    S.ATTITUDE: attitude,
    S.LOCAL_POSITION_NED: local_position_ned,
    S.GLOBAL_POSITION_INT: global_position_int,
    S.SERVO_OUTPUT_RAW: servo_output_raw,
    S.RC_CHANNELS: rc_channels,
    S.VFR_HUD: vfr_hud,
    S.AUTOPILOT_VERSION: autopilot_version,
    S.HOME_POSITION: home_position,
}
