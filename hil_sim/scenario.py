"""Scenario files: what world to simulate, which boats, how long, what to measure.

A scenario is YAML (see hil_sim/scenarios/*.yaml and docs/scenarios.md). It is
loaded into frozen dataclasses; a wrong field raises ScenarioError naming the
file, the key and what was expected, before anything starts.
"""
from __future__ import annotations

import math
import random
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from hil_sim.obstacles import Obstacle, ObstacleError, nearest_obstacle_distance_m, obstacles_from_list
from hil_sim.faults import Fault, FaultError, faults_from_list
from hil_sim.physics.environment import EnvironmentConfigError, environment_config_from_mapping
from hil_sim.physics.hull import BoatModelError, load_boat_model
from hil_sim.sensing.relative_sensor import SensingConfigError, relative_sensor_config_from_mapping
from onboard.config_reader import read_yaml_document

SCENARIO_DIR = Path(__file__).parent / "scenarios"


# Physics steps of 1 ms at the finest: a faster rate only multiplies the work per
# control step (10^8 substeps at 1 GHz) without a hull that needs it.
MAX_PHYSICS_RATE_HZ = 1000.0


class ScenarioError(ValueError):
    """A scenario file that cannot be used; the message names file, key and expectation."""


@dataclass(frozen=True)
class BoatStart:
    north_m: float
    east_m: float
    heading_rad: float


@dataclass(frozen=True)
class BoatSpec:
    boat_id: int
    model: str
    start: BoatStart
    gps_enabled: bool
    params_file: str | None
    # merged over the scenario's shared boat_config; the onboard config schema
    boat_config: dict[str, Any]
    # a compass mounted this far off the bow: the boat's heading reference is
    # rotated, which a controller that needs no common heading must not notice
    compass_offset_rad: float = 0.0


@dataclass(frozen=True)
class EndCondition:
    # "duration" (run to duration_s), "mission_complete" (every boat within
    # radius_m of its last waypoint), "converged" (formation error below the
    # metrics tolerance for hold_s) or "station_held" (every boat held its dock
    # stand-off point for hold_s after reaching radius_m of it), or duration_s,
    # whichever first
    when: str
    radius_m: float
    hold_s: float = 10.0


@dataclass(frozen=True)
class Fleet:
    """Boats made from a formation shape: one per agent, random starts."""
    shape: str
    start_box_m: tuple[float, float]
    min_start_separation_m: float


@dataclass(frozen=True)
class Scenario:
    name: str
    description: str
    source_path: str
    seed: int
    duration_s: float
    physics_rate_hz: float
    control_period_s: float
    home_lat_deg: float
    home_lon_deg: float
    home_alt_m: float
    environment: dict[str, Any]
    boats: tuple[BoatSpec, ...]
    end: EndCondition
    metrics: dict[str, Any] = field(default_factory=dict)
    # `fidelity: none | sensor` plus the sensor model's keys (hil_sim/sensing)
    sensing: dict[str, Any] = field(default_factory=dict)
    fleet: Fleet | None = None
    # the docking cube's pose (`north_m`, `east_m`, `heading_deg`, `height_m`); {} = none
    cube: dict[str, Any] = field(default_factory=dict)
    # sandbars and point hazards (hil_sim/obstacles.py), world NED
    obstacles: tuple[Obstacle, ...] = ()
    # what breaks, when (hil_sim/faults.py)
    faults: tuple[Fault, ...] = ()
    # `rf_bus: true`: scarab swarm puts the boats on the loopback Zenoh bus, as --rf
    rf_bus: bool = False

    @property
    def physics_dt_s(self) -> float:
        return 1.0 / self.physics_rate_hz

    @property
    def substeps_per_control_step(self) -> int:
        return max(1, round(self.control_period_s * self.physics_rate_hz))


def resolve_scenario_path(name_or_path: str | Path) -> Path:
    """A bare name like `line` means the packaged scenario; anything else is a path."""
    candidate = Path(name_or_path)
    packaged = SCENARIO_DIR / f"{name_or_path}.yaml"
    bare_name = "/" not in str(name_or_path) and candidate.suffix not in (".yaml", ".yml")
    if bare_name and packaged.is_file():
        return packaged           # a folder of that name in the working directory is no scenario
    if candidate.suffix in (".yaml", ".yml") or candidate.exists():
        if candidate.is_dir():
            raise ScenarioError(f"{name_or_path}: is a folder, expected a scenario YAML file")
        if not candidate.exists():
            raise ScenarioError(f"{name_or_path}: no such scenario file")
        return candidate
    known = ", ".join(sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml")))
    raise ScenarioError(f"unknown scenario {name_or_path!r}; known scenarios: {known} (or give a path)")


class _Reader:
    """Typed access to one YAML mapping, with errors that name file and key path."""

    def __init__(self, data: Any, path: str, where: str = ""):
        self.path = path
        self.where = where
        if not isinstance(data, dict):
            raise self.error("", f"expected a mapping, got {type(data).__name__}")
        self.data = data
        self.used: set[str] = set()

    def error(self, key: str, what: str) -> ScenarioError:
        full = f"{self.where}.{key}" if self.where and key else (self.where or key)
        return ScenarioError(f"{self.path}: {full or '(top level)'}: {what}")

    def _get(self, key: str, default: Any, required: bool) -> Any:
        self.used.add(key)
        if key not in self.data:
            if required:
                raise self.error(key, "missing (required)")
            return default
        return self.data[key]

    def number(self, key: str, default: float | None = None, *, minimum: float | None = None,
               maximum: float | None = None, positive: bool = False) -> float:
        value = self._get(key, default, default is None)
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise self.error(key, f"expected a number, got {value!r}")
        if positive and value <= 0:
            raise self.error(key, f"expected a number > 0, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected a number >= {minimum}, got {value!r}")
        if maximum is not None and value > maximum:
            raise self.error(key, f"expected a number <= {maximum}, got {value!r}")
        return float(value)

    def integer(self, key: str, default: int | None = None, *, minimum: int | None = None) -> int:
        value = self._get(key, default, default is None)
        if isinstance(value, bool) or not isinstance(value, int):
            raise self.error(key, f"expected an integer, got {value!r}")
        if minimum is not None and value < minimum:
            raise self.error(key, f"expected an integer >= {minimum}, got {value!r}")
        return value

    def text(self, key: str, default: str | None = None, *, choices: tuple[str, ...] | None = None) -> str:
        value = self._get(key, default, default is None)
        if not isinstance(value, str):
            raise self.error(key, f"expected text, got {value!r}")
        if choices and value not in choices:
            raise self.error(key, f"expected one of {', '.join(choices)}, got {value!r}")
        return value

    def flag(self, key: str, default: bool) -> bool:
        value = self._get(key, default, False)
        if not isinstance(value, bool):
            raise self.error(key, f"expected true or false, got {value!r}")
        return value

    def mapping(self, key: str, required: bool = False) -> dict[str, Any]:
        value = self._get(key, {}, required)
        if value is None:
            return {}
        if not isinstance(value, dict):
            raise self.error(key, f"expected a mapping, got {type(value).__name__}")
        return value

    def child(self, key: str, required: bool = True) -> "_Reader":
        value = self.mapping(key, required)
        where = f"{self.where}.{key}" if self.where else key
        return _Reader(value, self.path, where)

    def finish(self) -> None:
        unknown = sorted(set(self.data) - self.used)
        if unknown:
            raise self.error(unknown[0], "unknown key (typo?); known keys: " + ", ".join(sorted(self.used)))


def load_scenario(name_or_path: str, seed: int | None = None) -> Scenario:
    path = resolve_scenario_path(name_or_path)
    data = read_yaml_document(path, "scenario YAML file", ScenarioError)
    top = _Reader(data, str(path))
    name = top.text("name", path.stem)
    description = top.text("description", "")
    scenario_seed = top.integer("seed", 0, minimum=0)
    duration_s = top.number("duration_s", positive=True)
    physics_rate_hz = top.number("physics_rate_hz", 50.0, minimum=50.0, maximum=MAX_PHYSICS_RATE_HZ)
    control_period_s = top.number("control_period_s", 0.1, positive=True)
    home = top.child("home", required=False)
    home_lat = home.number("lat_deg", 32.7060)   # Lake Arlington, TX (UTARI's home waters)
    home_lon = home.number("lon_deg", -97.1895)
    home_alt = home.number("alt_m", 168.0)
    home.finish()
    environment = top.mapping("environment")
    try:
        environment_config_from_mapping(environment)
    except EnvironmentConfigError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    shared_boat_config = top.mapping("boat_config")
    end = top.child("end", required=False)
    end_condition = EndCondition(
        when=end.text("when", "duration", choices=("duration", "mission_complete", "converged",
                                                   "station_held")),
        radius_m=end.number("radius_m", 3.0, positive=True),
        hold_s=end.number("hold_s", 10.0, minimum=0.0))
    end.finish()
    metrics = _metrics(top.child("metrics", required=False))
    sensing = top.mapping("sensing")
    cube = top.mapping("cube")
    fidelity = sensing.get("fidelity", "none")
    if fidelity not in ("none", "sensor", "camera"):
        raise top.error("sensing.fidelity", f"expected one of none, sensor, camera, got {fidelity!r}")
    try:
        if fidelity == "camera":
            from hil_sim.camera.rig_config import camera_rig_spec
            camera_rig_spec(sensing)
        else:
            relative_sensor_config_from_mapping(sensing)
        from hil_sim.camera.rig_config import cube_placement
        cube_placement(cube)
    except (SensingConfigError, ValueError) as exc:
        raise ScenarioError(f"{path}: {exc}") from None

    world_offset = top._get("world_offset_ned_m", [0.0, 0.0], False)
    if (not isinstance(world_offset, list) or len(world_offset) != 2
            or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in world_offset)):
        raise top.error("world_offset_ned_m", f"expected [north_m, east_m], got {world_offset!r}")
    try:
        obstacles = obstacles_from_list(top._get("obstacles", None, False))
    except ObstacleError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    fleet = None
    run_seed = scenario_seed if seed is None else seed
    if "fleet" in top.data:
        fleet, boats = _fleet_boats(top.child("fleet"), shared_boat_config, run_seed, obstacles)
        if "boats" in top.data:
            raise top.error("boats", "give either fleet or boats, not both")
    else:
        boats = _listed_boats(top, path, shared_boat_config)
    if world_offset != [0.0, 0.0]:
        # the whole world moves; nothing on a boat may notice
        boats = [replace(b, start=BoatStart(b.start.north_m + world_offset[0], b.start.east_m + world_offset[1],
                                            b.start.heading_rad)) for b in boats]
        obstacles = tuple(o.moved(world_offset[0], world_offset[1]) for o in obstacles)
    ids = [b.boat_id for b in boats]
    if len(set(ids)) != len(ids):
        raise top.error("boats", f"boat ids must be unique, got {ids}")
    try:
        faults = faults_from_list(top._get("faults", None, False), ids, control_period_s=control_period_s)
    except FaultError as exc:
        raise ScenarioError(f"{path}: {exc}") from None
    rf_bus = top.flag("rf_bus", False)
    top.finish()
    return Scenario(
        name=name, description=description, source_path=str(path),
        seed=run_seed, duration_s=duration_s,
        physics_rate_hz=physics_rate_hz, control_period_s=control_period_s,
        home_lat_deg=home_lat, home_lon_deg=home_lon, home_alt_m=home_alt,
        environment=environment, boats=tuple(boats), end=end_condition, metrics=metrics,
        sensing=sensing, fleet=fleet, cube=cube, obstacles=obstacles, faults=faults, rf_bus=rf_bus)


def _listed_boats(top: "_Reader", path: Path, shared_boat_config: dict[str, Any]) -> list[BoatSpec]:
    raw_boats = top._get("boats", None, True)
    if not isinstance(raw_boats, list) or not raw_boats:
        raise top.error("boats", "expected a non-empty list of boats")
    boats = []
    for index, raw in enumerate(raw_boats):
        reader = _Reader(raw, str(path), f"boats[{index}]")
        boat_id = reader.integer("id", index + 1, minimum=1)
        start = reader.child("start", required=False)
        boat_start = BoatStart(start.number("north_m", 0.0), start.number("east_m", 0.0),
                               math.radians(start.number("heading_deg", 0.0)))
        start.finish()
        own_config = reader.mapping("boat_config")
        boats.append(BoatSpec(
            boat_id=boat_id,
            model=_boat_model(reader),
            start=boat_start,
            gps_enabled=reader.flag("gps", True),
            params_file=_params_file(reader.text("params_file", ""), path),
            boat_config=deep_merge(shared_boat_config, own_config),
            compass_offset_rad=math.radians(reader.number("compass_offset_deg", 0.0)),
        ))
        reader.finish()
    return boats


# What each kind of metrics.json reads from the scenario's `metrics:` (hil_sim/metrics.py).
METRICS_KEYS: dict[str, tuple[str, ...]] = {
    "line": ("settle_along_track_m", "end_margin_m", "back_within_m"),
    "formation": ("tolerance_m", "hull_radius_m"),
    "dock": (),
}


def _metrics(reader: "_Reader") -> dict[str, Any]:
    """`metrics:` checked now, so a wrong key or value stops the run before it starts
    rather than the figures after it."""
    kind = reader.text("kind", "line", choices=tuple(METRICS_KEYS))
    out: dict[str, Any] = {"kind": kind} if "kind" in reader.data else {}
    for key in METRICS_KEYS[kind]:
        if key in reader.data:
            out[key] = reader.number(key, minimum=0.0)
    reader.used.update(METRICS_KEYS[kind])
    reader.finish()
    return out


def _boat_model(reader: "_Reader") -> str:
    """The `model` key: a built-in boat's name or a boat YAML path, checked here so a
    wrong one stops the run before any process starts."""
    model = reader.text("model", "bay")
    try:
        load_boat_model(model)
    except BoatModelError as exc:
        raise reader.error("model", str(exc)) from None
    return model


def _params_file(text: str, scenario_path: Path) -> str | None:
    """A boat's parameter file: a relative path is the scenario file's neighbour (as
    a crew copies a scenario and its .parm together), not the working directory's."""
    if not text:
        return None
    given = Path(text).expanduser()
    return str(given if given.is_absolute() else Path(scenario_path).parent / given)


# A random start must be one the boats can assemble from with no radio and no GPS:
# every boat linked to the rest through boats within this distance of each other:
# the sensor fidelity's range_max_m (hil_sim/sensing/relative_sensor.py), beyond
# which the camera path never found a tag. A boat that starts out of sight of
# every other one has nothing to go on.
START_CONNECTED_WITHIN_M = 30.0


def within_reach_of_each_other(positions: list[tuple[float, float]], link_m: float) -> bool:
    """Whether the graph joining boats no farther than link_m apart is connected."""
    if not positions:
        return True
    reached, frontier = {0}, [0]
    while frontier:
        here = positions[frontier.pop()]
        for k, there in enumerate(positions):
            if k not in reached and math.dist(here, there) <= link_m:
                reached.add(k)
                frontier.append(k)
    return len(reached) == len(positions)


def _fleet_boats(reader: "_Reader", shared_boat_config: dict[str, Any], seed: int,
                 obstacles: tuple[Obstacle, ...] = ()) -> tuple[Fleet, list[BoatSpec]]:
    """One boat per agent of the shape, at seeded random positions and headings
    in a box centred on the origin, no two closer than min_start_separation_m,
    and none nearer than that to an obstacle (a bay does not start aground)."""
    from onboard.formation.shapes import ShapeError, load_shape

    shape_name = reader.text("shape")
    try:
        shape = load_shape(shape_name)
    except ShapeError as exc:
        raise reader.error("shape", str(exc)) from None
    box = reader._get("start_box_m", [40.0, 40.0], False)
    if (not isinstance(box, list) or len(box) != 2
            or not all(isinstance(v, (int, float)) and v > 0 for v in box)):
        raise reader.error("start_box_m", f"expected [north_extent_m, east_extent_m], got {box!r}")
    separation = reader.number("min_start_separation_m", 5.0, positive=True)
    model = _boat_model(reader)
    gps = reader.flag("gps", True)
    compass = reader.text("compass_offsets", "none", choices=("none", "random"))
    link_m = reader.number("start_connected_within_m", START_CONNECTED_WITHIN_M, positive=True)
    reader.finish()
    rng = random.Random(f"fleet-start-{seed}")   # str seeds are hashed deterministically
    for _fleet_attempt in range(1_000):
        positions: list[tuple[float, float]] = []
        for _ in range(shape.n):
            for _attempt in range(10_000):
                candidate = (rng.uniform(-box[0] / 2, box[0] / 2), rng.uniform(-box[1] / 2, box[1] / 2))
                if (all(math.dist(candidate, other) >= separation for other in positions)
                        and (not obstacles or nearest_obstacle_distance_m(obstacles, *candidate) >= separation)):
                    positions.append(candidate)
                    break
            else:
                raise reader.error("min_start_separation_m", f"cannot place {shape.n} boats {separation} m "
                                   f"apart in a {box[0]} x {box[1]} m box")
        # a connected draw is kept as drawn: seeds whose first draw was connected
        # place their boats as they did before this check
        if within_reach_of_each_other(positions, link_m):
            break
    else:
        raise reader.error("start_connected_within_m", f"no start found in a {box[0]} x {box[1]} m box where "
                           f"every boat is within {link_m} m of the rest (a chain of boats that see each other)")
    boats = []
    for boat_id, (north, east) in zip(shape.ids, positions):
        heading = rng.uniform(-math.pi, math.pi)
        offset = rng.uniform(-math.pi, math.pi) if compass == "random" else 0.0
        boats.append(BoatSpec(boat_id=int(boat_id), model=model, start=BoatStart(north, east, heading),
                              gps_enabled=gps, params_file=None, boat_config=dict(shared_boat_config),
                              compass_offset_rad=offset))
    return Fleet(shape_name, (float(box[0]), float(box[1])), separation), boats


# `--fidelity camera` without a rig in the scenario: all round, as the sensor
# fidelity's default rig sees
ALL_ROUND_CAMERAS = [{"name": name, "yaw_deg": yaw, "hfov_deg": 90.0, "rate_hz": 5.0}
                     for name, yaw in (("front", 0.0), ("starboard", 90.0), ("aft", 180.0), ("port", -90.0))]


def with_fidelity(scenario: Scenario, fidelity: str | None) -> Scenario:
    """The scenario with its relative sensing switched to `sensor` or `camera`
    (keeping the scenario's own settings when it already uses that fidelity)."""
    if fidelity is None or scenario.sensing.get("fidelity") == fidelity:
        return scenario
    if fidelity == "camera":
        sensing = {"fidelity": "camera", "frame_latency_s": 0.1, "cameras": ALL_ROUND_CAMERAS}
    elif fidelity == "sensor":
        sensing = {"fidelity": "sensor"}
    else:
        raise ScenarioError(f"unknown fidelity {fidelity!r}; expected sensor or camera")
    return replace(scenario, sensing=sensing)


def standoff_point_ned(cube: dict[str, Any], standoff_cube_m) -> tuple[float, float]:
    """A point given in the cube's frame (x out of tag 0's face, y to its right,
    both horizontal) in world NED."""
    yaw = math.radians(float(cube.get("heading_deg", 0.0)))
    x, y = float(standoff_cube_m[0]), float(standoff_cube_m[1])
    return (float(cube.get("north_m", 0.0)) + x * math.cos(yaw) - y * math.sin(yaw),
            float(cube.get("east_m", 0.0)) + x * math.sin(yaw) + y * math.cos(yaw))


def deep_merge(base: dict[str, Any], override: dict[str, Any]) -> dict[str, Any]:
    """Nested-dict merge: values of `override` win; neither input is modified."""
    merged = dict(base)
    for key, value in override.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = deep_merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def autopilot_port(port_base: int, boat_id: int) -> int:
    """Boat i's autopilot listens on port_base + 10*(i-1) (ArduPilot SITL's -I spacing)."""
    return port_base + 10 * (boat_id - 1)
