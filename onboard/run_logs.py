"""Opening a run's logs at start: retention first (it may free the space the new
run needs), then the structured log and the raw MAVLink log beside it.

A disk that is full at start is not a reason to stop the boat (that would be a
restart loop under systemd): the run goes on without the log that could not be
opened, and says so loudly. Any other failure to open the structured log (no
such folder, no permission) is an installation fault: `LogOpenError`.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

from onboard.boat_log import DISK_FULL_ERRNOS, JsonLinesLog, LogConfig, tlog_path_for
from onboard.log_retention import prune
from onboard.tlog import TlogWriter


class LogOpenError(Exception):
    """The structured log cannot be opened for a reason other than a full disk."""


@dataclass
class RunLogs:
    log: JsonLinesLog
    tlog: TlogWriter | None
    notes: list[str] = field(default_factory=list)    # what the operator must hear at start

    def files(self) -> list:
        return [f for f in (self.log, self.tlog) if f is not None]

    def watch(self, on_failure: Callable[[Path, str], None]) -> None:
        """Who hears of a log that stops mid-run."""
        for f in self.files():
            f.on_failure = on_failure

    def close(self) -> None:
        for f in self.files():
            f.close()


def open_run_logs(cfg: LogConfig, path: Path, boat_id: int, pattern: str) -> RunLogs:
    tlog_path = tlog_path_for(path) if cfg.tlog else None
    current = [path] + ([tlog_path] if tlog_path else [])
    notes = []
    deleted, problems = prune(pattern, boat_id, current, time.time(), cfg.keep_days, cfg.keep_total_mb)
    if deleted:
        notes.append(f"log retention: deleted {len(deleted)} old log file(s) (log.keep_days "
                     f"{cfg.keep_days:g}, log.keep_total_mb {cfg.keep_total_mb:g})")
    notes += [f"log retention: cannot delete {p}" for p in problems]
    try:
        log = JsonLinesLog(path)
    except OSError as exc:
        if exc.errno not in DISK_FULL_ERRNOS:
            raise LogOpenError(f"cannot open log {path}: {exc.strerror or exc}") from None
        log = JsonLinesLog.unopened(path, exc.strerror or str(exc))
        notes.append(f"WARNING: cannot open log {path} ({log.failed}): running WITHOUT a log")
    tlog = None
    if tlog_path is not None:
        try:
            tlog = TlogWriter(tlog_path)
        except OSError as exc:
            notes.append(f"WARNING: cannot open MAVLink log {tlog_path} ({exc.strerror or exc}): "
                         "running without it")
    return RunLogs(log, tlog, notes)
