"""The boat process's structured log: JSON lines, one record per control tick
plus events (schema in docs/boat-process.md), its `log:` config section, and
the one reader every tool of the log uses.

A log is something the boat writes, never something control waits for: the
first write that fails (disk full, file too large, the card gone) stops that
file for the rest of the run with one call of `on_failure`, and every later
record is dropped and counted (`GuardedFile`). The raw MAVLink log beside it
(onboard/tlog.py) follows the same rule.
"""
from __future__ import annotations

import errno
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterator

from onboard.config_reader import FieldError, setting

LOG_SCHEMA = 4

# A disk that is full (or a file past its size limit) at start is not a reason to
# stop: the boat runs without that log. Other errors (no such folder, permission)
# are a broken installation and stop the process at start.
DISK_FULL_ERRNOS = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG})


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
    tlog: bool = setting(True)                     # raw MAVLink beside the log (same name, .tlog)
    keep_days: float = setting(30.0, ge=0)         # older runs' logs are deleted at start (0: kept)
    keep_total_mb: float = setting(2000.0, ge=0)   # and the oldest, past this total (0: no limit)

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


def tlog_path_for(log_path: Path) -> Path:
    """The raw MAVLink log of a run: the structured log's name with .tlog."""
    return log_path.with_suffix(".tlog")


class GuardedFile:
    """A file the boat writes while it drives. The first OSError closes it and calls
    `on_failure(path, error)` once; from then on writes are dropped and counted in
    `dropped`. `failed` holds the reason (None while the file works)."""

    def __init__(self, path: Path, binary: bool, on_failure: Callable[[Path, str], None] | None = None):
        self.path = path
        self.on_failure = on_failure
        self.failed: str | None = None
        self.dropped = 0
        self.file = None
        path.parent.mkdir(parents=True, exist_ok=True)
        if binary:
            self.file = open(path, "ab", buffering=1 << 16)
        else:
            self.file = open(path, "a", encoding="utf-8", buffering=1 << 16)

    @classmethod
    def unopened(cls, path: Path, reason: str):
        """A log that could not even be opened (disk full at start): drops everything."""
        log = cls.__new__(cls)
        log.path, log.on_failure, log.failed, log.dropped, log.file = path, None, reason, 0, None
        return log

    def _fail(self, exc: OSError) -> None:
        self.failed = exc.strerror or str(exc)
        file, self.file = self.file, None
        try:
            file.close()          # what is still buffered cannot be written either
        except OSError:
            pass
        if self.on_failure is not None:
            self.on_failure(self.path, self.failed)

    def _write(self, data) -> None:
        if self.file is None:
            self.dropped += 1
            return
        try:
            self.file.write(data)
        except OSError as exc:
            self.dropped += 1
            self._fail(exc)

    def flush(self) -> None:
        if self.file is None:
            return
        try:
            self.file.flush()
        except OSError as exc:
            self._fail(exc)

    def close(self) -> None:
        if self.file is None:
            return
        self.flush()
        if self.file is not None:
            try:
                self.file.close()
            except OSError:
                pass
            self.file = None


class JsonLinesLog(GuardedFile):
    """Structured run log. Buffered writes, flushed by the app at least every
    log.flush_interval_s (<= 1 s) and after every event, so a crash loses at most
    the last second of ticks."""

    def __init__(self, path: Path, on_failure: Callable[[Path, str], None] | None = None):
        super().__init__(path, binary=False, on_failure=on_failure)
        if self.file is not None and _ends_torn(path):
            self._write("\n")    # end the line a killed run left torn: our first record starts clean


    def write(self, record: dict) -> None:
        self._write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")


def _ends_torn(path: Path) -> bool:
    """True if a file does not end with a newline (a run was killed mid-line)."""
    try:
        with path.open("rb") as handle:
            if handle.seek(0, 2) == 0:
                return False
            handle.seek(-1, 2)
            return handle.read(1) != b"\n"
    except OSError:
        return False


# Every record of the boat's log has a "type", every one of the simulator's a "t".
_RECORD_KEYS = frozenset({"type", "t"})


def parse_record_line(line: str) -> dict[str, Any] | None:
    """The JSON object a log line holds, or None. A line torn by a kill or a power
    cut holds none; if the process was restarted, its first record may follow the
    torn bytes on the same line (a log written before the writer ended every torn
    line, or by another tool), and that record is found and kept: the longest tail
    of the line that is a JSON object with a record's key (a nested object at the
    end of the torn record is not one)."""
    try:
        record = json.loads(line)
    except json.JSONDecodeError:
        record = None
        start = line.find("{", 1)
        while start != -1:
            try:
                tail = json.loads(line[start:])
            except json.JSONDecodeError:
                tail = None
            if isinstance(tail, dict) and _RECORD_KEYS & tail.keys():
                record = tail
                break
            start = line.find("{", start + 1)
    return record if isinstance(record, dict) else None


def read_records(path: str | Path) -> Iterator[dict[str, Any]]:
    """Every record of a JSON-lines log (the boat's or the simulator's), in order:
    torn lines are skipped (`parse_record_line`), bytes that are not UTF-8 are
    replaced rather than stopping the reader."""
    with Path(path).open(encoding="utf-8", errors="replace") as handle:
        for line in handle:
            record = parse_record_line(line)
            if record is not None:
                yield record



def split_runs(records: list[dict[str, Any]]) -> list[list[dict[str, Any]]]:
    """The runs of a log (a restarted process appends a new `start`), each from its
    `start` record on; records before the first start form a run of their own."""
    runs: list[list[dict[str, Any]]] = []
    for record in records:
        if record.get("type") == "start" or not runs:
            runs.append([])
        runs[-1].append(record)
    return runs
