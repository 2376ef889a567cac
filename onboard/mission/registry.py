"""`mission.type` -> the mission plug-in that runs it. Adding a mission is one
module with a `Mission` subclass (onboard/mission/base.py) and one line here.
Modules are imported only when their mission is chosen, so a waypoint boat never
loads the formation or vision code."""
from __future__ import annotations

import importlib

from onboard.mission.base import Mission

MISSIONS: dict[str, str] = {
    "waypoints": "onboard.mission.waypoints:WaypointsMission",
    "formation": "onboard.mission.formation:FormationMission",
    "dock": "onboard.mission.dock:DockMission",
    "heading": "onboard.mission.heading:HeadingMission",
    "idle": "onboard.mission.idle:IdleMission",
}


def mission_types() -> tuple[str, ...]:
    return tuple(MISSIONS)


def mission_class(kind: str) -> type[Mission]:
    """The plug-in class of a mission type (KeyError for an unknown one)."""
    module_name, _, class_name = MISSIONS[kind].partition(":")
    return getattr(importlib.import_module(module_name), class_name)
