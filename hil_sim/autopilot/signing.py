"""MAVLink 2 signing in the emulated autopilot, as ArduPilot does it
(libraries/GCS_MAVLink/GCS_Signing.cpp): once a key is set, by SETUP_SIGNING or
at boot, every message it sends is signed and every message it receives must be
signed with that key, but RADIO_STATUS and RADIO (telemetry radios); anything
else unsigned, wrongly signed or replayed (its timestamp not newer than the last
one of its stream) is dropped before the autopilot sees it. A SETUP_SIGNING with
an all-zero key and timestamp turns signing off. One signing state serves every
peer (ArduPilot shares its streams across channels); the timestamp starts at the
simulated UTC and follows the newest one received. This emulator has no USB
channel, which ArduPilot trusts unsigned.
"""
from __future__ import annotations

from pymavlink.dialects.v20 import ardupilotmega as mav

from onboard.link.signing import accept_unsigned, clock_timestamp


class EmulatorSigning:
    def __init__(self, utc_s: float, key: bytes | None = None):
        self.state = mav.MAVLinkSigning()
        self._clock_timestamp = clock_timestamp(utc_s)
        self.keys_set = 0
        if key is not None:
            self.set_key(key, 0)

    @property
    def active(self) -> bool:
        return self.state.secret_key is not None

    @property
    def rejected(self) -> int:
        return self.state.reject_count

    def attach(self, codec: mav.MAVLink) -> None:
        """A parser or the packer shares this signing state."""
        codec.signing = self.state

    def set_key(self, key: bytes, initial_timestamp: int) -> None:
        if len(key) != 32:
            raise ValueError(f"a MAVLink signing key is 32 bytes, got {len(key)}")
        self.keys_set += 1
        if not any(key) and initial_timestamp == 0:
            self.state.secret_key = None
            self.state.sign_outgoing = False
            self.state.allow_unsigned_callback = None
            return
        self.state.secret_key = bytes(key)
        self.state.timestamp = max(self.state.timestamp, initial_timestamp, self._clock_timestamp)
        self.state.sign_outgoing = True
        self.state.allow_unsigned_callback = accept_unsigned

    def handle_setup_signing(self, msg, system_id: int) -> None:
        if msg.target_system in (0, system_id):
            self.set_key(bytes(msg.secret_key), int(msg.initial_timestamp))
