"""Boat configuration: one YAML file -> typed, frozen, validated objects.

Each room defines its own section's dataclasses, with defaults and bounds, next
to the code that uses them; this module only assembles them, in this order:

    boat_id, name                      here
    autopilot:                         onboard/link/config.py  AutopilotConfig
    output_mode, on_exit, mission_end  here
    control:                           onboard/control/config.py  ControlConfig
    mission:                           the mission's own module (onboard/mission/registry.py)
    perception:                        onboard/perception/config.py  PerceptionConfig
    log:                               onboard/boat_log.py  LogConfig
    vision:                            onboard/perception/vision.py  VisionConfig
    estimation:                        onboard/estimation/config.py  EstimationConfig
    preflight:                         onboard/preflight/config.py  PreflightConfig
    rf:                                onboard/comms/config.py  RfConfig
    cameras:                           onboard/perception/camera_config.py  CameraSetup (a list)

Everything the boat process needs is decided here, before anything starts: a
wrong or misspelt key stops the process with one line that names the file, the
key path (e.g. ``control.heading.kp``) and what was expected
(onboard/config_reader.py). The reference of every key is
docs/boat-process.md; a commented example is onboard/defaults/boat.yaml.

Units are SI in the file as well as inside (metres, seconds, m/s, radians for
gains per radian); the key names carry the unit where it is not obvious.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from onboard.boat_log import LogConfig
from onboard.comms.config import RfConfig
from onboard.comms.policy import zenoh_installed
from onboard.config_reader import ConfigError, Section, read_dataclass, read_yaml_file, show
from onboard.control.config import ControlConfig
from onboard.link.config import AutopilotConfig, default_autopilot_port, default_autopilot_url
from onboard.link.endpoint import endpoint_port
from onboard.mission.registry import mission_class, mission_types
from onboard.perception.config import PerceptionConfig, default_perception_url
from onboard.preflight.config import PreflightConfig

__all__ = ["BoatConfig", "ConfigError", "config_from_mapping", "load_config", "OUTPUT_MODES", "EXIT_ACTIONS",
           "MISSION_END_ACTIONS",
           "default_autopilot_url", "default_perception_url"]

OUTPUT_MODES = ("steer_throttle", "guided")
EXIT_ACTIONS = ("neutral", "hold_mode")
# What the process does once its mission has announced its end: `continue` leaves it
# to the mission (hold at the last waypoint, keep the stand-off, neutral...);
# `hold` asks the autopilot for HOLD and hands the channels back; `hold_disarm`
# then disarms it too. Either of the last two is for good: no claiming after it.
MISSION_END_ACTIONS = ("continue", "hold", "hold_disarm")


@dataclass(frozen=True)
class BoatConfig:
    source_file: str
    boat_id: int
    name: str
    autopilot: AutopilotConfig
    output_mode: str
    control: ControlConfig
    mission_type: str
    mission: Any                  # the mission's Config (its plug-in module, onboard/mission/)
    perception: PerceptionConfig
    log: LogConfig
    on_exit: str                  # neutral | hold_mode
    mission_end: str = "continue"  # continue | hold | hold_disarm
    # The camera pipeline (VisionConfig): for the missions that need it (dock), and for
    # a formation fed camera frames; None when neither.
    vision: Any = None
    estimation: Any = None        # EstimationConfig, for the missions that localise themselves
    preflight: PreflightConfig = PreflightConfig()    # what `scarab preflight` expects
    rf: RfConfig = RfConfig()     # the RF policy and the bus (off unless allowed)
    cameras: tuple = ()           # CameraSetup per mounted camera; empty: frames come over the perception stream


def _vision(root: Section, mission_cls, mission_cfg) -> Any:
    root.used.add("vision")
    data = root.data.get("vision")
    if data is None and not mission_cls.needs_vision:
        return None                 # no camera pipeline configured (a default one is made if frames come)
    if data is not None and not isinstance(data, dict):
        raise root.error("vision", f"expected a mapping, got {show(data)}")
    from onboard.perception.vision import VisionConfigError, vision_config_from_dict
    try:
        cfg = vision_config_from_dict(dict(data or {}))
    except VisionConfigError as exc:
        raise ConfigError(f"{root.file}: {exc}") from None
    return mission_cls.adjust_vision(cfg, mission_cfg, root)


def _estimation(root: Section, mission_cls) -> Any:
    if not mission_cls.needs_estimation and root.data.get("estimation") is None:
        root.used.add("estimation")
        return None
    from onboard.estimation import EstimationConfig
    return read_dataclass(root.section("estimation"), EstimationConfig)


def _cameras(root: Section, mission_cls, mission_type: str) -> tuple:
    if root.data.get("cameras") is None:
        root.used.add("cameras")
        return ()
    if "frame" not in mission_cls.perception_packets:
        raise root.error("cameras", f"mission.type {mission_type} does not use cameras (formation and dock do)")
    from onboard.perception.camera_config import read_cameras
    return read_cameras(root)


def config_from_mapping(data: Any, source: str = "<config>") -> BoatConfig:
    """Validate an already-parsed YAML document (used by tests and by the launcher)."""
    root = Section(source, "", data)
    boat_id = root.integer("boat_id", ge=1, le=255)
    name = root.text("name", f"boat{boat_id}")
    autopilot = read_dataclass(root.section("autopilot"), AutopilotConfig,
                               defaults={"url": default_autopilot_url(boat_id), "system_id": boat_id})
    output_mode = root.choice("output_mode", OUTPUT_MODES, "steer_throttle")
    control = read_dataclass(root.section("control"), ControlConfig)
    m = root.section("mission")
    mission_type = m.choice("type", mission_types(), "waypoints")
    mission_cls = mission_class(mission_type)
    mission = mission_cls.read_config(m, boat_id)
    # the perception stream sits beside the autopilot's port (a serial autopilot: the boat's default one)
    autopilot_port = endpoint_port(autopilot.endpoint) or default_autopilot_port(boat_id)
    perception = read_dataclass(root.section("perception"), PerceptionConfig,
                                defaults={"url": default_perception_url(autopilot_port)})
    log = read_dataclass(root.section("log"), LogConfig, defaults={"path": f"scarab-boat{boat_id}.jsonl"})
    on_exit = root.choice("on_exit", EXIT_ACTIONS, "neutral")
    mission_end = root.choice("mission_end", MISSION_END_ACTIONS, "continue")
    vision = _vision(root, mission_cls, mission)
    estimation = _estimation(root, mission_cls)
    preflight = read_dataclass(root.section("preflight"), PreflightConfig)
    rf = read_dataclass(root.section("rf"), RfConfig)
    if rf.allowed and not zenoh_installed():
        raise root.error("rf.allowed", "true needs eclipse-zenoh (the [rf] extra): pip install 'scarab[rf]'")
    cameras = _cameras(root, mission_cls, mission_type)
    if output_mode not in mission_cls.output_modes:
        # GUIDED velocity targets need the autopilot's position estimate (GPS); these
        # missions run without one, on our own heading loop and open-loop speed.
        raise root.error("output_mode", f"mission.type {mission_type} needs output_mode "
                         f"{' or '.join(mission_cls.output_modes)} (GUIDED needs the autopilot's position "
                         f"estimate, which a boat without GPS does not have), got {output_mode!r}")
    if autopilot.external_nav and not mission_cls.has_own_pose:
        raise root.error_at("autopilot.external_nav", f"mission.type {mission_type} has no position "
                            "estimate of its own to send the autopilot (the dock mission has one)")
    root.finish()
    return BoatConfig(source_file=source, boat_id=boat_id, name=name, autopilot=autopilot,
                      output_mode=output_mode, control=control, mission_type=mission_type, mission=mission,
                      perception=perception, log=log, on_exit=on_exit, mission_end=mission_end,
                      vision=vision, estimation=estimation, preflight=preflight, rf=rf, cameras=cameras)


def load_config(path: str | Path) -> BoatConfig:
    """Read and validate a boat config file. Raises ConfigError (one line) on any problem."""
    return config_from_mapping(read_yaml_file(path), str(Path(path)))
