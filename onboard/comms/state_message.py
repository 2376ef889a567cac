"""A boat's state message from its tick record: the same function serves the boat
(live, on the bus) and the monitor's replay (from the boat's log), so a replayed
run shows exactly what the boat would have said. Pure.

What comes from the tick record (docs/boat-process.md, "Log"): time, mode,
arming, control, link, the mission's type and phase, the compass heading, the
neighbours in the body frame and the own position estimate (the dock's EKF, or
the autopilot's for a waypoint boat), the steering and throttle it commanded
(steer_throttle; null in guided). What the record does not hold comes in
`extra`: the swarm-command state, the battery, the health counters.
"""
from __future__ import annotations

from typing import Any, Mapping

from onboard.comms.formation_view import local_formation_error
from onboard.formation.shapes import Shape

NO_BATTERY = {"voltage_v": None, "remaining_pct": None}


def _estimate(tick: Mapping[str, Any]) -> dict[str, Any] | None:
    if tick.get("est_north_m") is not None and tick.get("est_east_m") is not None:
        return {"north_m": tick["est_north_m"], "east_m": tick["est_east_m"],
                "heading_rad": tick.get("est_heading_rad"), "cov_m2": tick.get("est_cov_m2")}
    if tick.get("north_m") is not None and tick.get("east_m") is not None:
        # the autopilot's own estimate (LOCAL_POSITION_NED carries no covariance)
        return {"north_m": tick["north_m"], "east_m": tick["east_m"],
                "heading_rad": tick.get("heading_rad"), "cov_m2": None}
    return None


def neighbours_of(tick: Mapping[str, Any]) -> list[list[float]]:
    """[[id, x_fwd_m, y_stbd_m], ...] from a formation tick's neighbours and their
    body positions (none for the other missions)."""
    ids = tick.get("neighbours") or []
    body = tick.get("neighbour_body_m") or []
    return [[int(boat), float(xy[0]), float(xy[1])] for boat, xy in zip(ids, body)
            if xy is not None and xy[0] is not None and xy[1] is not None]


def state_body(tick: Mapping[str, Any], *, boat_id: int, name: str, shape: Shape | None,
               held: bool = False, returning: bool = False, battery: Mapping[str, Any] | None = None,
               health: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The fields of a `state` message (onboard/comms/schema.py)."""
    neighbours = neighbours_of(tick)
    error = local_formation_error(boat_id, neighbours, shape) if tick.get("phase") != "waiting" else None
    return {
        "boat": boat_id, "name": name, "t_s": tick.get("t_s"),
        "mode": str(tick.get("mode", "unknown")), "armed": tick.get("armed"),
        "in_control": bool(tick.get("in_control")), "link": str(tick.get("link", "unknown")),
        "mission": str(tick.get("mission_type") or "waypoints"), "phase": tick.get("phase"),
        "detail": tick.get("formation_mode"), "complete": tick.get("mission_complete"),
        "held": held, "returning": returning,
        "heading_rad": tick.get("heading_rad"), "estimate": _estimate(tick),
        "neighbours": neighbours, "shape": None if shape is None else shape.name,
        "formation_error_m": None if error is None else round(error, 4),
        "steering": tick.get("steering"), "throttle": tick.get("throttle"),
        "battery": dict(battery or NO_BATTERY),
        "health": dict(health or {"ticks": int(tick.get("tick", 0)), "skipped_ticks": 0,
                                  "perception": tick.get("perception"), "bus_dropped": 0, "errors": 0}),
    }
