"""A line run's scoring: the part of the line its cross-track error is scored on,
and that error per boat, from the simulator's log (truth). The gust figures
(hil_sim/metrics_gust.py) score the same part of the line."""
from __future__ import annotations

import math
from typing import Any

from hil_sim.path_geometry import locate_on_path, path_length_m
from hil_sim.scenario import Scenario

DEFAULT_SETTLE_ALONG_TRACK_M = 20.0


def cross_track_figures(samples: list[dict[str, Any]], waypoints_ned_m, settle_along_track_m: float,
                        end_margin_m: float) -> dict[str, Any]:
    """Cross-track error of one boat's track after it has settled on the path:
    from settle_along_track_m along the path until end_margin_m before its end
    (the approach to the last waypoint is a stop, not path keeping)."""
    length = path_length_m(waypoints_ned_m)
    errors = []
    for record in samples:
        position = locate_on_path(waypoints_ned_m, record["north_m"], record["east_m"])
        if settle_along_track_m <= position.along_track_m <= length - end_margin_m:
            errors.append(position.cross_track_m)
    if not errors:
        return {"cross_track_rms_m": None, "cross_track_max_m": None, "cross_track_samples": 0}
    return {
        "cross_track_rms_m": round(math.sqrt(sum(e * e for e in errors) / len(errors)), 4),
        "cross_track_max_m": round(max(abs(e) for e in errors), 4),
        "cross_track_samples": len(errors),
    }


def line_scoring(scenario: Scenario) -> tuple[float, float]:
    """(settle_along_track_m, end_margin_m): the part of a line its cross-track is scored on."""
    settle = float(scenario.metrics.get("settle_along_track_m", DEFAULT_SETTLE_ALONG_TRACK_M))
    margin = float(scenario.metrics.get("end_margin_m", scenario.end.radius_m + 2.0))
    return settle, margin
