"""How an ArduPilot parameter stores a value, by MAVLink parameter type, pure.

AP_Param::set_float: an integer parameter gets +-0.01 before truncation (so 2.9999
becomes 3) and is clamped to its type's range; a float is stored as float32. Over
MAVLink every value travels as a float32 with `param_type` naming the real type
(ArduPilot's "C cast" encoding, MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT).
"""
from __future__ import annotations

from .parm_file import as_float32

# MAV_PARAM_TYPE
UINT8, INT8, UINT16, INT16, UINT32, INT32, REAL32 = 1, 2, 3, 4, 5, 6, 9

INT_LIMITS = {
    UINT8: (0, 255),
    INT8: (-128, 127),
    UINT16: (0, 65535),
    INT16: (-32768, 32767),
    UINT32: (0, 4294967295),
    INT32: (-2147483648, 2147483647),
}


def stored_value(param_type: int, value: float) -> float:
    """The value a parameter of MAV_PARAM_TYPE `param_type` holds after being set to
    `value` (a type ArduPilot does not use is taken as float32)."""
    limits = INT_LIMITS.get(int(param_type))
    if limits is None:
        return as_float32(value)
    lo, hi = limits
    v = value + (-0.01 if value < 0 else 0.01)
    v = min(max(v, lo), hi)
    return float(int(v))
