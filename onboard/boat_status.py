"""What the boat process says about itself to people: the control policy at start
(will it select the mode, will it arm) and the one-line STATUS systemd shows."""
from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from onboard.boat_log import GuardedFile
    from onboard.config import BoatConfig
    from onboard.link.autopilot_client import AutopilotClient
    from onboard.mission.base import Mission


def control_policy(cfg: "BoatConfig", mission: "Mission", wanted_mode: str) -> str:
    """Said once at start; the start record has the same as fields."""
    ap = cfg.autopilot
    if not mission.takes_control:
        return "control: none; will not change the mode, arm or drive (mission idle)"
    mode = f"selects {wanted_mode} itself" if ap.manage_mode else f"waits for a person to select {wanted_mode}"
    arm = "ARMS the autopilot itself (autopilot.auto_arm: true)" if ap.auto_arm else "waits for a person to arm"
    return f"control: {mode}, {arm}; at the mission's end: {cfg.mission_end}"


def status_summary(client: "AutopilotClient", mission: "Mission", log: "GuardedFile") -> str:
    """The service's STATUS line: link, autopilot, mission, log."""
    armed = "armed" if client.armed else "disarmed" if client.armed is not None else "arming unknown"
    role = ("idle" if not client.takes_control else "stood down" if client.standing_down
            else "in control" if client.in_control else "not in control")
    done = ", complete" if mission.completed else ""
    logging = f"log stopped ({log.failed})" if log.failed else "logging"
    return f"link {client.link}, {client.mode_name} {armed}, {role}; mission {mission.kind}{done}; {logging}"
