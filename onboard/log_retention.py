"""Log retention: at start, the logs of earlier runs go by age and then by total
size, oldest first, so a boat's card never fills with years of runs.

Only files the log's own pattern names are candidates: `log.path` with `{start}`
(and `{boat_id}` filled in) becomes a glob, for the structured logs and their
.tlog siblings; a path without `{start}` names one file, which is appended to and
never deleted. The run about to start is never touched.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

DAY_S = 86400.0


@dataclass(frozen=True, slots=True)
class LogFile:
    path: Path
    mtime_s: float
    size_bytes: int


def to_delete(files: list[LogFile], now_s: float, keep_days: float, keep_total_bytes: float) -> list[LogFile]:
    """Which files go: older than keep_days (0: no age limit), then the oldest of
    what is left until the rest fits in keep_total_bytes (0: no size limit). Pure."""
    by_age = sorted(files, key=lambda f: (f.mtime_s, str(f.path)))
    gone = [f for f in by_age if keep_days > 0 and now_s - f.mtime_s > keep_days * DAY_S]
    left = [f for f in by_age if f not in gone]
    if keep_total_bytes > 0:
        total = sum(f.size_bytes for f in left)
        for f in left:
            if total <= keep_total_bytes:
                break
            gone.append(f)
            total -= f.size_bytes
    return gone


def candidates(pattern: str, boat_id: int, current: list[Path]) -> list[LogFile]:
    """The earlier runs' files of a log pattern (none if it has no {start})."""
    if "{start}" not in pattern:
        return []
    base = Path(pattern.format(boat_id=boat_id, start="*"))
    keep = {p.resolve() for p in current}
    found: dict[Path, LogFile] = {}
    for glob in (base.name, base.with_suffix(".tlog").name):
        for path in base.parent.glob(glob):
            try:
                if path.resolve() in keep or not path.is_file():
                    continue
                stat = path.stat()
            except OSError:
                continue
            found[path] = LogFile(path, stat.st_mtime, stat.st_size)
    return list(found.values())


def prune(pattern: str, boat_id: int, current: list[Path], now_s: float, keep_days: float,
          keep_total_mb: float) -> tuple[list[Path], list[str]]:
    """Delete what `to_delete` chooses. Returns (deleted paths, problems)."""
    deleted, problems = [], []
    for f in to_delete(candidates(pattern, boat_id, current), now_s, keep_days, keep_total_mb * 1e6):
        try:
            f.path.unlink()
            deleted.append(f.path)
        except OSError as exc:
            problems.append(f"{f.path}: {exc.strerror or exc}")
    return deleted, problems
