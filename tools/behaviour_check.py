"""Check that a change left the simulated runs exactly as they were.

    python tools/behaviour_check.py record DIR [--scenarios raft-2x3,x-5,dock,line]
                                           [--seed N] [--duration S]
    python tools/behaviour_check.py compare BEFORE AFTER [--ignore KEY,KEY]

`record` runs `scarab swarm NAME --speed max --no-plots` for each scenario (its
own seed unless --seed; to its end unless --duration) into DIR/NAME, with the code of the checkout it is run from (the
working directory comes first on the import path, so a second git worktree can
record the code before a change while this one holds the code after it).

`compare` reads every JSON-lines log of both records (`sim.jsonl` and each
`boat-<i>.jsonl`) line by line and reports the first difference of each file.
Fields that measure the machine rather than the run are left out: wall-clock
stamps, CPU figures, detector timings, latencies and the real-time factor.
Paths are compared with the record's folder taken out. `--ignore` leaves more
keys out of both sides (fields a change added on purpose, e.g. a new log field,
so that what remains can be compared). Exit 0: identical;
1: something differs (each difference printed); 2: bad arguments or a run that
failed.

In lockstep (`--speed max`) a run is a function of its seed, so two records of
the same code are identical; a `camera`-fidelity run is too unless the
simulator timed a boat out (`lockstep_timeouts` in sim-summary.json, which
`compare` prints when it is not zero).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

DEFAULT_SCENARIOS = ("raft-2x3", "x-5", "dock", "line")
RECORD_FILE = "record.json"       # where a record was made from (its checkout's folder)

# Keys whose values depend on the machine and the hour, not on the run.
VOLATILE_KEYS = frozenset({
    "wall_s", "wall_time_s", "startup_wall_s", "rtf", "detect_ms", "detect_ms_mean",
    "step_latency_p50_ms", "step_latency_p99_ms", "sim_cpu_pct", "cpu_per_boat_pct",
    "traceback",
    "after_s",                      # wall seconds a connection took
    "rx_messages", "tx_messages",   # at shutdown: heartbeats are sent on the wall clock
    "mono_s",                       # the boat computer's monotonic clock
    "version", "config_sha256", "boot_id", "host",   # what ran where (a start record's identity)
})


def _normalise(value, roots: dict[str, str], ignored: frozenset[str] = frozenset()):
    """The record without its volatile (and ignored) keys, and with the run folder
    and the checkout that ran it taken out of paths."""
    if isinstance(value, dict):
        return {k: _normalise(v, roots, ignored) for k, v in value.items()
                if k not in VOLATILE_KEYS and k not in ignored}
    if isinstance(value, list):
        return [_normalise(v, roots, ignored) for v in value]
    if isinstance(value, str):
        for root, name in roots.items():
            value = value.replace(root, name)
    return value


def _roots(record_dir: Path, run_dir: Path) -> dict[str, str]:
    roots = {str(run_dir.resolve()): "<run>"}
    try:
        roots[json.loads((record_dir / RECORD_FILE).read_text())["checkout"]] = "<checkout>"
    except (OSError, ValueError, KeyError):
        pass
    return roots


def _records(path: Path, roots: dict[str, str], ignored: frozenset[str] = frozenset()) -> list:
    records = []
    with path.open(encoding="utf-8") as handle:
        for number, line in enumerate(handle, 1):
            try:
                records.append(_normalise(json.loads(line), roots, ignored))
            except json.JSONDecodeError:
                records.append({"<unreadable line>": number})
    return _without_teardown_races([_without_event_timing(r) for r in records])


# In an event (written whenever something happens, between messages) these say when
# the event was written relative to the telemetry, which is the scheduler's business;
# in a tick record they are the tick's own and are compared.
EVENT_TIMING_KEYS = frozenset({"ap_time_ms", "utc_s"})
# Events a boat writes about its link while the simulator shuts down.
TEARDOWN_EVENT_PREFIXES = ("perception_", "link_")


def _without_event_timing(record):
    if isinstance(record, dict) and record.get("type") in ("event", "start"):
        return {k: v for k, v in record.items() if k not in EVENT_TIMING_KEYS}
    return record


def _without_teardown_races(records: list) -> list:
    """A boat log's records after its last control tick are written while the
    simulator shuts down: whether the perception stream was seen to close, and how
    ("closed" or "reset"), and whether it reconnected before the boat stopped, is
    wall-clock timing. Of them only the shutdown record is compared, without its
    connection count."""
    last_tick = max((i for i, r in enumerate(records) if isinstance(r, dict) and r.get("type") == "tick"),
                    default=None)
    if last_tick is None:
        return records
    tail = []
    for record in records[last_tick + 1:]:
        if isinstance(record, dict) and str(record.get("event", "")).startswith(TEARDOWN_EVENT_PREFIXES):
            continue
        if isinstance(record, dict) and record.get("event") == "shutdown":
            record = {k: v for k, v in record.items() if k != "perception_connects"}
        tail.append(record)
    return records[:last_tick + 1] + tail


def _first_difference(a, b, where: str = "") -> str | None:
    if isinstance(a, dict) and isinstance(b, dict):
        for key in sorted(set(a) | set(b)):
            if key not in a:
                return f"{where}{key}: only after ({b[key]!r})"
            if key not in b:
                return f"{where}{key}: only before ({a[key]!r})"
            found = _first_difference(a[key], b[key], f"{where}{key}.")
            if found:
                return found
        return None
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        for i, (x, y) in enumerate(zip(a, b)):
            found = _first_difference(x, y, f"{where}[{i}].")
            if found:
                return found
        return None
    if a != b or type(a) is not type(b):
        return f"{where.rstrip('.')}: {a!r} before, {b!r} after"
    return None


def compare_logs(before: Path, after: Path, ignored: frozenset[str] = frozenset()) -> list[str]:
    """Every log file of one scenario's two runs: a list of differences (empty: identical)."""
    problems = []
    names_before = sorted(p.name for p in before.glob("*.jsonl"))
    names_after = sorted(p.name for p in after.glob("*.jsonl"))
    if names_before != names_after:
        problems.append(f"{after.name}: log files differ: {names_before} before, {names_after} after")
    for name in sorted(set(names_before) & set(names_after)):
        a = _records(before / name, _roots(before.parent, before), ignored)
        b = _records(after / name, _roots(after.parent, after), ignored)
        for line, (x, y) in enumerate(zip(a, b), 1):
            found = _first_difference(x, y)
            if found:
                problems.append(f"{after.name}/{name} line {line}: {found}")
                break
        else:
            if len(a) != len(b):
                problems.append(f"{after.name}/{name}: {len(a)} records before, {len(b)} after")
    return problems


def _lockstep_timeouts(run: Path) -> int | None:
    try:
        return json.loads((run / "sim-summary.json").read_text()).get("lockstep_timeouts")
    except (OSError, ValueError):
        return None


def record(out: Path, scenarios: list[str], seed: int | None = None, duration_s: float | None = None) -> int:
    out.mkdir(parents=True, exist_ok=True)
    (out / RECORD_FILE).write_text(json.dumps({"checkout": os.getcwd(), "scenarios": scenarios,
                                               "seed": seed, "duration_s": duration_s}))
    extra = ([] if seed is None else ["--seed", str(seed)]) + ([] if duration_s is None else
                                                               ["--duration", f"{duration_s:g}"])
    for name in scenarios:
        run_dir = (out / name).resolve()
        print(f"behaviour_check: {name} -> {run_dir}", flush=True)
        # The working directory first on the path: this checkout's code, not the installed one.
        env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [os.getcwd(), os.environ.get("PYTHONPATH")])))
        result = subprocess.run([sys.executable, "-m", "onboard.cli", "swarm", name, "--out", str(run_dir),
                                 "--speed", "max", "--no-plots", *extra], env=env, stdout=subprocess.DEVNULL)
        if result.returncode != 0:
            print(f"behaviour_check: {name} failed (exit {result.returncode})", file=sys.stderr)
            return 2
    return 0


def compare(before: Path, after: Path, ignored: frozenset[str] = frozenset()) -> int:
    problems = []
    runs = sorted(p.name for p in before.iterdir() if p.is_dir())
    if not runs:
        print(f"behaviour_check: no runs in {before}", file=sys.stderr)
        return 2
    for name in runs:
        if not (after / name).is_dir():
            problems.append(f"{name}: not recorded in {after}")
            continue
        for run in (before / name, after / name):
            timeouts = _lockstep_timeouts(run)
            if timeouts:
                print(f"behaviour_check: note: {run} had {timeouts} lockstep timeout(s); "
                      "it need not repeat exactly")
        found = compare_logs(before / name, after / name, ignored)
        print(f"behaviour_check: {name}: " + ("identical" if not found else f"{len(found)} file(s) differ"))
        problems += found
    for line in problems:
        print(f"  {line}")
    return 1 if problems else 0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = parser.add_subparsers(dest="action", required=True)
    rec = sub.add_parser("record", help="run the scenarios into DIR")
    rec.add_argument("dir")
    rec.add_argument("--scenarios", default=",".join(DEFAULT_SCENARIOS))
    rec.add_argument("--seed", type=int, default=None, help="every scenario with this seed")
    rec.add_argument("--duration", type=float, default=None, help="sim seconds to run at most")
    cmp_ = sub.add_parser("compare", help="compare two records")
    cmp_.add_argument("before")
    cmp_.add_argument("after")
    cmp_.add_argument("--ignore", default="", help="comma-separated keys to leave out of both sides")
    args = parser.parse_args(argv)
    if args.action == "record":
        return record(Path(args.dir), [s for s in args.scenarios.split(",") if s], args.seed, args.duration)
    return compare(Path(args.before), Path(args.after), frozenset(k for k in args.ignore.split(",") if k))


if __name__ == "__main__":
    sys.exit(main())
