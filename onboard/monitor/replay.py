"""A finished run, from its logs, as the monitor shows it: at any time of the run
the state each boat would have published then (its newest tick record through
onboard/comms/state_message.py, the function the boat itself uses), so a
replayed run and a live one are the same page.

A run is a folder (`scarab swarm`'s output: boat-<i>.jsonl, and sim.jsonl) or
boat log files (a field run: /var/lib/scarab/logs/*.jsonl); a log holding
several starts is read from its last. The time line is the boats' own clock
when the run was simulated (every emulated autopilot boots at scenario time
zero, so their clocks agree) and their computers' wall clock otherwise (the
autopilots of a field run booted at different times).
"""
from __future__ import annotations

import bisect
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from onboard.boat_log import parse_record_line
from onboard.comms.state_message import state_body
from onboard.monitor.shapes import ShapeBook


class ReplayError(ValueError):
    """The logs cannot be replayed; str() says which and why, in one line."""


@dataclass
class BoatRun:
    boat_id: int
    name: str
    source: Path
    shape_name: str | None
    times: list[float] = field(default_factory=list)       # on the replay's time line, ascending
    ticks: list[dict[str, Any]] = field(default_factory=list)
    shape_changes: list[tuple[float, str]] = field(default_factory=list)   # (time, shape) from then on

    def shape_at(self, t: float) -> str | None:
        name = self.shape_name
        for when, shape in self.shape_changes:
            if when <= t:
                name = shape
        return name


def _records(path: Path) -> list[dict[str, Any]]:
    records = []
    try:
        lines = path.read_text(encoding="utf-8", errors="replace").splitlines()
    except OSError as exc:
        raise ReplayError(f"{path}: cannot read ({exc.strerror or exc})") from None
    for line in lines:
        record = parse_record_line(line)      # a crash's torn line holds none
        if record is not None:
            records.append(record)
    return records


def _log_files(paths: list[Path]) -> tuple[list[Path], bool]:
    files, simulated = [], False
    for path in paths:
        if path.is_dir():
            found = sorted(path.glob("boat-*.jsonl")) or sorted(p for p in path.glob("*.jsonl") if p.name != "sim.jsonl")
            if not found:
                raise ReplayError(f"{path}: no boat logs (boat-<i>.jsonl) in this folder")
            files += found
            simulated = simulated or (path / "sim.jsonl").exists()
        elif path.is_file():
            files.append(path)
            simulated = simulated or (path.parent / "sim.jsonl").exists()
        else:
            raise ReplayError(f"{path}: no such file or folder")
    return files, simulated


class Replay:
    def __init__(self, paths: list[str | Path], shapes: ShapeBook):
        self.shapes = shapes
        files, self.simulated = _log_files([Path(p) for p in paths])
        self.time_key = "t_s" if self.simulated else "wall_s"
        self.boats: dict[int, BoatRun] = {}
        for path in files:
            records = _records(path)
            starts = [i for i, r in enumerate(records) if r.get("type") == "start"]
            if not starts:
                raise ReplayError(f"{path}: not a boat log (no start record)")
            start = records[starts[-1]]
            boat_id = int(start["boat_id"])
            if boat_id in self.boats:
                raise ReplayError(f"{path}: boat {boat_id} again (also in {self.boats[boat_id].source})")
            if start.get("gains_file"):
                shapes.add_gains_file(start["gains_file"])
            run = BoatRun(boat_id, str(start.get("name") or f"boat{boat_id}"), path, start.get("shape"))
            for record in records[starts[-1]:]:
                when = record.get(self.time_key)
                if not isinstance(when, (int, float)):
                    continue
                if record.get("type") == "tick":
                    run.times.append(float(when))
                    run.ticks.append(record)
                elif record.get("event") == "shape_changed":
                    shapes.add_gains_file(record.get("gains_file"))
                    run.shape_changes.append((float(when), record.get("shape")))
            if run.ticks:
                self.boats[boat_id] = run
        if not self.boats:
            raise ReplayError("no control ticks in " + ", ".join(str(p) for p in paths))
        first = min(run.times[0] for run in self.boats.values())
        if self.time_key == "wall_s":              # seconds from the run's first tick
            for run in self.boats.values():
                run.times = [t - first for t in run.times]
                run.shape_changes = [(t - first, shape) for t, shape in run.shape_changes]
            first = 0.0
        self.t0 = first
        self.t1 = max(run.times[-1] for run in self.boats.values())

    def states_at(self, t: float) -> dict[int, tuple[dict[str, Any], float]]:
        """boat -> (the state it would have published at t, its age), for the boats
        that had ticked by then."""
        out = {}
        for boat, run in self.boats.items():
            k = bisect.bisect_right(run.times, t) - 1
            if k < 0:
                continue
            tick = run.ticks[k]
            swarm = tick.get("swarm")
            body = state_body(tick, boat_id=boat, name=run.name, shape=self.shapes.get(run.shape_at(t)),
                              held=swarm == "held", returning=swarm == "returning")
            out[boat] = (body, max(0.0, t - run.times[k]))
        return out
