"""The fault scenarios' figures in metrics.json, from the simulator's log (truth:
thruster commands, autopilot mode, whether the companion answers) and the boats'
own logs (when each boat noticed and got over what happened). docs/faults.md
says what each figure means."""
from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import yaml

from hil_sim.faults import Fault
from hil_sim.metrics_gust import DEFAULT_BACK_WITHIN_M, gust_line_figures
from hil_sim.metrics_line import line_scoring
from hil_sim.scenario import BoatSpec, Scenario

# what the autopilot is in while the boat process drives it, per output mode
CONTROL_MODES = {"steer_throttle": "MANUAL", "guided": "GUIDED"}


def _boat_params(spec: BoatSpec):
    from hil_sim.autopilot.params import ParamTable, default_params_path
    params = ParamTable()
    params.load_file(default_params_path())
    if spec.params_file:
        params.load_file(spec.params_file)
    return params


def _output_mode(spec: BoatSpec, out_dir: Path) -> str:
    """What the boat ran: its config file in the run folder, else the scenario's.
    The file is the one the launcher wrote there (hil_sim/swarm.py, yaml.safe_dump
    of a mapping), not a person's: it cannot hold a key twice, so it is read
    plainly, not through config_reader's checks."""
    path = out_dir / f"boat-{spec.boat_id}.yaml"
    config = yaml.safe_load(path.read_text()) if path.exists() else spec.boat_config
    return str((config or {}).get("output_mode", "steer_throttle"))


def failsafe_times_s(spec: BoatSpec, output_mode: str) -> tuple[float, float]:
    """(thrust stops, HOLD) after the companion falls silent, from the bay's
    parameters: an RC override lasts RC_OVERRIDE_TIME before the receiver's resting
    sticks take over; a GUIDED target 3 s (Rover's constant); the GCS failsafe
    takes FS_ACTION after FS_GCS_TIMEOUT + FS_TIMEOUT."""
    from hil_sim.autopilot.vehicle import GUIDED_TARGET_TIMEOUT_S
    params = _boat_params(spec)
    stop_s = (params.get("RC_OVERRIDE_TIME") if output_mode == "steer_throttle"
              else GUIDED_TARGET_TIMEOUT_S)
    return float(stop_s), float(params.get("FS_GCS_TIMEOUT") + params.get("FS_TIMEOUT"))


def _first_time(samples: list[dict[str, Any]], after_s: float, test) -> float | None:
    for record in samples:
        if record["t"] >= after_s - 1e-9 and test(record):
            return record["t"]
    return None


def link_drop_figures(fault: Fault, samples: list[dict[str, Any]], spec: BoatSpec, output_mode: str,
                      control_period_s: float) -> dict[str, Any]:
    stop_s, hold_s = failsafe_times_s(spec, output_mode)
    zero_at = _first_time(samples, fault.start_s, lambda r: all(c == 0.0 for c in r["thrusters"]))
    hold_at = _first_time(samples, fault.start_s, lambda r: r["mode"] == "HOLD")
    wanted = CONTROL_MODES.get(output_mode, "MANUAL")
    back_at = (None if math.isinf(fault.end_s) else
               _first_time(samples, fault.end_s, lambda r: r["attached"] and r["armed"] and r["mode"] == wanted))
    zero_after = None if zero_at is None else round(zero_at - fault.start_s, 3)
    return {
        **fault.describe(),
        "failsafe_time_s": stop_s,
        "failsafe_hold_time_s": hold_s,
        "thrust_zero_after_loss_s": zero_after,
        # the last command can have left one control period before the drop, and
        # the log samples once per control period
        "thrust_stopped_in_time": zero_after is not None and zero_after <= stop_s + control_period_s + 1e-9,
        "hold_after_loss_s": None if hold_at is None or hold_at >= fault.end_s else round(hold_at - fault.start_s, 3),
        "resumed": back_at is not None,
        "resumed_after_s": None if back_at is None else round(back_at - fault.end_s, 3),
    }


# the boat-log events that are a boat's reaction to a fault, and its recovery
REACTIONS: dict[str, tuple[tuple[str, ...], tuple[str, ...]]] = {
    "thruster": (("thruster_weak", "thruster_dead"), ("thruster_compensated",)),
    "gps_loss": (("position_coasting", "position_uncertain_hold"), ("position_regained",)),
    "camera_blackout": (("sight_lost", "sight_hold"), ("sight_regained",)),
    "fog": (("sight_lost", "sight_hold"), ("sight_regained",)),
    "sensor_noise": (("sight_lost", "sight_hold"), ("sight_regained",)),
    "low_light": (("sight_lost", "sight_hold"), ("sight_regained",)),
    "glare": (("sight_lost", "sight_hold"), ("sight_regained",)),
    "dirty_lens": (("sight_lost", "sight_hold"), ("sight_regained",)),
}


def boat_events(out_dir: Path, boat_id: int) -> list[dict[str, Any]]:
    """The events of a boat's own log (a torn last line is skipped)."""
    path = out_dir / f"boat-{boat_id}.jsonl"
    events = []
    if not path.exists():
        return events
    with path.open(encoding="utf-8") as handle:
        for line in handle:
            if '"type":"event"' not in line:
                continue
            try:
                record = json.loads(line)
            except json.JSONDecodeError:
                continue
            if record.get("t_s") is not None:
                events.append(record)
    return events


def _first_event(events: list[dict[str, Any]], names: tuple[str, ...], after_s: float) -> dict[str, Any] | None:
    return next((e for e in events if e["event"] in names and e["t_s"] >= after_s - 1e-9), None)


def reaction_figures(fault: Fault, events: list[dict[str, Any]]) -> dict[str, Any]:
    """When the boat noticed the fault (its first reaction event after the fault
    began) and when it had got over it (its first recovery event after that), both
    from the fault's start."""
    reacts, recovers = REACTIONS[fault.kind]
    reaction = _first_event(events, reacts, fault.start_s)
    recovery = None if reaction is None else _first_event(events, recovers, reaction["t_s"])
    figures = {
        **fault.describe(),
        "reaction": None if reaction is None else reaction["event"],
        "time_to_react_s": None if reaction is None else round(reaction["t_s"] - fault.start_s, 3),
        "time_to_recover_s": None if recovery is None else round(recovery["t_s"] - fault.start_s, 3),
    }
    if fault.kind == "thruster":
        # a pod is evened out first and found dead by the response, so the verdict can come later
        dead = _first_event(events, ("thruster_dead",), fault.start_s)
        figures["time_to_dead_s"] = None if dead is None else round(dead["t_s"] - fault.start_s, 3)
    return figures


def dock_gps_loss_figures(fault: Fault, events: list[dict[str, Any]]) -> dict[str, Any]:
    """A dock boat's lost fix beyond its reaction: when it stopped (its estimate's
    1-sigma past the mission's bound), when it drove on, and whether it docked
    (its mission's `mission_complete`), the times from the fault's start."""
    hold = _first_event(events, ("position_uncertain_hold",), fault.start_s)
    resumed = None if hold is None else _first_event(events, ("dock_resumed",), hold["t_s"])
    return {
        "time_to_hold_s": None if hold is None else round(hold["t_s"] - fault.start_s, 3),
        "time_to_resume_s": None if resumed is None else round(resumed["t_s"] - fault.start_s, 3),
        "docked": _first_event(events, ("mission_complete",), 0.0) is not None,
    }


def worst(values: list[float | None]) -> float | None:
    """The largest of some figures, or None when there are none or one is unknown
    (a headline over runs or faults is only as known as its worst)."""
    return None if not values or None in values else max(values)


def fault_figures(scenario: Scenario, steps: list[dict[str, Any]], out_dir: Path) -> dict[str, Any]:
    """Per fault, and the scenario's headline figures over all its faults (the
    worst of each)."""
    by_boat: dict[int, list[dict[str, Any]]] = {}
    for record in steps:
        by_boat.setdefault(record["boat"], []).append(record)
    specs = {spec.boat_id: spec for spec in scenario.boats}
    figures: list[dict[str, Any]] = []
    for fault in scenario.faults:
        spec = specs[fault.boat]
        samples = by_boat.get(fault.boat, [])
        if fault.kind == "link_drop":
            figures.append(link_drop_figures(fault, samples, spec, _output_mode(spec, out_dir),
                                             scenario.control_period_s))
        elif fault.kind == "gust" and scenario.metrics.get("kind", "line") == "line":
            settle, margin = line_scoring(scenario)
            figures.append(gust_line_figures(
                fault, samples, spec.boat_config["mission"]["waypoints_ned_m"], settle, margin,
                float(scenario.metrics.get("back_within_m", DEFAULT_BACK_WITHIN_M))))
        elif fault.kind in REACTIONS:
            events = boat_events(out_dir, fault.boat)
            figures.append(reaction_figures(fault, events))
            if fault.kind == "gps_loss" and (spec.boat_config.get("mission") or {}).get("type") == "dock":
                figures[-1].update(dock_gps_loss_figures(fault, events))
        else:
            figures.append(fault.describe())
    out: dict[str, Any] = {"faults": figures}
    links = [f for f in figures if f["kind"] == "link_drop"]
    if links:
        zeros = [f["thrust_zero_after_loss_s"] for f in links]
        out["thrust_zero_after_loss_s"] = worst(zeros)
        out["thrust_stopped_in_time"] = all(f["thrust_stopped_in_time"] for f in links)
        out["failsafe_time_s"] = max(f["failsafe_time_s"] for f in links)
        out["resumed"] = all(f["resumed"] for f in links)
    watched = [f for f in figures if "time_to_react_s" in f]
    if watched:
        # over the faults a boat reacted to (a fog bank's far boats may see nothing amiss)
        reacted = [f for f in watched if f["time_to_react_s"] is not None]
        out["reacted"] = len(reacted)
        out["time_to_react_s"] = max((f["time_to_react_s"] for f in reacted), default=None)
        recovered = [f["time_to_recover_s"] for f in reacted]
        out["time_to_recover_s"] = worst(recovered)
    docks = [f for f in figures if "docked" in f]
    if docks:
        holds = [f["time_to_hold_s"] for f in docks if f["time_to_hold_s"] is not None]
        out["time_to_hold_s"] = max(holds, default=None)
        resumes = [f["time_to_resume_s"] for f in docks if f["time_to_hold_s"] is not None]
        out["time_to_resume_s"] = worst(resumes)
        out["docked"] = all(f["docked"] for f in docks)
    gusts = [f for f in figures if "push_off_max_m" in f]
    if gusts:
        pushes = [f["push_off_max_m"] for f in gusts]
        out["push_off_max_m"] = worst(pushes)
        for key in ("back_within_s", "time_to_recover_s"):
            values = [f[key] for f in gusts]
            out.setdefault(key, worst(values))
    return out
