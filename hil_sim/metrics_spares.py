"""The `spares` figures in metrics.json: which bays the boats declared disabled and
when, how long the swap took, which spares took which places, from the simulator's
log (truth) and the boats' own logs (docs/formation.md, "Spares")."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from hil_sim.faults import disabled_bays
from hil_sim.metrics_faults import _first_time, boat_events, failsafe_times_s, _output_mode, worst
from hil_sim.scenario import Scenario


def _round(value: float | None, digits: int = 2) -> float | None:
    return None if value is None else round(value, digits)


def spares_figures(scenario: Scenario, steps: list[dict[str, Any]], out_dir: Path) -> dict[str, Any]:
    """disabled: per disabled bay, when it stopped, when its pods were at zero, when the
    first boat declared it on its own, how many did, and when every live boat held it
    out (declared itself or told over the bus: `swap_s` from the stop; the worst of
    the bays: `declare_s_max` for the first boat's own declaration, `swap_s_max` for
    everyone's); declared:
    every bay some boat declared (a bay that was never disabled there is a false
    alarm); spares_used: the spares in places at the end (truth's bays out);
    refilled_s: from the last stop until e_f on the filled places held below the
    tolerance (the convergence test's 1 s); live_min_separation_m: the smallest hull
    gap of a pair with a live boat in it (min_separation_m counts two disabled hulls
    that drift into each other too, which no boat can keep apart)."""
    from hil_sim.metrics import DEFAULT_HULL_RADIUS_M, formation_timeline
    from onboard.formation.metrics import convergence_time_s, separations_m
    from onboard.formation.shapes import load_shape
    from onboard.formation.spares import slot_holders

    shape = load_shape(scenario.fleet.shape)
    out = disabled_bays(scenario.faults)
    specs = {spec.boat_id: spec for spec in scenario.boats}
    live = [b for b in shape.ids if b not in out]
    events = {b: boat_events(out_dir, b) for b in shape.ids}
    by_boat: dict[int, list[dict[str, Any]]] = {}
    for record in steps:
        by_boat.setdefault(record["boat"], []).append(record)

    declared: dict[int, list[tuple[int, float]]] = {}      # bay -> (boat, time) of own declarations
    held_out: dict[int, dict[int, float]] = {}             # bay -> boat -> first time out in its view
    for boat, evs in events.items():
        for e in evs:
            if e["event"] == "bay_disabled":
                declared.setdefault(int(e["bay"]), []).append((boat, e["t_s"]))
            elif e["event"] == "spares_switched":
                for bay in e.get("out") or ():
                    held_out.setdefault(int(bay), {}).setdefault(boat, e["t_s"])
    per_bay = []
    for bay, at_s in sorted(out.items(), key=lambda item: item[1]):
        spec = specs[bay]
        stop_s, _ = failsafe_times_s(spec, _output_mode(spec, out_dir))
        zero_at = _first_time(by_boat.get(bay, []), at_s, lambda r: all(c == 0.0 for c in r["thrusters"]))
        own = sorted(t for _, t in declared.get(bay, []) if t >= at_s - 1e-9)
        views = held_out.get(bay, {})
        everyone = (max(views[b] for b in live) if all(b in views for b in live) else None)
        per_bay.append({
            "bay": bay, "at_s": at_s,
            "failsafe_time_s": stop_s,
            "thrust_zero_after_disable_s": _round(None if zero_at is None else zero_at - at_s, 3),
            "declared_first_s": _round(own[0] if own else None),
            "declared_by": len({b for b, t in declared.get(bay, []) if t >= at_s - 1e-9}),
            "all_out_s": _round(everyone),
            "swap_s": _round(None if everyone is None else everyone - at_s),
        })
    false_alarms = sorted({bay for bay, rows in declared.items()
                           if bay not in out or any(t < out[bay] for _, t in rows)})
    holders = slot_holders(shape, out)
    spares_used = [{"spare": bay, "place": slot} for slot, bay in holders.items() if slot != bay]
    tolerance = float(scenario.metrics.get("tolerance_m", 0.1))
    _, times, e_f, _, positions = formation_timeline(scenario, steps)
    hull_radius = float(scenario.metrics.get("hull_radius_m", DEFAULT_HULL_RADIUS_M))
    live_gap = None
    for t, frame in zip(times, positions):
        stopped = [k for k, b in enumerate(shape.ids) if b in out and out[b] <= t]
        sep = separations_m(frame, hull_radius)
        sep[np.ix_(stopped, stopped)] = np.inf
        least = float(sep.min())
        live_gap = least if live_gap is None else min(live_gap, least)
    last_s = max(out.values())
    after = [(t, e) for t, e in zip(times, e_f) if t >= last_s]
    e_t = convergence_time_s([t for t, _ in after], [e for _, e in after], tolerance,
                             step_s=scenario.control_period_s) if after else None
    swaps = [b["swap_s"] for b in per_bay]
    declares = [None if b["declared_first_s"] is None else b["declared_first_s"] - b["at_s"] for b in per_bay]
    return {
        "disabled": per_bay,
        "declared": sorted(declared),
        "false_alarms": false_alarms,
        "false_alarm_count": len(false_alarms),
        "spares_used": spares_used,
        "declare_s_max": _round(worst(declares)),
        "swap_s_max": worst(swaps),
        "refilled_s": _round(None if e_t is None else e_t - last_s),
        "live_min_separation_m": None if live_gap is None else round(live_gap, 3),
    }
