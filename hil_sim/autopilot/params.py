"""Parameter table of the emulated autopilot: the known parameters (name, type,
ArduPilot default), loading of ArduPilot `.parm` files, and ArduPilot's rules for
setting a value of a given type.

Types follow AP_Param (INT8, INT16, INT32, FLOAT). Over MAVLink every value is sent
as a float with `param_type` naming the real type, the way ArduPilot does (it
advertises MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT, i.e. "C cast" encoding, not
bytewise).

Defaults are ArduPilot Rover's (4.5/4.6 naming), with sources:
  Rover/Parameters.cpp (FS_*, CRUISE_*, SYSID_*, INITIAL_MODE, LOIT_*, MODE_CH, MODEn),
  libraries/APM_Control/AR_AttitudeControl.cpp (ATC_*),
  libraries/AR_Motors/AP_MotorsUGV.cpp (MOT_*), libraries/SRV_Channel (SERVOn_*),
  libraries/RC_Channel (RCn_*, RC_OVERRIDE_TIME), libraries/GCS_MAVLink (SRn_*),
  libraries/SITL/SITL.cpp (SIM_*, SITL-only sensor simulation parameters),
  libraries/AP_SerialManager (SERIALn_*), libraries/AP_BattMonitor (BATT_*),
  libraries/AP_NavEKF3 (EK3_*), libraries/AP_AHRS (AHRS_*), libraries/AP_GPS (GPS_TYPE),
  libraries/AP_Compass (COMPASS_*), libraries/AP_VisualOdom (VISO_*).
Every name is one Rover has (firmware_params/rover-4.5.3.tsv), except SITL's SIM_*
and those starting with EMU_: this emulator's own, in no ArduPilot build, listed in
docs/autopilot-emulator.md. A name the table does not hold is refused, in a .parm file
as over MAVLink, as a real autopilot refuses it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from pathlib import Path

from onboard.field.param_values import stored_value
from onboard.field.parm_file import ParmFileError, read_parm_file


class ParamType(IntEnum):
    """MAV_PARAM_TYPE values for the AP_Param types ArduPilot uses."""
    INT8 = 2    # MAV_PARAM_TYPE_INT8
    INT16 = 4   # MAV_PARAM_TYPE_INT16
    INT32 = 6   # MAV_PARAM_TYPE_INT32
    REAL32 = 9  # MAV_PARAM_TYPE_REAL32


# one error type for every .parm reader: the emulator's and the field tools'
ParamFileError = ParmFileError


@dataclass(frozen=True, slots=True)
class ParamSpec:
    name: str
    ptype: ParamType
    default: float


def _specs() -> list[ParamSpec]:
    I8, I16, I32, F = ParamType.INT8, ParamType.INT16, ParamType.INT32, ParamType.REAL32
    s: list[tuple[str, ParamType, float]] = [
        # --- identity / frame
        ("FORMAT_VERSION", I16, 16),
        ("SYSID_THISMAV", I16, 1),
        ("SYSID_MYGCS", I16, 255),
        ("SYSID_ENFORCE", I8, 0),
        ("FRAME_CLASS", I8, 1),          # 1 rover, 2 boat
        ("FRAME_TYPE", I8, 0),
        ("INITIAL_MODE", I8, 0),         # MANUAL
        ("ARMING_CHECK", I32, 1),
        ("ARMING_RUDDER", I8, 2),
        ("PILOT_STEER_TYPE", I8, 0),
        ("STICK_MIXING", I8, 0),
        # --- failsafe (Rover/Parameters.cpp)
        ("FS_ACTION", I8, 2),            # Hold
        ("FS_TIMEOUT", F, 1.5),
        ("FS_THR_ENABLE", I8, 1),
        ("FS_THR_VALUE", I16, 910),
        ("FS_GCS_ENABLE", I8, 0),
        ("FS_GCS_TIMEOUT", F, 5.0),
        ("FS_EKF_ACTION", I8, 1),        # Hold
        ("FS_EKF_THRESH", F, 0.8),
        ("FS_CRASH_CHECK", I8, 0),
        ("FS_OPTIONS", I32, 0),
        # --- navigation / speeds
        ("CRUISE_SPEED", F, 2.0),
        ("CRUISE_THROTTLE", I8, 50),
        ("SPEED_MAX", F, 0.0),
        ("WP_SPEED", F, 2.0),
        ("WP_RADIUS", F, 2.0),
        ("RTL_SPEED", F, 0.0),
        ("GUID_OPTIONS", I32, 0),
        ("LOIT_TYPE", I8, 0),
        ("LOIT_RADIUS", F, 2.0),
        ("LOIT_SPEED_GAIN", F, 0.5),
        ("TURN_RADIUS", F, 0.9),
        # --- attitude control (AR_AttitudeControl.cpp defines)
        ("ATC_STR_RAT_P", F, 0.2),
        ("ATC_STR_RAT_I", F, 0.2),
        ("ATC_STR_RAT_IMAX", F, 1.0),
        ("ATC_STR_RAT_D", F, 0.0),
        ("ATC_STR_RAT_FF", F, 0.2),
        ("ATC_STR_RAT_FILT", F, 10.0),
        ("ATC_STR_RAT_MAX", F, 120.0),
        ("ATC_STR_ACC_MAX", F, 120.0),
        ("ATC_STR_ANG_P", F, 2.0),
        ("ATC_SPEED_P", F, 0.2),
        ("ATC_SPEED_I", F, 0.2),
        ("ATC_SPEED_IMAX", F, 1.0),
        ("ATC_SPEED_D", F, 0.0),
        ("ATC_SPEED_FF", F, 0.0),
        ("ATC_SPEED_FILT", F, 10.0),
        ("ATC_ACCEL_MAX", F, 1.0),
        ("ATC_DECEL_MAX", F, 0.0),
        ("ATC_BRAKE", I8, 1),
        ("ATC_STOP_SPEED", F, 0.1),
        ("ATC_TURN_MAX_G", F, 0.6),
        # --- motors (AP_MotorsUGV.cpp)
        ("MOT_PWM_TYPE", I8, 0),
        ("MOT_SAFE_DISARM", I8, 0),
        ("MOT_THR_MIN", I8, 0),
        ("MOT_THR_MAX", I8, 100),
        ("MOT_SLEWRATE", I16, 100),
        ("MOT_STR_THR_MIX", F, 0.5),
        ("MOT_THST_EXPO", F, 0.0),
        ("MOT_SPD_SCA_BASE", F, 1.0),
        # --- RC input and overrides
        ("RCMAP_ROLL", I8, 1),
        ("RCMAP_PITCH", I8, 2),
        ("RCMAP_THROTTLE", I8, 3),
        ("RCMAP_YAW", I8, 4),
        ("RC_OVERRIDE_TIME", F, 3.0),
        ("RC_OPTIONS", I32, 0),
        # --- telemetry stream rates on the emulated link (SERIAL0 -> SR0_)
        ("SR0_RAW_SENS", I16, 1),
        ("SR0_EXT_STAT", I16, 1),
        ("SR0_RC_CHAN", I16, 1),
        ("SR0_RAW_CTRL", I16, 1),
        ("SR0_POSITION", I16, 1),
        ("SR0_EXTRA1", I16, 1),
        ("SR0_EXTRA2", I16, 1),
        ("SR0_EXTRA3", I16, 1),
        ("SR0_PARAMS", I16, 10),
        ("SR0_ADSB", I16, 0),
        # --- SITL sensor simulation (libraries/SITL/SITL.cpp names)
        ("SIM_GPS_DISABLE", I8, 0),
        ("SIM_RC_FAIL", I8, 0),          # 0 receiver fine, 1 no pulses, 2 every channel 1500
        ("SIM_GPS_HZ", I8, 5),
        ("SIM_GPS_NUMSATS", I8, 10),
        ("SIM_GPS_NOISE", F, 0.0),       # m, white position noise per fix
        ("SIM_ACC1_RND", F, 0.0),        # m/s/s, white accel noise
        ("SIM_GYR1_RND", F, 0.0),        # deg/s, white gyro noise
        # --- held so that a field file loads, not acted on (see docs/autopilot-emulator.md)
        ("MODE_CH", I8, 8),
        ("MODE1", I8, 0), ("MODE2", I8, 0), ("MODE3", I8, 0),
        ("MODE4", I8, 0), ("MODE5", I8, 0), ("MODE6", I8, 0),
        ("SERIAL2_PROTOCOL", I8, 2),
        ("SERIAL2_BAUD", I32, 57),
        ("SR2_RAW_SENS", I16, 1),
        ("SR2_EXT_STAT", I16, 1),
        ("SR2_RC_CHAN", I16, 1),
        ("SR2_RAW_CTRL", I16, 1),
        ("SR2_POSITION", I16, 1),
        ("SR2_EXTRA1", I16, 1),
        ("SR2_EXTRA2", I16, 1),
        ("SR2_EXTRA3", I16, 1),
        ("SR2_PARAMS", I16, 10),
        ("SR2_ADSB", I16, 0),
        ("GPS_TYPE", I8, 1),
        ("AHRS_EKF_TYPE", I8, 3),
        ("EK3_ENABLE", I8, 1),
        ("EK3_SRC1_POSXY", I8, 3),
        ("EK3_SRC1_VELXY", I8, 3),
        ("EK3_SRC1_POSZ", I8, 1),
        ("EK3_SRC1_VELZ", I8, 3),
        ("EK3_SRC1_YAW", I8, 1),
        ("VISO_TYPE", I8, 0),
        ("VISO_POS_X", F, 0.0),
        ("VISO_POS_Y", F, 0.0),
        ("VISO_POS_Z", F, 0.0),
        ("VISO_ORIENT", I8, 0),
        ("VISO_SCALE", F, 1.0),
        ("VISO_DELAY_MS", I16, 10),
        ("VISO_VEL_M_NSE", F, 0.1),
        ("VISO_POS_M_NSE", F, 0.2),
        ("VISO_YAW_M_NSE", F, 0.2),
        ("VISO_QUAL_MIN", I8, 0),
        ("COMPASS_ENABLE", I8, 1),
        ("COMPASS_USE", I8, 1),
        ("BATT_MONITOR", I8, 0),
        ("BATT_CAPACITY", I32, 3300),
        ("BATT_LOW_VOLT", F, 10.5),
        ("BATT_CRT_VOLT", F, 0.0),
        ("BATT_LOW_TIMER", I8, 10),
        ("BATT_FS_VOLTSRC", I8, 0),
        ("BATT_FS_LOW_ACT", I8, 0),
        ("BATT_FS_CRT_ACT", I8, 0),
        # --- emulator-only sensor knobs (no ArduPilot equivalent)
        ("EMU_GPS_VNOISE", F, 0.0),      # m/s, white GPS velocity noise
        ("EMU_GPS_DRIFT", F, 0.0),       # m, 1-sigma slow (Gauss-Markov) GPS position error
        ("EMU_GPS_DRIFT_TC", F, 60.0),   # s, time constant of that error
        ("EMU_HDG_NOISE", F, 0.0),       # deg, white noise on the AHRS heading estimate
    ]
    for ch in range(1, 17):
        s.append((f"RC{ch}_MIN", I16, 1100))
        s.append((f"RC{ch}_TRIM", I16, 1500))
        s.append((f"RC{ch}_MAX", I16, 1900))
        s.append((f"RC{ch}_REVERSED", I8, 0))
        s.append((f"RC{ch}_DZ", I16, 0))
        s.append((f"RC{ch}_OPTION", I16, 0))
    default_function = {1: 26, 3: 70}   # Rover: SERVO1 GroundSteering, SERVO3 Throttle
    for ch in range(1, 17):
        s.append((f"SERVO{ch}_MIN", I16, 1100))
        s.append((f"SERVO{ch}_TRIM", I16, 1500))
        s.append((f"SERVO{ch}_MAX", I16, 1900))
        s.append((f"SERVO{ch}_REVERSED", I8, 0))
        s.append((f"SERVO{ch}_FUNCTION", I16, default_function.get(ch, 0)))
    return [ParamSpec(n, t, float(d)) for n, t, d in s]


KNOWN_PARAMS: tuple[ParamSpec, ...] = tuple(_specs())

# Newer ArduPilot (4.7/master) renamed some parameters; accept the new names in
# .parm files and map them onto the 4.5/4.6 names this emulator exposes.
PARAM_ALIASES = {
    "MAV_GCS_SYSID": "SYSID_MYGCS",
    "MAV_SYSID": "SYSID_THISMAV",
}

# Rover's init_rc_in() sets a default dead zone of 30 us on the steering and
# throttle input channels (Rover/radio.cpp); RCn_DZ's library default is 0.
_ROVER_RC_DZ_DEFAULT = 30

def coerce_value(ptype: ParamType, value: float) -> float:
    """The value a parameter of `ptype` holds after being set to `value`
    (AP_Param::set_float's rules)."""
    return stored_value(int(ptype), value)


class ParamTable:
    """Ordered parameter table of the known parameters."""

    def __init__(self) -> None:
        self._names: list[str] = []
        self._types: dict[str, ParamType] = {}
        self._values: dict[str, float] = {}
        self.names_from_files: set[str] = set()
        for spec in KNOWN_PARAMS:
            self._add(spec.name, spec.ptype, spec.default)
        self._values["RC1_DZ"] = _ROVER_RC_DZ_DEFAULT
        self._values["RC3_DZ"] = _ROVER_RC_DZ_DEFAULT
        self.version = 0    # bumps on every change, so users can cache derived values

    def _add(self, name: str, ptype: ParamType, value: float) -> None:
        self._names.append(name)
        self._types[name] = ptype
        self._values[name] = coerce_value(ptype, value)

    # --- queries
    def __contains__(self, name: str) -> bool:
        return name in self._types

    def __len__(self) -> int:
        return len(self._names)

    def get(self, name: str) -> float:
        try:
            return self._values[name]
        except KeyError:
            raise KeyError(f"no parameter named {name!r}") from None

    def get_int(self, name: str) -> int:
        return int(self.get(name))

    def type_of(self, name: str) -> ParamType:
        return self._types[name]

    def index_of(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str | None:
        if 0 <= index < len(self._names):
            return self._names[index]
        return None

    def names(self) -> list[str]:
        return list(self._names)

    # --- changes
    def set(self, name: str, value: float) -> float:
        """Set a known parameter with ArduPilot's type coercion; returns the stored value."""
        name = PARAM_ALIASES.get(name, name)
        if name not in self._types:
            raise KeyError(f"no parameter named {name!r}")
        if math.isnan(value) or math.isinf(value):
            raise ValueError(f"parameter {name}: value must be finite, got {value}")
        self._values[name] = coerce_value(self._types[name], value)
        self.version += 1
        return self._values[name]

    def load_file(self, path: str | Path) -> None:
        """Apply an ArduPilot .parm file. A name this autopilot does not have is
        refused with the file and line, before anything is set."""
        lines = read_parm_file(path)
        for line in lines:
            if PARAM_ALIASES.get(line.name, line.name) not in self._types:
                raise ParamFileError(f"{path}:{line.lineno}: {line.name} is not a parameter of this "
                                     "autopilot (the emulated Rover holds no such name)")
        for line in lines:
            name = PARAM_ALIASES.get(line.name, line.name)
            self.names_from_files.add(name)
            self.set(name, line.value)


def default_params_path() -> Path:
    """The packaged default parameter file (same content as firmware_params/sitl-bay.parm)."""
    return Path(__file__).with_name("sitl-bay.parm")
