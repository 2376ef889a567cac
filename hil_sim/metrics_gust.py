"""A gust's figures, from the simulator's log (truth): for a line run how far the
gust set the boat off its line and how long it took to take the line up again; for
a formation how close the hulls came while it blew and how the shape recovered."""
from __future__ import annotations

from typing import Any

from hil_sim.faults import Fault
from hil_sim.path_geometry import locate_on_path, path_length_m

DEFAULT_BACK_WITHIN_M = 1.0


def gust_line_figures(fault: Fault, samples: list[dict[str, Any]], waypoints_ned_m,
                      settle_along_track_m: float, end_margin_m: float, back_within_m: float) -> dict[str, Any]:
    """Over the scored part of the line (as cross_track_figures scores it), from the
    gust's start: the largest cross-track distance and when; from the gust's end: when
    the boat was first back within back_within_m, and when it was within it for good
    (None: it was not, before the scored part ended)."""
    length = path_length_m(waypoints_ned_m)
    track: list[tuple[float, float]] = []
    for record in samples:
        if record["t"] < fault.start_s:
            continue
        position = locate_on_path(waypoints_ned_m, record["north_m"], record["east_m"])
        if settle_along_track_m <= position.along_track_m <= length - end_margin_m:
            track.append((record["t"], abs(position.cross_track_m)))
    figures: dict[str, Any] = {**fault.describe(), "back_within_m": back_within_m}
    if not track:
        return {**figures, "push_off_max_m": None, "push_off_at_s": None, "back_within_s": None,
                "time_to_recover_s": None}
    t_max, off_max = max(track, key=lambda sample: sample[1])
    after = [(t, off) for t, off in track if t >= fault.end_s]
    back = next((t for t, off in after if off <= back_within_m), None)
    last_out = max((t for t, off in after if off > back_within_m), default=None)
    if not after:
        settled = None
    elif last_out is None:
        settled = after[0][0]
    else:
        settled = next((t for t, _ in after if t > last_out), None)
    return {
        **figures,
        "push_off_max_m": round(off_max, 3),
        "push_off_at_s": round(t_max - fault.start_s, 2),
        "back_within_s": None if back is None else round(back - fault.end_s, 2),
        "time_to_recover_s": None if settled is None else round(settled - fault.end_s, 2),
    }


def gust_formation_figures(scenario, steps: list[dict[str, Any]]) -> dict[str, Any]:
    """For a formation run under gusts: from the first gust's start to the last one's
    end, the smallest hull gap and the contacts, and e_f as the gusts end; then how
    long after that e_f took to come back under the tolerance (None: it did not)."""
    from hil_sim.metrics import DEFAULT_HULL_RADIUS_M, DEFAULT_TOLERANCE_M, formation_timeline
    from onboard.formation.metrics import SeparationTracker

    gusts = [f for f in scenario.faults if f.kind == "gust"]
    start_s = min(f.start_s for f in gusts)
    end_s = max(f.end_s for f in gusts)
    hull_radius = float(scenario.metrics.get("hull_radius_m", DEFAULT_HULL_RADIUS_M))
    tolerance = float(scenario.metrics.get("tolerance_m", DEFAULT_TOLERANCE_M))
    _, times, e_f, _, positions = formation_timeline(scenario, steps)
    tracker = SeparationTracker(hull_radius)
    for t, frame in zip(times, positions):
        if start_s <= t <= end_s:
            tracker.update(frame)
    at_end = next((e for t, e in zip(times, e_f) if t >= end_s), None)
    back = next((t for t, e in zip(times, e_f) if t >= end_s and e < tolerance), None)
    return {
        "gust_start_s": start_s, "gust_end_s": end_s,
        "gust_min_separation_m": None if tracker.min_separation_m == float("inf")
        else round(tracker.min_separation_m, 3),
        "gust_collisions": tracker.collisions,
        "e_f_at_gust_end_m": None if at_end is None else round(at_end, 4),
        "e_f_back_after_gust_s": None if back is None else round(back - end_s, 2),
    }
