"""RC input as ArduPilot's RC_Channels library sees it: MAVLink overrides over the
receiver of ArduPilot SITL's simulated transmitter.

SITL always has an RC receiver: its sticks rest where AP_RCProtocol_UDP's
set_default_pwm_input_values puts them for Rover (channels 1-4 at 1500, i.e.
steering and throttle neutral; 5 and 8 at 1800; 6 and 7 at 1000), and a new frame
arrives at every loop. SIM_RC_FAIL fails it as SITL does: 1 no pulses (the
receiver is silent), 2 every channel at 1500. The field bay has a receiver too
(the safety pilot's), so the simulated bay falls back the way the real one does
when the companion's overrides stop.

ArduPilot behaviour reproduced (libraries/RC_Channel/RC_Channel.cpp, RC_Channels.cpp,
libraries/GCS_MAVLink/GCS_Common.cpp):
- RC_CHANNELS_OVERRIDE ch1-8: UINT16_MAX = leave unchanged, 0 = release (override 0);
  ch9-18: 0 and UINT16_MAX = leave unchanged, UINT16_MAX-1 = release.
- An override is honoured for RC_OVERRIDE_TIME s after it was set (0 disables
  overrides, negative = never time out).
- read_input() only runs the channel update when there is new receiver input or a
  new override; a channel whose override has expired takes the receiver's value,
  and with no receiver to fall back to it is NOT updated (RC_Channel::update()
  returns false), so it keeps its last value. Rover's radio failsafe
  (FS_THR_ENABLE) is what reacts to a silent receiver.
- pwm -> control value by RC_Channel::pwm_to_angle_dz_trim with RCn_MIN/TRIM/MAX/DZ/REVERSED.
"""
from __future__ import annotations

from .params import ParamTable

NUM_RC_CHANNELS = 16
UINT16_MAX = 65535

# AP_RCProtocol_UDP's resting sticks for Rover, channels 1-8 (SITL sends eight)
SITL_RECEIVER_PWM = (1500, 1500, 1500, 1500, 1800, 1000, 1000, 1800)
SITL_NEUTRAL_PWM = (1500,) * 8
RC_FAIL_NONE, RC_FAIL_NO_PULSES, RC_FAIL_NEUTRAL = 0, 1, 2


def sitl_receiver_frame(rc_fail: int) -> tuple[int, ...] | None:
    """The frame SITL's receiver delivers under SIM_RC_FAIL (None: no pulses)."""
    if rc_fail == RC_FAIL_NO_PULSES:
        return None
    return SITL_NEUTRAL_PWM if rc_fail == RC_FAIL_NEUTRAL else SITL_RECEIVER_PWM


class RcInput:
    def __init__(self) -> None:
        self.override_value = [0] * NUM_RC_CHANNELS
        self.override_time_s = [0.0] * NUM_RC_CHANNELS
        self.radio_in = [0] * NUM_RC_CHANNELS
        # control_in stays 0 until RC_Channel::update() has run once for the channel
        self.ever_updated = [False] * NUM_RC_CHANNELS
        self.has_new_overrides = False
        self.has_had_rc_receiver = False
        self.receiver_pwm: tuple[int, ...] = ()
        # (min, max, trim, dead zone, sign) per channel, read again only when a
        # parameter changed: the pilot input is read at every loop of every boat
        self._calibration: list[tuple[int, int, int, int, float]] = []
        self._calibration_version = -1

    # --- overrides (GCS_MAVLINK::handle_rc_channels_override / manual_override)
    def set_override(self, ch_index: int, pwm: int, now_s: float) -> None:
        self.override_time_s[ch_index] = now_s
        self.override_value[ch_index] = int(pwm)
        self.has_new_overrides = True

    def apply_rc_override_message(self, channels: list[int], now_s: float) -> None:
        """`channels` = chan1_raw..chan18_raw of RC_CHANNELS_OVERRIDE."""
        for i, value in enumerate(channels[:NUM_RC_CHANNELS]):
            if i < 8:
                if value != UINT16_MAX:
                    self.set_override(i, value, now_s)
            else:
                if value != 0 and value != UINT16_MAX:
                    self.set_override(i, 0 if value == UINT16_MAX - 1 else value, now_s)

    def clear_overrides(self) -> None:
        """RC_Channels::clear_overrides(), called when a failsafe action fires."""
        for i in range(NUM_RC_CHANNELS):
            self.override_value[i] = 0
            self.override_time_s[i] = 0.0
        self.has_new_overrides = True

    def has_override(self, ch_index: int, now_s: float, params: ParamTable) -> bool:
        if self.override_value[ch_index] == 0:
            return False
        timeout_s = params.get("RC_OVERRIDE_TIME")
        if timeout_s < 0:
            return True
        if timeout_s == 0:
            return False
        return (now_s - self.override_time_s[ch_index]) < timeout_s

    def read_input(self, now_s: float, params: ParamTable) -> bool:
        """RC_Channels::read_input(): True when at least one channel was updated.
        The receiver's frame of this loop comes from SIM_RC_FAIL."""
        frame = sitl_receiver_frame(params.get_int("SIM_RC_FAIL"))
        if frame is not None:
            self.has_had_rc_receiver = True
            self.receiver_pwm = frame
        elif not self.has_new_overrides:
            return False
        self.has_new_overrides = False
        success = False
        for i in range(NUM_RC_CHANNELS):
            if self.has_override(i, now_s, params):
                self.radio_in[i] = self.override_value[i]
            elif self.has_had_rc_receiver and frame is not None and i < len(frame):
                self.radio_in[i] = frame[i]
            else:
                continue   # nothing to fall back to: the channel keeps its last value
            self.ever_updated[i] = True
            success = True
        return success

    def control_in_angle(self, ch_index: int, high: float, params: ParamTable) -> float:
        """RC_Channel::pwm_to_angle_dz_trim for channel ch_index (0-based), range +-high."""
        if not self.ever_updated[ch_index]:
            return 0.0
        if self._calibration_version != params.version:
            self._calibration = [
                (params.get_int(f"RC{n}_MIN"), params.get_int(f"RC{n}_MAX"),
                 params.get_int(f"RC{n}_TRIM"), params.get_int(f"RC{n}_DZ"),
                 -1.0 if params.get_int(f"RC{n}_REVERSED") else 1.0)
                for n in range(1, NUM_RC_CHANNELS + 1)]
            self._calibration_version = params.version
        rmin, rmax, trim, dz, rev = self._calibration[ch_index]
        r_in = min(max(self.radio_in[ch_index], rmin), rmax)
        trim_high = trim + dz
        trim_low = trim - dz
        if r_in > trim_high and rmax != trim_high:
            return rev * high * (r_in - trim_high) / (rmax - trim_high)
        if r_in < trim_low and trim_low != rmin:
            return rev * high * (r_in - trim_low) / (trim_low - rmin)
        return 0.0


def manual_control_to_pwm(value_in: int, radio_min: int, radio_max: int,
                          offset: int = 1000, scaler: float = 2000.0) -> int:
    """GCS_MAVLINK::manual_override: MANUAL_CONTROL axis (+-1000, INT16_MAX = none)
    to an override PWM; INT16_MAX gives 0, i.e. release the channel."""
    if value_in == 32767:
        return 0
    return int(radio_min + (radio_max - radio_min) * (value_in + offset) / scaler)
