"""A campaign's rows: one per finished run, journalled as they come, and runs.csv.

DIR/rows.jsonl is the journal: a row is appended (and flushed) the moment its
run is over, so an interrupted campaign keeps every finished run, and a rerun
of the same campaign skips them. DIR/runs.csv is rewritten from the journal
in campaign order (group by group, seeds as listed) after every row.
"""
from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any, Iterable

JOURNAL = "rows.jsonl"
RUNS_CSV = "runs.csv"
STATUSES = ("ok", "failed", "timeout")

# First in runs.csv, in this order; every other scalar of metrics.json follows, sorted.
LEADING_COLUMNS = ("group", "scenario", "seed", "fidelity", "overrides", "status", "passed", "reason",
                   "converged", "ended_by", "e_t_s", "e_f_final_m", "min_separation_m", "collisions",
                   "lockstep_timeouts", "unconfirmed_sends", "lockstep_kept", "sim_time_s", "run_wall_s",
                   "wall_time_s", "rtf")
TRAILING_COLUMNS = ("host", "port_base", "attempt", "run_dir")
# What depends on the machine and its load rather than on the run: a campaign's
# other columns are the same wherever, and however concurrently, it ran.
MACHINE_COLUMNS = ("run_wall_s", "wall_time_s", "rtf", "cpu_per_boat_pct", "host", "port_base",
                   "attempt", "finished_at", "step_latency_p50_ms", "step_latency_p99_ms", "sim_cpu_pct",
                   "startup_wall_s")


def append_row(out_dir: Path, row: dict[str, Any]) -> None:
    with (out_dir / JOURNAL).open("a", encoding="utf-8") as journal:
        journal.write(json.dumps(row, sort_keys=True) + "\n")
        journal.flush()


def read_rows(out_dir: Path) -> dict[str, dict[str, Any]]:
    """run id -> its latest row. A torn last line (the campaign was killed while
    writing it) is ignored: that run is simply run again."""
    rows: dict[str, dict[str, Any]] = {}
    path = out_dir / JOURNAL
    if not path.exists():
        return rows
    for line in path.read_text(encoding="utf-8").splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and "group" in row and "seed" in row:
            rows[f"{row['group']}/seed-{row['seed']}"] = row
    return rows


def columns(rows: Iterable[dict[str, Any]]) -> list[str]:
    seen: set[str] = set()
    for row in rows:
        seen.update(row)
    fixed = set(LEADING_COLUMNS) | set(TRAILING_COLUMNS)
    return ([c for c in LEADING_COLUMNS] + sorted(seen - fixed - {"finished_at"})
            + [c for c in TRAILING_COLUMNS])


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (dict, list)):
        return json.dumps(value, sort_keys=True, separators=(",", ":"))
    return str(value)


def write_runs_csv(out_dir: Path, rows: list[dict[str, Any]]) -> Path:
    path = out_dir / RUNS_CSV
    names = columns(rows)
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(names)
        for row in rows:
            writer.writerow([_cell(row.get(name)) for name in names])
    tmp.replace(path)
    return path


def read_runs_csv(path: Path) -> list[dict[str, str]]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def scalar_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """Every scalar of a metrics.json (lists of scalars joined by '+')."""
    flat: dict[str, Any] = {}
    for key, value in metrics.items():
        if isinstance(value, (str, int, float, bool)) or value is None:
            flat[key] = value
        elif isinstance(value, list) and all(isinstance(v, (str, int, float)) for v in value):
            flat[key] = "+".join(map(str, value))
    return flat


def judge(row: dict[str, Any], e_t_limit_s: float | None) -> tuple[bool, str]:
    """(passed, a one-line reason). A formation run passes when it formed, held
    e_f below the tolerance until the end condition stopped it, no two hulls
    touched and the hull gap stayed positive, no hull touched an obstacle, and (when the group sets one)
    within its e_t limit. Any other run passes when it completed."""
    status = row.get("status")
    if status != "ok":
        return False, row.get("reason") or status or "no result"
    if "collisions" not in row:
        return (bool(row.get("completed")),
                "completed" if row.get("completed") else f"did not complete (ended by {row.get('ended_by')})")
    collisions = row.get("collisions") or 0
    gap = row.get("min_separation_m")
    e_t = row.get("e_t_s")
    e_f = row.get("e_f_final_m")
    if collisions or (gap is not None and gap <= 0):
        return False, f"contact: {collisions} collision(s), smallest hull gap {gap} m"
    touched, clearance = row.get("obstacle_contacts") or 0, row.get("min_obstacle_distance_m")
    if touched or (clearance is not None and clearance <= 0):
        return False, f"aground: {touched} obstacle contact(s), smallest gap to an obstacle {clearance} m"
    if not row.get("converged") or e_t is None:
        return False, (f"did not form: e_f {e_f} m when the run ended ({row.get('ended_by')}) "
                       f"at {row.get('sim_time_s')} s")
    if row.get("ended_by") != "converged":
        return False, f"formed at {e_t} s but did not hold (ended by {row.get('ended_by')})"
    if e_t_limit_s is not None and e_t > e_t_limit_s:
        return False, f"formed late: e_t {e_t} s > {e_t_limit_s:g} s"
    return True, f"formed at {e_t} s, smallest hull gap {gap} m"


def percentile(values: list[float], q: float) -> float | None:
    """Linear-interpolated percentile (q in 0..100); None for no values."""
    if not values:
        return None
    ordered = sorted(values)
    rank = (len(ordered) - 1) * q / 100.0
    low, high = math.floor(rank), math.ceil(rank)
    return ordered[low] + (ordered[high] - ordered[low]) * (rank - low)
