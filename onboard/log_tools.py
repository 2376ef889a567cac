"""`scarab log summary|export|plot LOG`: a boat's structured log as an operator
reads it after a field run (or a simulated one: the same file).

- summary: what ran (software, configuration hash, boot), when (UTC from the
  autopilot when it had it, else the boat computer's clock), for how long, in
  which modes, link losses, errors, how it ended;
- export: one row per control tick, as CSV (or Parquet when pandas and pyarrow
  are installed), every tick field a column, lists as JSON text;
- plot: heading, speed, commands and modes against time, and the track when the
  log has positions (onboard/log_plots.py; needs matplotlib, the [sim] extra).

A log may hold several runs (a restarted process appends): the last one is used
unless --run says otherwise. A torn last line (power lost mid-write) is skipped.
"""
from __future__ import annotations

import argparse
import csv
import json
import sys
from collections import Counter
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from onboard.boat_log import read_records, split_runs

WARNING_SEVERITY = 4     # MAV_SEVERITY_WARNING: this and more severe are warnings


class LogToolError(Exception):
    """One-line reason a log tool cannot do what was asked."""


def load_run(path: str | Path, run: str = "last") -> tuple[list[dict[str, Any]], int, int]:
    """(records of the chosen run, its number from 1, how many runs the log has)."""
    try:
        records = list(read_records(path))
    except OSError as exc:
        raise LogToolError(f"{path}: cannot read ({exc.strerror or exc})") from None
    runs = split_runs(records)
    if not runs:
        raise LogToolError(f"{path}: no records (not a boat log, or empty)")
    if run == "last":
        index = len(runs)
    else:
        try:
            index = int(run)
        except ValueError:
            raise LogToolError(f"--run: expected 'last' or a number 1..{len(runs)}, got {run!r}") from None
        if not 1 <= index <= len(runs):
            raise LogToolError(f"--run {index}: the log has {len(runs)} run(s)")
    return runs[index - 1], index, len(runs)


def _utc_text(seconds: float | None) -> str:
    if seconds is None:
        return "unknown"
    return datetime.fromtimestamp(seconds, timezone.utc).strftime("%Y-%m-%d %H:%M:%S UTC")


def summarise(records: list[dict[str, Any]]) -> dict[str, Any]:
    """The figures of one run. Pure."""
    start = next((r for r in records if r.get("type") == "start"), {})
    ticks = [r for r in records if r.get("type") == "tick"]
    events = [r for r in records if r.get("type") == "event"]
    names = Counter(r.get("event") for r in events)
    period = start.get("period_s") or 0.1
    utc = next((r["utc_s"] for r in records if r.get("utc_s") is not None), None)
    first_tick_utc = next((r["utc_s"] for r in ticks if r.get("utc_s") is not None), None)
    modes = Counter(r.get("mode") for r in ticks)
    errors = [r for r in events if r.get("event") in ("error", "crash")]
    complete = next((r for r in events if r.get("event") == "mission_complete"), None)
    return {
        "boat_id": start.get("boat_id"), "name": start.get("name"), "version": start.get("version"),
        "config": start.get("config"), "config_sha256": start.get("config_sha256"),
        "boot_id": start.get("boot_id"), "mission_type": start.get("mission_type"),
        "output_mode": start.get("output_mode"), "manage_mode": start.get("manage_mode"),
        "auto_arm": start.get("auto_arm"), "log_schema": start.get("log_schema"),
        "started_utc_s": utc if utc is not None else start.get("wall_s"),
        "started_clock": "autopilot" if utc is not None else "boat computer",
        "first_tick_utc_s": first_tick_utc,
        "ticks": len(ticks),
        "first_t_s": ticks[0]["t_s"] if ticks else None,
        "last_t_s": ticks[-1]["t_s"] if ticks else None,
        "mode_s": {str(mode): round(n * period, 1) for mode, n in modes.most_common()},
        "in_control_s": round(sum(1 for r in ticks if r.get("in_control")) * period, 1),
        "armed_s": round(sum(1 for r in ticks if r.get("armed")) * period, 1),
        "link_losses": names.get("link_lost", 0),
        "link_lost_s": round(sum(r.get("lost_s") or 0.0 for r in events if r.get("event") == "link_regained"), 1),
        "mission_complete_t_s": None if complete is None else complete.get("t_s"),
        "stood_down": names.get("stood_down", 0) > 0,
        "taken_over": names.get("control_taken_over", 0),
        "commands_refused": names.get("command_refused", 0),
        "autopilot_warnings": sum(1 for r in events if r.get("event") == "autopilot_text"
                                  and (r.get("severity") if r.get("severity") is not None else 9)
                                  <= WARNING_SEVERITY),
        "errors": len(errors),
        "first_error": errors[0].get("error") if errors else None,
        "log_stopped": [r.get("path") for r in events if r.get("event") == "log_stopped"],
        "clean_stop": names.get("shutdown", 0) > 0,
    }


def summary_lines(s: dict[str, Any], path: str, run: int, runs: int) -> list[str]:
    duration = (s["last_t_s"] - s["first_t_s"]) if s["ticks"] else 0.0
    modes = ", ".join(f"{m} {t:g} s" for m, t in s["mode_s"].items()) or "none"
    lines = [
        f"{path}: run {run} of {runs}",
        f"boat {s['boat_id']} ({s['name']}), mission {s['mission_type']}, output {s['output_mode']}",
        f"software {s['version']}",
        f"config {s['config']} sha256 {(s['config_sha256'] or '?')[:16]}, boot {s['boot_id']}",
        f"arming: {'the process arms' if s['auto_arm'] else 'a person arms'}, mode "
        f"{'selected by the process' if s['manage_mode'] else 'selected by a person'}",
        f"started {_utc_text(s['started_utc_s'])} ({s['started_clock']} clock)",
        f"{s['ticks']} ticks over {duration:.1f} s of autopilot time"
        + (f" (t {s['first_t_s']:.1f} .. {s['last_t_s']:.1f} s)" if s["ticks"] else ""),
        f"modes: {modes}; in control {s['in_control_s']:g} s, armed {s['armed_s']:g} s",
        f"link lost {s['link_losses']} time(s), {s['link_lost_s']:g} s in all",
        "mission complete at t=" + (f"{s['mission_complete_t_s']:.1f} s" if s["mission_complete_t_s"] is not None
                                    else "- (not completed)")
        + ("; stood down (HOLD)" if s["stood_down"] else ""),
        f"taken over by a person {s['taken_over']} time(s); commands refused {s['commands_refused']}; "
        f"autopilot warnings {s['autopilot_warnings']}",
        f"errors {s['errors']}" + (f" (first: {s['first_error']})" if s["first_error"] else ""),
    ]
    if s["log_stopped"]:
        lines.append(f"logging stopped mid-run for {', '.join(map(str, s['log_stopped']))}")
    lines.append("ended with a clean stop" if s["clean_stop"]
                 else "no shutdown record: the process was killed, crashed or lost power")
    return lines


def tick_table(records: list[dict[str, Any]]) -> tuple[list[str], list[list[Any]]]:
    """(columns, rows): one row per tick, columns in the order fields first appear.
    Lists and mappings become JSON text so every cell is a scalar. Pure."""
    ticks = [r for r in records if r.get("type") == "tick"]
    columns: dict[str, None] = {}
    for record in ticks:
        for key in record:
            if key != "type":
                columns.setdefault(key, None)
    names = list(columns)

    def cell(value):
        return json.dumps(value, separators=(",", ":")) if isinstance(value, (list, dict)) else value
    return names, [[cell(r.get(name)) for name in names] for r in ticks]


def write_table(columns: list[str], rows: list[list[Any]], out: Path, fmt: str) -> None:
    if fmt == "parquet":
        try:
            import pandas as pd
            import pyarrow  # noqa: F401  (pandas' Parquet engine)
        except ImportError:
            raise LogToolError("Parquet needs pandas and pyarrow (pip install pandas pyarrow); "
                               "--format csv needs nothing") from None
        pd.DataFrame(rows, columns=columns).to_parquet(out, index=False)
        return
    with out.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(columns)
        writer.writerows([["" if v is None else v for v in row] for row in rows])


# ---------------------------------------------------------------------------- commands

def register(subparsers) -> None:
    from onboard.cli import add_command, add_group
    actions = add_group(subparsers, "log", help="read a boat's log: summary, export, plot")
    summary = add_command(actions, "summary", _summary, help="what a run did, in a dozen lines",
                          description="Software, configuration and boot of a run, its start time, "
                          "duration, modes, link losses, errors and how it ended.",
                          examples=[("scarab log summary boat3-20250601-101500.jsonl",
                                     "what a boat's run did")])
    export = add_command(actions, "export", _export, help="one row per control tick as CSV or Parquet",
                         description="Writes the run's control ticks as a table: every tick field "
                         "a column (lists as JSON text), one row per tick.",
                         examples=[("scarab log export boat3.jsonl --out boat3.csv", "a run as a table")])
    plot = add_command(actions, "plot", _plot, help="heading, speed, commands, modes and track as PNG",
                       description="Plots of one run from the boat's own log (needs the [sim] extra).",
                       examples=[("scarab log plot boat3.jsonl --out plots/", "a run's plots")])
    for parser in (summary, export, plot):
        parser.add_argument("log", help="a boat's JSON-lines log")
        parser.add_argument("--run", default="last", help="which run of the log: a number from 1, "
                            "or 'last' (default)")
    summary.add_argument("--json", action="store_true", help="the figures as JSON")
    export.add_argument("--out", default=None, help="table to write (default: LOG with .csv / .parquet)")
    export.add_argument("--format", choices=["csv", "parquet"], default=None,
                        help="csv (default) or parquet (needs pandas and pyarrow); default from --out")
    plot.add_argument("--out", default=None, help="folder for the PNGs (default: beside the log)")


def _fail(prog: str, message: str) -> int:
    print(f"{prog}: {message}", file=sys.stderr)
    return 2


def _summary(args: argparse.Namespace) -> int:
    try:
        records, run, runs = load_run(args.log, args.run)
    except LogToolError as exc:
        return _fail(args.command_prog, str(exc))
    figures = summarise(records)
    if args.json:
        print(json.dumps({"log": args.log, "run": run, "runs": runs, **figures}, indent=2))
    else:
        print("\n".join(summary_lines(figures, args.log, run, runs)))
    return 0


def _export(args: argparse.Namespace) -> int:
    fmt = args.format or ("parquet" if args.out and args.out.endswith(".parquet") else "csv")
    out = Path(args.out) if args.out else Path(args.log).with_suffix(f".{fmt}")
    try:
        records, run, runs = load_run(args.log, args.run)
        columns, rows = tick_table(records)
        write_table(columns, rows, out, fmt)
    except LogToolError as exc:
        return _fail(args.command_prog, str(exc))
    except OSError as exc:
        return _fail(args.command_prog, f"cannot write {out} ({exc.strerror or exc})")
    print(f"{out}: {len(rows)} ticks x {len(columns)} columns (run {run} of {runs})")
    return 0


def _plot(args: argparse.Namespace) -> int:
    from onboard.cli import require_extra
    require_extra("sim")
    from onboard.log_plots import write_log_plots
    try:
        records, run, _ = load_run(args.log, args.run)
    except LogToolError as exc:
        return _fail(args.command_prog, str(exc))
    out = Path(args.out) if args.out else Path(args.log).parent
    out.mkdir(parents=True, exist_ok=True)
    for path in write_log_plots(records, out, Path(args.log).stem):
        print(f"plot {path}")
    return 0
