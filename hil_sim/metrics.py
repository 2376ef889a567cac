"""metrics.json for a run, computed from the simulator's log (truth) and the
scenario alone, so any run folder can be re-scored."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from hil_sim.metrics_faults import _output_mode, fault_figures
from hil_sim.metrics_line import cross_track_figures, line_scoring
from hil_sim.run_log import read_run_log
from hil_sim.scenario import Scenario

DEFAULT_TOLERANCE_M = 0.1
DEFAULT_HULL_RADIUS_M = 0.6


def formation_timeline(scenario: Scenario, steps: list[dict[str, Any]]):
    """(times_s, e_f_m, per-agent e_f,i rows, positions (T, N, 2)) from truth, in shape order."""
    import numpy as np

    from onboard.formation.metrics import formation_error
    from onboard.formation.shapes import load_shape

    shape = load_shape(scenario.fleet.shape)
    index = {boat_id: k for k, boat_id in enumerate(shape.ids)}
    frames: dict[float, np.ndarray] = {}
    for record in steps:
        frame = frames.setdefault(record["t"], np.full((shape.n, 2), np.nan))
        frame[index[record["boat"]]] = (record["north_m"], record["east_m"])
    scored = spares_scoring(scenario, shape) if shape.spares else None
    times, e_f, per_agent, positions = [], [], [], []
    for t in sorted(frames):
        frame = frames[t]
        if np.isnan(frame).any():
            continue            # a torn last step of a crashed run
        if scored is None:
            error = formation_error(frame, shape)
            per_agent.append(error.per_agent_m)
        else:
            part = scored(t)
            rows = [index[b] for b in part.ids]
            error = formation_error(frame[rows], part)
            row = np.full(shape.n, np.nan)
            row[rows] = error.per_agent_m
            per_agent.append(row)
        times.append(t)
        e_f.append(error.e_f_m)
        positions.append(frame)
    return shape, times, e_f, per_agent, positions


def spares_scoring(scenario: Scenario, shape):
    """t -> the places filled at t (named by the bays in them) for a shape with spares,
    the bays out being those the scenario has disabled by t."""
    from hil_sim.faults import disabled_bays
    from onboard.formation.spares import scored_shape

    out = disabled_bays(scenario.faults)
    cache: dict[frozenset, Any] = {}

    def at(t: float):
        key = frozenset(b for b, start_s in out.items() if start_s <= t)
        if key not in cache:
            cache[key] = scored_shape(shape, key)
        return cache[key]
    return at


def formation_figures(scenario: Scenario, steps: list[dict[str, Any]]) -> dict[str, Any]:
    from onboard.formation.metrics import SeparationTracker, convergence_time_s

    tolerance = float(scenario.metrics.get("tolerance_m", DEFAULT_TOLERANCE_M))
    hull_radius = float(scenario.metrics.get("hull_radius_m", DEFAULT_HULL_RADIUS_M))
    _, times, e_f, per_agent, positions = formation_timeline(scenario, steps)
    if not times:
        return {"converged": False, "e_t_s": None, "e_f_final_m": None, "e_f_tolerance_m": tolerance,
                "min_separation_m": None, "collisions": 0}
    tracker = SeparationTracker(hull_radius)
    for frame in positions:
        tracker.update(frame)
    e_t = convergence_time_s(times, e_f, tolerance, step_s=scenario.control_period_s)
    final = e_f[-1]
    obstacles = obstacle_figures(scenario.obstacles, positions, hull_radius) if scenario.obstacles else {}
    return {
        "converged": e_t is not None and final < tolerance,
        "e_t_s": None if e_t is None else round(e_t, 2),
        "e_f_final_m": round(final, 4),
        "e_f_tolerance_m": tolerance,
        "e_f_initial_m": round(e_f[0], 3),
        "min_separation_m": round(tracker.min_separation_m, 3),
        "hull_radius_m": hull_radius,
        "collisions": tracker.collisions,
        **obstacles,
    }


def obstacle_figures(obstacles, positions, hull_radius_m: float) -> dict[str, Any]:
    """obstacle_contacts: onsets of a hull's circle overlapping an obstacle, per boat and
    obstacle; min_obstacle_distance_m: the smallest gap between a hull's circle and an
    obstacle's edge over the run (negative: on it), like min_separation_m between hulls."""
    contacts = 0
    smallest = math.inf
    touching: set[tuple[int, int]] = set()
    for frame in positions:
        for k, (north, east) in enumerate(frame):
            for o in obstacles:
                gap = o.nearest(float(north), float(east)).signed_distance_m - hull_radius_m
                smallest = min(smallest, gap)
                key = (k, o.obstacle_id)
                if gap < 0.0:
                    if key not in touching:
                        contacts += 1
                        touching.add(key)
                else:
                    touching.discard(key)
    return {"obstacle_contacts": contacts,
            "min_obstacle_distance_m": None if smallest == math.inf else round(smallest, 3)}


def _output_modes(scenario: Scenario, out_dir: Path) -> list[str]:
    """What the boats ran: their config files in the run folder, else the scenario."""
    return sorted({_output_mode(spec, out_dir) for spec in scenario.boats})


def compute_metrics(scenario: Scenario, out_dir: Path, completed: bool = True) -> dict[str, Any]:
    steps, events = read_run_log(out_dir / "sim.jsonl")
    summary_path = out_dir / "sim-summary.json"
    summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    end_event = next((e for e in events if e.get("event") == "end"), {})
    summary = summary or end_event
    metrics: dict[str, Any] = {
        "scenario": scenario.name,
        "boats": len(scenario.boats),
        "seed": scenario.seed,
        "output_modes": _output_modes(scenario, out_dir),
        "fidelity": scenario.sensing.get("fidelity", "none"),
        "sim_time_s": summary.get("sim_time_s"),
        "wall_time_s": summary.get("wall_time_s"),
        "rtf": summary.get("rtf"),
        "ended_by": summary.get("ended_by", "unknown"),
        "completed": completed and summary.get("ended_by") in ("duration", "mission_complete", "converged",
                                                                "station_held"),
        "lockstep_timeouts": summary.get("lockstep_timeouts"),
        "unconfirmed_sends": summary.get("unconfirmed_sends"),
    }
    kind = scenario.metrics.get("kind", "line")
    if kind == "formation":
        metrics["shape"] = scenario.fleet.shape if scenario.fleet else None
        metrics.update(formation_figures(scenario, steps))
    elif kind == "dock":
        from hil_sim.metrics_dock import dock_figures
        metrics.update(dock_figures(scenario, out_dir))
    elif kind == "line":
        settle, margin = line_scoring(scenario)
        per_boat = {}
        for spec in scenario.boats:
            waypoints = spec.boat_config["mission"]["waypoints_ned_m"]
            samples = [s for s in steps if s["boat"] == spec.boat_id]
            per_boat[spec.boat_id] = cross_track_figures(samples, waypoints, settle, margin)
        rms_values = [v["cross_track_rms_m"] for v in per_boat.values() if v["cross_track_rms_m"] is not None]
        max_values = [v["cross_track_max_m"] for v in per_boat.values() if v["cross_track_max_m"] is not None]
        metrics.update({
            "settle_along_track_m": settle,
            "cross_track_rms_m": max(rms_values) if rms_values else None,
            "cross_track_max_m": max(max_values) if max_values else None,
            "per_boat": {str(k): v for k, v in per_boat.items()},
        })
    if scenario.faults:
        metrics.update(fault_figures(scenario, steps, out_dir))
    if kind == "formation" and any(f.kind == "gust" for f in scenario.faults):
        from hil_sim.metrics_gust import gust_formation_figures
        metrics.update(gust_formation_figures(scenario, steps))
    if kind == "formation" and any(f.kind == "disable" for f in scenario.faults):
        from hil_sim.metrics_spares import spares_figures
        metrics.update(spares_figures(scenario, steps, out_dir))
    return metrics


def write_metrics(scenario: Scenario, out_dir: Path, completed: bool = True,
                  extra: dict[str, Any] | None = None) -> dict[str, Any]:
    metrics = {**compute_metrics(scenario, out_dir, completed), **(extra or {})}
    (out_dir / "metrics.json").write_text(json.dumps(metrics, indent=2) + "\n")
    return metrics
