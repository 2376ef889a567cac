"""Boat models in Fossen's terms, and their YAML loader.

A `HullModel` holds the 3-DOF (surge, sway, yaw) maneuvering coefficients of
Fossen (2021), Handbook of Marine Craft Hydrodynamics and Motion Control,
2nd ed., ch. 6-7, in SNAME notation, dimensional, about the body origin CO:

    M = M_RB + M_A
    M_RB = [[m, 0, 0], [0, m, m x_g], [0, m x_g, I_z]]
    M_A  = -[[X_udot, 0, 0], [0, Y_vdot, Y_rdot], [0, N_vdot, N_rdot]]

Damping derivatives are signed as forces (X_u < 0 damps surge); quadratic terms
multiply |a| b, e.g. Y_rv multiplies |r| v and Y_vr multiplies |v| r.
A boat file names each derivative; anything optional defaults to zero.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from hil_sim.physics.thrusters import ThrusterSpec
from onboard.config_reader import read_yaml_document

BOATS_DIR = Path(__file__).resolve().parent.parent / "boats"

class BoatModelError(ValueError):
    """A boat model file is missing, malformed, or physically impossible."""

@dataclass(frozen=True, slots=True)
class HullModel:
    # rigid body (about the body origin CO; CG at x_g forward of CO)
    mass_kg: float
    Iz_kgm2: float              # yaw moment of inertia about CO (z axis through CO)
    x_g_m: float
    length_m: float
    beam_m: float
    draft_m: float
    # added mass (SNAME derivatives, kg and kg*m, usually negative)
    X_udot: float
    Y_vdot: float
    Y_rdot: float = 0.0
    N_vdot: float = 0.0
    N_rdot: float = 0.0
    # linear damping
    X_u: float = 0.0
    Y_v: float = 0.0
    Y_r: float = 0.0
    N_v: float = 0.0
    N_r: float = 0.0
    # quadratic (modulus) damping: X_uu*|u|u, Y_vv*|v|v, Y_rv*|r|v, Y_vr*|v|r, Y_rr*|r|r, ...
    X_uu: float = 0.0
    Y_vv: float = 0.0
    Y_rv: float = 0.0
    Y_vr: float = 0.0
    Y_rr: float = 0.0
    N_vv: float = 0.0
    N_rv: float = 0.0
    N_vr: float = 0.0
    N_rr: float = 0.0
    # speed-proportional lift of hull, skeg and pods ("linear" maneuvering
    # derivatives that scale with speed): Y_uv*|u|v, Y_ur*|u|r, N_uv*|u|v, N_ur*|u|r
    Y_uv: float = 0.0
    Y_ur: float = 0.0
    N_uv: float = 0.0
    N_ur: float = 0.0
    # include the added-mass Coriolis matrix C_A (and with it the destabilising
    # Munk moment); False is PythonVehicleSimulator otter.py's optional cancellation
    munk_moment: bool = True
    # cross-flow drag by strip theory over the length (Fossen 2021 ch. 6,
    # "cross-flow drag principle"); 0 switches it off
    crossflow_cd: float = 0.0
    water_density_kgpm3: float = 1025.0
    # wind (Fossen 2021 section 10.1): C_X = -cx cos(g), C_Y = cy sin(g), C_N = cn sin(2g)
    frontal_area_m2: float = 0.0
    lateral_area_m2: float = 0.0
    wind_cx: float = 0.0
    wind_cy: float = 0.0
    wind_cn: float = 0.0

@dataclass(frozen=True, slots=True)
class BoatModel:
    name: str
    hull: HullModel
    thrusters: tuple[ThrusterSpec, ...]
    source: str = ""            # file it was loaded from
    description: str = ""

# --- YAML schema ---------------------------------------------------------------

_REQ = object()  # marker for required keys

_HULL_SCHEMA: dict[str, tuple[str, Any]] = {
    # yaml path under hull: (HullModel field, default or _REQ)
    "mass_kg": ("mass_kg", _REQ),
    "Iz_kgm2": ("Iz_kgm2", _REQ),
    "x_g_m": ("x_g_m", 0.0),
    "length_m": ("length_m", _REQ),
    "beam_m": ("beam_m", _REQ),
    "draft_m": ("draft_m", _REQ),
    "water_density_kgpm3": ("water_density_kgpm3", 1025.0),
}
_HULL_BOOLS = {"munk_moment": True}
_HULL_GROUPS: dict[str, dict[str, Any]] = {
    "added_mass": {"X_udot": _REQ, "Y_vdot": _REQ, "Y_rdot": 0.0, "N_vdot": 0.0, "N_rdot": _REQ},
    "linear_damping": {"X_u": _REQ, "Y_v": _REQ, "Y_r": 0.0, "N_v": 0.0, "N_r": _REQ},
    "quadratic_damping": {k: 0.0 for k in
                          ("X_uu", "Y_vv", "Y_rv", "Y_vr", "Y_rr", "N_vv", "N_rv", "N_vr", "N_rr",
                           "Y_uv", "Y_ur", "N_uv", "N_ur")},
    "crossflow": {"cd_2d": 0.0},
    "wind": {"frontal_area_m2": 0.0, "lateral_area_m2": 0.0, "cx": 0.0, "cy": 0.0, "cn": 0.0},
}
_GROUP_FIELD = {("crossflow", "cd_2d"): "crossflow_cd", ("wind", "cx"): "wind_cx",
                ("wind", "cy"): "wind_cy", ("wind", "cn"): "wind_cn"}
# derivatives that must not feed energy into the boat
_NONPOSITIVE = ("X_udot", "Y_vdot", "N_rdot", "X_u", "Y_v", "N_r", "X_uu", "Y_vv", "N_rr",
                "Y_uv", "N_ur")
_NONNEGATIVE = ("crossflow_cd", "frontal_area_m2", "lateral_area_m2", "wind_cx", "wind_cy")

_THRUSTER_KEYS = {"name": _REQ, "servo_channel": _REQ, "x_m": _REQ, "y_m": _REQ,
                  "k_fwd": _REQ, "k_rev": _REQ, "n_max_rev_s": _REQ, "time_constant_s": _REQ,
                  "n_max_reverse_rev_s": None, "mount_angle_deg": 0.0, "pod": None}
_POD_KEYS = {"max_angle_deg": _REQ, "max_rate_deg_s": _REQ}

def resolve_boat_path(path_or_name: str | Path) -> Path:
    """A bare name ("bay") means hil_sim/boats/bay.yaml; anything else is a path."""
    text = str(path_or_name)
    if "/" not in text and "\\" not in text and not text.endswith((".yaml", ".yml")):
        return BOATS_DIR / f"{text}.yaml"
    return Path(text)

def load_boat_model(path_or_name: str | Path) -> BoatModel:
    """Load and validate a boat model YAML. Errors name the file and the key."""
    path = resolve_boat_path(path_or_name)
    if not path.is_file():
        known = sorted(p.stem for p in BOATS_DIR.glob("*.yaml"))
        raise BoatModelError(f"{path}: boat model file not found (built-in boats: {', '.join(known)})")
    data = read_yaml_document(path, "boat model YAML file", BoatModelError)
    return boat_model_from_mapping(data, source=str(path))

def boat_model_from_mapping(data: Any, source: str = "<mapping>") -> BoatModel:
    if not isinstance(data, Mapping):
        raise BoatModelError(f"{source}: expected a mapping with keys name, hull, thrusters")
    _check_keys(data, {"name", "description", "hull", "thrusters"}, source, "")
    name = data.get("name")
    if not isinstance(name, str) or not name:
        raise BoatModelError(f"{source}: key 'name': expected a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise BoatModelError(f"{source}: key 'description': expected a string")
    hull = _parse_hull(data.get("hull"), source)
    thrusters = _parse_thrusters(data.get("thrusters"), source)
    return BoatModel(name=name, hull=hull, thrusters=thrusters, source=source,
                     description=description.strip())

def _check_keys(mapping: Mapping, allowed: set[str], source: str, where: str) -> None:
    for key in mapping:
        if key not in allowed:
            raise BoatModelError(
                f"{source}: unknown key '{where}{key}' (expected one of: {', '.join(sorted(allowed))})")

def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise BoatModelError(f"{source}: key '{key}': expected a number, got {value!r}")
    out = float(value)
    if not math.isfinite(out):
        raise BoatModelError(f"{source}: key '{key}': expected a finite number, got {value!r}")
    return out

def _number_or_default(raw: Mapping, key: str, default: Any, source: str, yaml_key: str) -> float:
    """raw[key] as a number, else the default; missing a required (_REQ) key is an error."""
    if key in raw:
        return _number(raw[key], source, yaml_key)
    if default is _REQ:
        raise BoatModelError(f"{source}: missing key '{yaml_key}' (a number)")
    return default

def _parse_hull(raw: Any, source: str) -> HullModel:
    if not isinstance(raw, Mapping):
        raise BoatModelError(f"{source}: key 'hull': expected a mapping, got {raw!r}")
    _check_keys(raw, set(_HULL_SCHEMA) | set(_HULL_GROUPS) | set(_HULL_BOOLS), source, "hull.")
    values: dict[str, Any] = {}
    for key, default in _HULL_BOOLS.items():
        value = raw.get(key, default)
        if not isinstance(value, bool):
            raise BoatModelError(f"{source}: key 'hull.{key}': expected true or false, got {value!r}")
        values[key] = value
    for key, (field, default) in _HULL_SCHEMA.items():
        values[field] = _number_or_default(raw, key, default, source, f"hull.{key}")
    for group, keys in _HULL_GROUPS.items():
        sub = raw.get(group, {})
        if sub is None:
            sub = {}
        if not isinstance(sub, Mapping):
            raise BoatModelError(f"{source}: key 'hull.{group}': expected a mapping, got {sub!r}")
        _check_keys(sub, set(keys), source, f"hull.{group}.")
        for key, default in keys.items():
            field = _GROUP_FIELD.get((group, key), key)
            values[field] = _number_or_default(sub, key, default, source, f"hull.{group}.{key}")
    hull = HullModel(**values)
    _check_hull_physics(hull, source)
    return hull

def _yaml_key_of(field: str) -> str:
    for key, (f, _) in _HULL_SCHEMA.items():
        if f == field:
            return f"hull.{key}"
    for group, keys in _HULL_GROUPS.items():
        for key in keys:
            if _GROUP_FIELD.get((group, key), key) == field:
                return f"hull.{group}.{key}"
    return field

def _check_hull_physics(hull: HullModel, source: str) -> None:
    for field in ("mass_kg", "Iz_kgm2", "length_m", "beam_m", "draft_m", "water_density_kgpm3"):
        if getattr(hull, field) <= 0.0:
            raise BoatModelError(f"{source}: key '{_yaml_key_of(field)}': expected > 0, "
                                 f"got {getattr(hull, field)}")
    for field in _NONPOSITIVE:
        if getattr(hull, field) > 0.0:
            raise BoatModelError(f"{source}: key '{_yaml_key_of(field)}': expected <= 0 (Fossen "
                                 f"sign convention: it must damp or add inertia), got {getattr(hull, field)}")
    for field in _NONNEGATIVE:
        if getattr(hull, field) < 0.0:
            raise BoatModelError(f"{source}: key '{_yaml_key_of(field)}': expected >= 0, "
                                 f"got {getattr(hull, field)}")
    m22 = hull.mass_kg - hull.Y_vdot
    m23 = hull.mass_kg * hull.x_g_m - hull.Y_rdot
    m32 = hull.mass_kg * hull.x_g_m - hull.N_vdot
    m33 = hull.Iz_kgm2 - hull.N_rdot
    if m22 * m33 - m23 * m32 <= 0.0:
        raise BoatModelError(f"{source}: key 'hull.Iz_kgm2': the sway-yaw mass matrix is not positive "
                             f"definite (I_z too small for m*x_g^2 and the added-mass coupling)")

def _parse_thrusters(raw: Any, source: str) -> tuple[ThrusterSpec, ...]:
    if not isinstance(raw, list) or not raw:
        raise BoatModelError(f"{source}: key 'thrusters': expected a non-empty list of thrusters")
    specs = []
    channels: set[int] = set()
    for i, item in enumerate(raw):
        where = f"thrusters[{i}]"
        if not isinstance(item, Mapping):
            raise BoatModelError(f"{source}: key '{where}': expected a mapping")
        _check_keys(item, set(_THRUSTER_KEYS), source, f"{where}.")
        for key, default in _THRUSTER_KEYS.items():
            if default is _REQ and key not in item:
                raise BoatModelError(f"{source}: missing key '{where}.{key}'")
        name = item["name"]
        if not isinstance(name, str) or not name:
            raise BoatModelError(f"{source}: key '{where}.name': expected a non-empty string")
        channel = item["servo_channel"]
        if isinstance(channel, bool) or not isinstance(channel, int) or not 1 <= channel <= 32:
            raise BoatModelError(f"{source}: key '{where}.servo_channel': expected an integer "
                                 f"1..32 (the autopilot SERVOn output), got {channel!r}")
        if channel in channels:
            raise BoatModelError(f"{source}: key '{where}.servo_channel': channel {channel} "
                                 f"is used by two thrusters")
        channels.add(channel)
        nums = {k: _number(item[k], source, f"{where}.{k}")
                for k in ("x_m", "y_m", "k_fwd", "k_rev", "n_max_rev_s", "time_constant_s")}
        for k in ("k_fwd", "k_rev", "n_max_rev_s"):
            if nums[k] <= 0.0:
                raise BoatModelError(f"{source}: key '{where}.{k}': expected > 0, got {nums[k]}")
        if nums["time_constant_s"] < 0.0:
            raise BoatModelError(f"{source}: key '{where}.time_constant_s': expected >= 0")
        n_rev = None
        if item.get("n_max_reverse_rev_s") is not None:
            n_rev = _number(item["n_max_reverse_rev_s"], source, f"{where}.n_max_reverse_rev_s")
            if n_rev <= 0.0:
                raise BoatModelError(f"{source}: key '{where}.n_max_reverse_rev_s': expected > 0")
        mount = math.radians(_number(item.get("mount_angle_deg", 0.0), source,
                                     f"{where}.mount_angle_deg"))
        steerable, max_angle, max_rate = False, 0.0, 0.0
        pod = item.get("pod")
        if pod is not None:
            if not isinstance(pod, Mapping):
                raise BoatModelError(f"{source}: key '{where}.pod': expected a mapping with "
                                     f"max_angle_deg and max_rate_deg_s")
            _check_keys(pod, set(_POD_KEYS), source, f"{where}.pod.")
            for key in _POD_KEYS:
                if key not in pod:
                    raise BoatModelError(f"{source}: missing key '{where}.pod.{key}'")
            max_angle = math.radians(_number(pod["max_angle_deg"], source, f"{where}.pod.max_angle_deg"))
            max_rate = math.radians(_number(pod["max_rate_deg_s"], source, f"{where}.pod.max_rate_deg_s"))
            if not 0.0 < max_angle <= math.pi or max_rate <= 0.0:
                raise BoatModelError(f"{source}: key '{where}.pod': expected 0 < max_angle_deg <= 180 "
                                     f"and max_rate_deg_s > 0")
            steerable = True
        specs.append(ThrusterSpec(name=name, servo_channel=channel, n_max_reverse_rev_s=n_rev,
                                  mount_angle_rad=mount, steerable=steerable,
                                  max_angle_rad=max_angle, max_rate_radps=max_rate, **nums))
    return tuple(specs)
