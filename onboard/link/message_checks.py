"""Is a decoded MAVLink message fit to use? Pure checks shared by the boat (its
autopilot's telemetry) and the emulated autopilot (its companion's commands).

A message that passes a CRC can still carry a NaN, an infinity or a value no boat
can have (a yaw rate beyond any gyro's range): such a message is dropped whole, so
no non-finite or absurd number reaches an estimator, a controller or a motor."""
from __future__ import annotations

import math

# Plausibility of the autopilot telemetry the boat uses. A MEMS gyro's full scale is
# 2000 deg/s (35 rad/s); a surface boat moves at well under 50 m/s; a local position
# farther than 1000 km from the EKF origin is no position on one stretch of water.
MAX_YAW_RATE_RADPS = 35.0
MAX_SPEED_MPS = 50.0
MAX_LOCAL_POSITION_M = 1e6
_TELEMETRY_BOUNDS: dict[str, dict[str, float]] = {
    # ATTITUDE.yaw is in [-pi, pi]; a little slack for rounding in other autopilots
    "ATTITUDE": {"yaw": math.pi + 1e-3, "yawspeed": MAX_YAW_RATE_RADPS},
    "LOCAL_POSITION_NED": {"x": MAX_LOCAL_POSITION_M, "y": MAX_LOCAL_POSITION_M,
                           "vx": MAX_SPEED_MPS, "vy": MAX_SPEED_MPS},
}


def non_finite_field(msg, fields: tuple[str, ...] | None = None) -> str | None:
    """Name of the first float field (or float array) of a decoded message that holds a
    NaN or an infinity, or None; only the fields in `fields` are looked at if given."""
    for name, kind in zip(msg.get_fieldnames(), msg.fieldtypes):
        if (kind != "float" and kind != "double") or (fields is not None and name not in fields):
            continue
        value = getattr(msg, name)
        values = value if isinstance(value, (list, tuple)) else (value,)
        if not all(math.isfinite(v) for v in values):
            return name
    return None


def telemetry_fault(msg) -> str | None:
    """Why an autopilot message must not be used (a short phrase naming the field), or None."""
    bad = non_finite_field(msg)
    if bad is not None:
        return f"{msg.get_type()}.{bad} is {getattr(msg, bad)!r}"
    for name, limit in _TELEMETRY_BOUNDS.get(msg.get_type(), {}).items():
        value = getattr(msg, name)
        if abs(value) > limit:
            return f"{msg.get_type()}.{name} is {value:g}, beyond {limit:g}"
    return None
