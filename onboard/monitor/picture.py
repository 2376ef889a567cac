"""What the monitor's page shows at one instant, from the boats' state messages
(live) or the ones their logs give back (replay). Pure.

The map is in a local frame made from the boats' own words
(onboard/comms/formation_view.py): where a boat has its own position estimate it
is there; a formation boat, which has none, is placed by what its neighbours and
it see of each other, turned by their compass headings. The shape is fitted onto
that picture (rotation and translation) for the formation error. Map
coordinates are metres: x east, y north.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping

from onboard.comms.formation_view import BoatView, fit_to_shape, localise

STALE_S = 2.0                 # a boat unheard this long is shown as silent
LOW_BATTERY_PCT, EMPTY_BATTERY_PCT = 25, 10


def trouble(state: Mapping[str, Any], age_s: float) -> tuple[str, list[str]]:
    """(level ok | warn | bad, the reasons) of one boat's tile."""
    bad, warn = [], []
    if age_s > STALE_S:
        bad.append(f"silent {age_s:.0f} s")
    if state["link"] != "up":
        bad.append(f"autopilot link {state['link']}")
    elif not state["in_control"]:
        warn.append(f"not in control ({state['mode']}{', disarmed' if state['armed'] is False else ''})")
    if state["held"]:
        warn.append("held")
    if state["returning"]:
        warn.append("returning")
    remaining = state["battery"]["remaining_pct"]
    if remaining is not None and remaining < LOW_BATTERY_PCT:
        (bad if remaining < EMPTY_BATTERY_PCT else warn).append(f"battery {remaining}%")
    health = state["health"]
    if health.get("perception") == "down":
        warn.append("perception down")
    if health.get("errors"):
        warn.append(f"{health['errors']} errors")
    if state.get("phase") == "waiting" and state["in_control"]:
        warn.append("waiting")
    level = "bad" if bad else "warn" if warn else "ok"
    return level, bad + warn


def _view(state: Mapping[str, Any]) -> BoatView:
    estimate = state.get("estimate")
    return BoatView(heading_rad=state.get("heading_rad"),
                    neighbours=tuple((int(n[0]), float(n[1]), float(n[2])) for n in state["neighbours"]),
                    estimate_ne=None if estimate is None else (estimate["north_m"], estimate["east_m"]))


def picture(states: Mapping[int, tuple[Mapping[str, Any], float]], shape_of: Callable[[str], Any]) -> dict[str, Any]:
    """states: boat -> (state body, age in seconds). shape_of(name) -> Shape or None.

    Returns the page's `boats`, `links` and `fit` (the fitted shape and e_f)."""
    fresh = {b: s for b, (s, age) in states.items() if age <= STALE_S}
    positions = localise({b: _view(s) for b, s in fresh.items()})
    names = sorted({s["shape"] for s in fresh.values() if s.get("shape")})
    shape = shape_of(names[0]) if len(names) == 1 else None
    fit = fit_to_shape(positions, shape)
    boats = []
    for boat in sorted(states):
        state, age = states[boat]
        level, reasons = trouble(state, age)
        where = positions.get(boat)
        estimate = state.get("estimate") or {}
        heading = estimate.get("heading_rad") if estimate.get("heading_rad") is not None else state.get("heading_rad")
        boats.append({
            "id": boat, "name": state["name"], "t_s": state["t_s"], "age_s": round(age, 2),
            "mode": state["mode"], "armed": state["armed"], "in_control": state["in_control"],
            "link": state["link"], "mission": state["mission"], "phase": state["phase"],
            "detail": state["detail"], "held": state["held"], "returning": state["returning"],
            "throttle": state.get("throttle"), "steering": state.get("steering"),
            "battery": state["battery"], "health": state["health"], "shape": state.get("shape"),
            "error_m": state.get("formation_error_m"), "neighbours": [int(n[0]) for n in state["neighbours"]],
            "x_m": None if where is None else round(where.real, 3),
            "y_m": None if where is None else round(where.imag, 3),
            "heading_rad": heading, "level": level, "trouble": reasons,
        })
    links = sorted({tuple(sorted((b, int(n[0])))) for b, s in fresh.items() for n in s["neighbours"]
                    if int(n[0]) in positions and b in positions})
    return {
        "boats": boats,
        "links": [list(link) for link in links],
        "fit": None if fit is None else {
            "shape": shape.name, "error_m": round(fit.error_m, 4), "rotation_rad": round(fit.rotation_rad, 4),
            "points": [[b, round(c.real, 3), round(c.imag, 3)] for b, c in sorted(fit.fitted.items())]},
    }
