"""What every log record carries so that six boats' logs line up, and the first
record of a run (`start_record`).

Three clocks on every record besides the boat time `t_s`:
- `ap_time_ms`: the autopilot's own time since its boot (the boat's clock source);
- `mono_s`: the boat computer's monotonic clock (never steps; orders records of
  one boot, and spans link losses when there is no autopilot time);
- `utc_s`: UTC from the autopilot's SYSTEM_TIME (its GPS), carried forward on the
  autopilot's clock; null while the autopilot has no UTC. `wall_s` stays the boat
  computer's own clock, which on a boat without a network may be far off.

The first record names the software (`version`), the exact configuration
(`config_sha256` of the file's bytes) and the boat computer's boot
(`boot_id`, which changes with every power-up), so a log found on a card says
what produced it.
"""
from __future__ import annotations

import hashlib
import socket
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from onboard.config import BoatConfig
    from onboard.mission.base import Mission

BOOT_ID_PATH = Path("/proc/sys/kernel/random/boot_id")


class RecordClock:
    """UTC on the autopilot's clock: the offset between the two, from SYSTEM_TIME."""

    def __init__(self) -> None:
        self._utc_minus_boot_us: int | None = None

    def observe_system_time(self, time_unix_usec: int, time_boot_ms: int) -> None:
        """A SYSTEM_TIME message; time_unix_usec 0 means the autopilot has no UTC yet."""
        if time_unix_usec > 0:
            self._utc_minus_boot_us = int(time_unix_usec) - 1000 * int(time_boot_ms)

    def reset(self) -> None:
        """The autopilot rebooted: its clock restarted, the offset is void until the next one."""
        self._utc_minus_boot_us = None

    @property
    def has_utc(self) -> bool:
        return self._utc_minus_boot_us is not None

    def utc_s(self, ap_time_ms: int | None) -> float | None:
        if self._utc_minus_boot_us is None or ap_time_ms is None:
            return None
        return round((self._utc_minus_boot_us + 1000 * ap_time_ms) / 1e6, 3)

    def fields(self, ap_time_ms: int | None) -> dict[str, Any]:
        """The clocks of a record written now."""
        return {"mono_s": round(time.monotonic(), 3), "utc_s": self.utc_s(ap_time_ms)}


def config_sha256(path: str | Path) -> str | None:
    try:
        return hashlib.sha256(Path(path).read_bytes()).hexdigest()
    except OSError:
        return None


def boot_id() -> str | None:
    try:
        return BOOT_ID_PATH.read_text().strip() or None
    except OSError:
        return None


def identity_fields(config_path: str | Path) -> dict[str, Any]:
    """The first record's description of the run: software, configuration, boot."""
    from onboard.distribution import version_text
    return {"version": version_text(), "config_sha256": config_sha256(config_path), "boot_id": boot_id(),
            "host": socket.gethostname()}


def start_record(cfg: "BoatConfig", mission: "Mission", clock: RecordClock, log_schema: int,
                 tlog_path: Path | None) -> dict[str, Any]:
    """The first record of a run: what runs, on what, and what it will do to the autopilot."""
    record = {"type": "start", "wall_s": round(time.time(), 3), "ap_time_ms": None, **clock.fields(None),
              "boat_id": cfg.boat_id, "name": cfg.name, "config": cfg.source_file,
              "output_mode": cfg.output_mode, "autopilot_url": cfg.autopilot.url,
              "period_s": cfg.control.period_s, "mission_type": cfg.mission_type, "log_schema": log_schema,
              **identity_fields(cfg.source_file),
              "manage_mode": cfg.autopilot.manage_mode, "auto_arm": cfg.autopilot.auto_arm,
              "takes_control": mission.takes_control, "mission_end": cfg.mission_end,
              "tlog": None if tlog_path is None else str(tlog_path)}
    record.update(mission.start_fields())
    return record
