"""Rover's mode numbers (Rover/mode.h Mode::Number) and which of them the emulator
runs, need a position, take pilot input or count as autopilot modes: shared by the
vehicle's mode logic, its failsafes and the telemetry that reports the mode."""
from __future__ import annotations

from enum import IntEnum


class ModeNumber(IntEnum):
    """Rover/mode.h Mode::Number."""
    MANUAL = 0
    ACRO = 1
    STEERING = 3
    HOLD = 4
    LOITER = 5
    FOLLOW = 6
    SIMPLE = 7
    DOCK = 8
    CIRCLE = 9
    AUTO = 10
    RTL = 11
    SMART_RTL = 12
    GUIDED = 15
    INITIALISING = 16


EMULATED_MODES = {ModeNumber.MANUAL, ModeNumber.HOLD, ModeNumber.LOITER,
                  ModeNumber.RTL, ModeNumber.GUIDED}
# modes that exist in Rover but are not emulated
ROVER_ONLY_MODES = {ModeNumber.ACRO, ModeNumber.STEERING, ModeNumber.FOLLOW, ModeNumber.SIMPLE,
                    ModeNumber.DOCK, ModeNumber.CIRCLE, ModeNumber.AUTO, ModeNumber.SMART_RTL,
                    ModeNumber.INITIALISING}

REQUIRES_POSITION = {ModeNumber.LOITER, ModeNumber.RTL, ModeNumber.GUIDED}
HAS_MANUAL_INPUT = {ModeNumber.MANUAL}
IS_AUTOPILOT_MODE = {ModeNumber.LOITER, ModeNumber.RTL, ModeNumber.GUIDED}
