"""MAVLink 2 signing of the autopilot link (docs/rf.md, "MAVLink 2 signing on the autopilot link").

A boat's key is a file of its own (`autopilot.signing_key`): 32 bytes, raw or as
64 hex digits, readable by its owner alone (a key group or others can read is
refused, as ssh refuses a private key). With a key, every message the boat sends
is signed, and a message from the autopilot that is unsigned or wrongly signed
is dropped (but RADIO_STATUS and RADIO, which telemetry radios send unsigned:
ArduPilot's own exceptions).

The signature's timestamp (10 us units since 2015-01-01) must never go back, or
the autopilot drops the messages as replays. A boat computer without a clock
battery boots in the past, so the timestamp is kept in a file beside the key
(`<key>.timestamp`) and the boat starts from the later of its clock and the
saved value plus a margin; it saves it again every SAVE_EVERY_S and at the end.
"""
from __future__ import annotations

import os
import stat
import time
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

EPOCH_2015_S = 1420070400
UNITS_PER_S = 100_000                 # the signing timestamp counts 10 us
RESTART_MARGIN_S = 10.0               # past the saved timestamp at a start
SAVE_EVERY_S = 10.0
UNSIGNED_ACCEPTED = frozenset({mavlink2.MAVLINK_MSG_ID_RADIO_STATUS, mavlink2.MAVLINK_MSG_ID_RADIO})


class SigningKeyError(ValueError):
    """A key file that cannot be used; str() is the one-line reason."""


def read_key_file(path: str | Path) -> bytes:
    """The 32-byte key in `path`; SigningKeyError when the file is missing, open to
    others, or not a key."""
    path = Path(path)
    try:
        mode = path.stat().st_mode
        raw = path.read_bytes()
    except FileNotFoundError:
        raise SigningKeyError(f"{path}: no such key file") from None
    except OSError as exc:
        raise SigningKeyError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if mode & 0o077:
        raise SigningKeyError(f"{path}: readable or writable by group or others (mode "
                              f"{stat.S_IMODE(mode):04o}); chmod 600 {path}")
    if len(raw) == 32:
        return raw
    text = raw.decode("ascii", "replace").strip()
    if len(text) == 64:
        try:
            return bytes.fromhex(text)
        except ValueError:
            pass
    raise SigningKeyError(f"{path}: expected a 32-byte key (raw, or 64 hex digits), got {len(raw)} bytes")


def write_key_file(path: str | Path, key: bytes) -> None:
    """A key file as read_key_file wants it: 64 hex digits, mode 0600, created new."""
    if len(key) != 32:
        raise SigningKeyError(f"a signing key is 32 bytes, got {len(key)}")
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    with os.fdopen(fd, "w") as handle:
        handle.write(key.hex() + "\n")


def clock_timestamp(wall_s: float) -> int:
    return max(0, int((wall_s - EPOCH_2015_S) * UNITS_PER_S))


def timestamp_path(key_path: str | Path) -> Path:
    return Path(str(key_path) + ".timestamp")


def saved_timestamp(key_path: str | Path) -> int:
    try:
        return max(0, int(timestamp_path(key_path).read_text().strip()))
    except (OSError, ValueError):
        return 0


def start_timestamp(saved: int, wall_s: float) -> int:
    """Where a start's signing timestamp begins: never at or before one already used."""
    return max(clock_timestamp(wall_s), saved + int(RESTART_MARGIN_S * UNITS_PER_S) if saved else 0)


def accept_unsigned(_mav, msg_id: int) -> bool:
    return msg_id in UNSIGNED_ACCEPTED


def enable(mav, key: bytes, timestamp: int, link_id: int = 0) -> None:
    """Sign everything `mav` packs and accept only signed messages (and the radios')."""
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp
    mav.signing.sign_outgoing = True
    mav.signing.allow_unsigned_callback = accept_unsigned


class LinkSigning:
    """The boat's signing: the key on its connection, the timestamp kept on disk."""

    def __init__(self, key_path: str | Path, mav, wall_clock=time.time):
        self.key_path = Path(key_path)
        self.mav = mav
        self.wall = wall_clock
        enable(mav, read_key_file(self.key_path), start_timestamp(saved_timestamp(self.key_path), wall_clock()))
        self._last_save = float("-inf")
        self.save_error: str | None = None

        self._warned_rejects = False

    @property
    def rejected(self) -> int:
        """Messages dropped for a missing or wrong signature."""
        return self.mav.signing.reject_count

    def supervise(self, emit) -> None:
        """On wall time: keep the timestamp on disk, and say once that the autopilot's
        messages are being dropped (its key is not this one, or it has none)."""
        error = self.save_if_due()
        if error:
            emit("signing_timestamp_unsaved", f"warning: {error}; a restart with the clock behind "
                 "would be refused by the autopilot", error=error)
        if self.rejected and not self._warned_rejects:
            self._warned_rejects = True
            emit("unsigned_dropped", f"dropping unsigned or wrongly signed messages from the autopilot "
                 f"(key {self.key_path}): is its key this one? `scarab params signing` sets it",
                 rejected=self.rejected)

    def save_if_due(self) -> str | None:
        """Keep the timestamp on disk; the error of a save that failed (first only)."""
        now = self.wall()
        if now - self._last_save < SAVE_EVERY_S:
            return None
        return self.save()

    def save(self) -> str | None:
        self._last_save = self.wall()
        path = timestamp_path(self.key_path)
        tmp = path.with_name(path.name + ".tmp")
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
            with os.fdopen(fd, "w") as handle:
                handle.write(f"{self.mav.signing.timestamp}\n")
            os.replace(tmp, path)
        except OSError as exc:
            first = self.save_error is None
            self.save_error = f"cannot save the signing timestamp to {path}: {exc.strerror or exc}"
            return self.save_error if first else None
        return None
