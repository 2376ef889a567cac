"""The boat process's structured log: JSON lines, one record per control tick
plus events (schema in docs/boat-process.md), and its `log:` config section."""
from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

from onboard.config_reader import FieldError, setting

LOG_SCHEMA = 3


def log_value(value, digits: int = 4):
    """A value for the log: floats rounded; NaN/inf become null (JSON has no NaN)."""
    if value is None:
        return None
    if isinstance(value, float):
        return round(value, digits) if math.isfinite(value) else None
    return value


def _check_placeholders(pattern: str) -> None:
    pattern.format(boat_id=1, start="x")


@dataclass(frozen=True, slots=True)
class LogConfig:
    path: str = setting()                          # default scarab-boat<id>.jsonl; {boat_id}, {start}
    flush_interval_s: float = setting(1.0, gt=0, le=1.0)

    def __post_init__(self):
        try:
            _check_placeholders(self.path)
        except (KeyError, IndexError, ValueError):
            raise FieldError("path", f"expected only the placeholders {{boat_id}} and {{start}}, "
                             f"got {self.path!r}") from None


def resolve_log_path(pattern: str, boat_id: int, now: float | None = None) -> Path:
    """Log path with its placeholders filled: {boat_id}, and {start} = local start
    time as YYYYmmdd-HHMMSS (one file per run, e.g. under systemd restarts)."""
    start = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    try:
        return Path(pattern.format(boat_id=boat_id, start=start))
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"expected only the placeholders {{boat_id}} and {{start}}, got {pattern!r}") from exc


class JsonLinesLog:
    """Structured run log. Buffered writes, flushed by the app at least every
    log.flush_interval_s (<= 1 s) and after every event, so a crash loses at most
    the last second of ticks."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.file = open(path, "a", encoding="utf-8", buffering=1 << 16)

    def write(self, record: dict) -> None:
        self.file.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")

    def flush(self) -> None:
        self.file.flush()

    def close(self) -> None:
        self.file.flush()
        self.file.close()
