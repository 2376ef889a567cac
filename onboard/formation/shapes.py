"""Formation shapes: which boats, where each should be, and who senses whom.

A shape is the desired planar configuration z (complex, one entry per boat) in
units of `spacing_m`, plus the sensing graph the gain design and the control law
use. Everything here is pure except `load_shape`, which reads a YAML file.

Plane convention (the "shape plane"): the YAML coordinates are a drawing seen
from ABOVE the water, x to the right, y up the page, angles counter-clockwise.
A boat turns a body-frame measurement (x forward, y starboard) into the same
handedness as c = x_fwd - i*y_stbd (starboard is clockwise from the bow seen
from above), and a world NED position into c = east + i*north. Using one
handedness everywhere matters: the barycentric gains are invariant to rotation
and scaling of z but NOT to reflection, so a mirrored convention would drive
the swarm to the mirror image of the drawing (with the boats' ids swapped).

Sensing graph (adjacency[i, j] True: boat i senses boat j), from the YAML
`graph` block:
  complete                      every boat senses every other boat
  knn       k                   each boat senses its k nearest (made mutual)
  visible   range, occlusion_radius
                                what a 360-degree camera rig (e.g. 4 x 90 deg)
                                with a range limit can see: j within `range` of i
                                and no third boat closer than `occlusion_radius`
                                to the line of sight (lengths in spacing units)
  edges     [[id, id], ...]     explicit pairs
Graphs are undirected (mutual sensing) unless `directed: true` (edges only);
the Hermitian gain design needs mutual sensing and says so if it is missing.

Optional `spares: {bays, fill_order, plan_disabled}`: `bays` are agents drawn at
reserve places beside the shape proper, in the order they take free places;
`fill_order` lists the places (by the id of the bay drawn there) in the order free
ones are filled (default: the agents' order); the gains file carries gain sets
for every way up to `plan_disabled` bays (default: as many as there are spares)
can be out (onboard/formation/spares.py, docs/formation.md "Spares").

Optional `loose_start: {scale, hold_s, ramp_s}`: for big, dense shapes the boats
first aim at `scale` times the desired distances for hold_s seconds, then shrink
to the real spacing over ramp_s (law.loose_scale; why: docs/formation.md, "Loose start").

Optional `push_off_folds: true`: each boat also pushes off the boats outside its row
that the shape puts farther apart than the design's longest edge, while they are
nearer than that (params.push_off_within_m; why, and the shapes it is measured on:
docs/formation.md, "The non-neighbour push, swept").

The graphs themselves are built in onboard/formation/sensing_graph.py.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from onboard.config_reader import read_yaml_document
from onboard.formation.sensing_graph import complete_graph, knn_graph, visible_graph

SHAPES_PACKAGE = "onboard.formation"
SHAPES_DIR = "shapes"
GRAPH_TYPES = ("complete", "knn", "visible", "edges")
# Two desired positions closer than this (spacing units) are the same point.
COINCIDENT_TOLERANCE = 1e-6


class ShapeError(ValueError):
    """A shape file or shape definition is wrong; the message names where."""


@dataclass(frozen=True, eq=False)
class Shape:
    name: str
    ids: tuple[int, ...]           # boat ids (= the ids their tags decode to), row order
    coords: np.ndarray             # complex (n,), shape plane, units of spacing_m
    spacing_m: float
    adjacency: np.ndarray          # bool (n, n), [i, j]: i senses j; diagonal False
    description: str = ""
    graph_spec: Mapping[str, Any] = field(default_factory=dict)
    source: str | None = None      # file it came from, for messages
    loose_start: Mapping[str, float] | None = None   # {scale, hold_s, ramp_s} or None
    spares: tuple[int, ...] = ()      # spare bays, in the order they take free places
    fill_order: tuple[int, ...] = ()  # the places (ids drawn there) in the order free ones are filled
    plan_disabled: int = 0            # gain sets for up to this many bays out
    push_off_folds: bool = False      # push off too-near non-neighbours beyond the longest edge

    @property
    def n(self) -> int:
        return len(self.ids)

    @property
    def positions_m(self) -> np.ndarray:
        """Desired positions in metres (complex, shape plane)."""
        return self.coords * self.spacing_m

    def index_of(self, boat_id: int) -> int:
        try:
            return self.ids.index(int(boat_id))
        except ValueError:
            raise ShapeError(f"shape {self.name!r} has no boat with id {boat_id} "
                             f"(ids: {list(self.ids)})") from None

    def neighbours(self, boat_id: int) -> tuple[int, ...]:
        """Ids of the boats that boat_id senses."""
        i = self.index_of(boat_id)
        return tuple(self.ids[j] for j in np.flatnonzero(self.adjacency[i]))

    def desired_distance_m(self, id_a: int, id_b: int) -> float:
        a, b = self.index_of(id_a), self.index_of(id_b)
        return float(abs(self.coords[b] - self.coords[a]) * self.spacing_m)

    def sensed_pairs(self) -> list[tuple[int, int]]:
        """Unordered index pairs (i < j) where i senses j or j senses i."""
        either = self.adjacency | self.adjacency.T
        iu, ju = np.nonzero(np.triu(either, 1))
        return list(zip(iu.tolist(), ju.tolist()))

    def is_undirected(self) -> bool:
        return bool(np.array_equal(self.adjacency, self.adjacency.T))

    def to_dict(self) -> dict[str, Any]:
        """Plain data (the graph as explicit edges) that `shape_from_dict` reads back."""
        if self.is_undirected():
            edges = [[self.ids[i], self.ids[j]] for i, j in self.sensed_pairs()]
        else:
            edges = [[self.ids[i], self.ids[j]] for i, j in zip(*np.nonzero(self.adjacency))]
        return {
            "name": self.name,
            "description": self.description,
            "spacing_m": self.spacing_m,
            "agents": [{"id": b, "x": float(c.real), "y": float(c.imag)}
                       for b, c in zip(self.ids, self.coords)],
            "graph": {"type": "edges", "directed": not self.is_undirected(), "edges": edges},
            "generated_from": dict(self.graph_spec),
            **({"loose_start": dict(self.loose_start)} if self.loose_start else {}),
            **({"spares": {"bays": list(self.spares), "fill_order": list(self.fill_order),
                           "plan_disabled": self.plan_disabled}} if self.spares else {}),
            **({"push_off_folds": True} if self.push_off_folds else {}),
        }


# ---------------------------------------------------------------- construction

def make_shape(name: str, ids, coords, spacing_m: float, adjacency, description: str = "",
               graph_spec: Mapping[str, Any] | None = None, source: str | None = None,
               loose_start: Mapping[str, float] | None = None,
               spares: tuple[tuple[int, ...], tuple[int, ...], int] | None = None,
               push_off_folds: bool = False) -> Shape:
    """Validated Shape from arrays (used by the loader and by tests)."""
    where = source or name
    ids_t = tuple(int(b) for b in ids)
    z = np.asarray(coords, dtype=complex).reshape(-1)
    if z.ndim != 1 or len(z) != len(ids_t):
        raise ShapeError(f"{where}: {len(ids_t)} ids but {len(z)} coordinates")
    if len(set(ids_t)) != len(ids_t):
        dup = sorted({b for b in ids_t if ids_t.count(b) > 1})
        raise ShapeError(f"{where}: boat ids must be unique, repeated: {dup}")
    if not np.all(np.isfinite(z)):
        raise ShapeError(f"{where}: coordinates must be finite numbers")
    if not (isinstance(spacing_m, (int, float)) and math.isfinite(spacing_m) and spacing_m > 0):
        raise ShapeError(f"{where}: key 'spacing_m': expected a positive number of metres, "
                         f"got {spacing_m!r}")
    adj = np.asarray(adjacency, dtype=bool)
    if adj.shape != (len(z), len(z)):
        raise ShapeError(f"{where}: adjacency must be {len(z)}x{len(z)}, got {adj.shape}")
    adj = adj.copy()
    np.fill_diagonal(adj, False)
    for i in range(len(z)):
        for j in range(i + 1, len(z)):
            if abs(z[i] - z[j]) < COINCIDENT_TOLERANCE:
                raise ShapeError(f"{where}: boats {ids_t[i]} and {ids_t[j]} have the same "
                                 f"desired position {z[i].real:g}, {z[i].imag:g}: "
                                 "a shape needs distinct points")
    z.setflags(write=False)
    adj.setflags(write=False)
    bays, order, plan = spares or ((), (), 0)
    return Shape(name=name, ids=ids_t, coords=z, spacing_m=float(spacing_m), adjacency=adj,
                 description=description, graph_spec=dict(graph_spec or {}), source=source,
                 loose_start=dict(loose_start) if loose_start else None,
                 spares=tuple(bays), fill_order=tuple(order), plan_disabled=int(plan),
                 push_off_folds=bool(push_off_folds))


def _number(value, where: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ShapeError(f"{where}: key '{key}': expected a number, got {value!r}")
    return float(value)


def _build_graph(spec: Any, ids: tuple[int, ...], z: np.ndarray, where: str) -> np.ndarray:
    n = len(ids)
    if spec is None:
        spec = {"type": "complete"}
    if not isinstance(spec, Mapping):
        raise ShapeError(f"{where}: key 'graph': expected a mapping with 'type', got {spec!r}")
    kind = spec.get("type")
    if kind not in GRAPH_TYPES:
        raise ShapeError(f"{where}: key 'graph.type': expected one of {', '.join(GRAPH_TYPES)}, "
                         f"got {kind!r}")
    directed = spec.get("directed", False)
    if not isinstance(directed, bool):
        raise ShapeError(f"{where}: key 'graph.directed': expected true or false, got {directed!r}")
    if directed and kind != "edges":
        raise ShapeError(f"{where}: key 'graph.directed': only explicit 'edges' graphs can be "
                         "directed")
    known = {"type", "directed", "k", "range", "occlusion_radius", "edges", "note"}
    unknown = sorted(set(spec) - known)
    if unknown:
        raise ShapeError(f"{where}: key 'graph': unknown keys {unknown} (known: {sorted(known)})")
    if kind == "complete":
        return complete_graph(n)
    if kind == "knn":
        k = spec.get("k")
        if isinstance(k, bool) or not isinstance(k, int) or not 1 <= k < n:
            raise ShapeError(f"{where}: key 'graph.k': expected an integer 1..{n - 1}, got {k!r}")
        return knn_graph(z, k)
    if kind == "visible":
        range_ = _number(spec.get("range"), where, "graph.range")
        occ = _number(spec.get("occlusion_radius", 0.25), where, "graph.occlusion_radius")
        if range_ <= 0 or occ < 0:
            raise ShapeError(f"{where}: key 'graph.range' must be > 0 and "
                             "'graph.occlusion_radius' >= 0 (spacing units)")
        return visible_graph(z, range_, occ)
    edges = spec.get("edges")
    if not isinstance(edges, list) or not edges:
        raise ShapeError(f"{where}: key 'graph.edges': expected a list of [id, id] pairs")
    index = {b: i for i, b in enumerate(ids)}
    adj = np.zeros((n, n), dtype=bool)
    for k, pair in enumerate(edges):
        if (not isinstance(pair, (list, tuple)) or len(pair) != 2
                or any(isinstance(p, bool) or not isinstance(p, int) for p in pair)):
            raise ShapeError(f"{where}: key 'graph.edges[{k}]': expected [id, id], got {pair!r}")
        a, b = pair
        for p in (a, b):
            if p not in index:
                raise ShapeError(f"{where}: key 'graph.edges[{k}]': no boat with id {p}")
        if a == b:
            raise ShapeError(f"{where}: key 'graph.edges[{k}]': a boat cannot sense itself")
        adj[index[a], index[b]] = True
        if not directed:
            adj[index[b], index[a]] = True
    return adj


def shape_from_dict(data: Any, source: str = "<shape>") -> Shape:
    """Validate and build a Shape from parsed YAML/JSON data."""
    where = source
    if not isinstance(data, Mapping):
        raise ShapeError(f"{where}: expected a mapping at the top level, got {type(data).__name__}")
    known = {"name", "description", "spacing_m", "agents", "graph", "generated_from",
             "loose_start", "spares", "push_off_folds"}
    unknown = sorted(set(data) - known)
    if unknown:
        raise ShapeError(f"{where}: unknown keys {unknown} (known: {sorted(known)})")
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise ShapeError(f"{where}: key 'name': expected a non-empty string, got {name!r}")
    description = data.get("description", "")
    if not isinstance(description, str):
        raise ShapeError(f"{where}: key 'description': expected a string")
    if "spacing_m" not in data:
        raise ShapeError(f"{where}: key 'spacing_m' is missing (metres per coordinate unit)")
    spacing = data["spacing_m"]
    if isinstance(spacing, bool) or not isinstance(spacing, (int, float)):
        raise ShapeError(f"{where}: key 'spacing_m': expected a positive number of metres, "
                         f"got {spacing!r}")
    agents = data.get("agents")
    if not isinstance(agents, list) or len(agents) < 3:
        raise ShapeError(f"{where}: key 'agents': expected a list of at least 3 boats "
                         "({id, x, y} each)")
    ids: list[int] = []
    coords: list[complex] = []
    for k, agent in enumerate(agents):
        key = f"agents[{k}]"
        if not isinstance(agent, Mapping):
            raise ShapeError(f"{where}: key '{key}': expected a mapping {{id, x, y}}, got {agent!r}")
        extra = sorted(set(agent) - {"id", "x", "y"})
        if extra:
            raise ShapeError(f"{where}: key '{key}': unknown keys {extra} (expected id, x, y)")
        boat_id = agent.get("id")
        if isinstance(boat_id, bool) or not isinstance(boat_id, int) or boat_id < 0:
            raise ShapeError(f"{where}: key '{key}.id': expected a non-negative integer, "
                             f"got {boat_id!r}")
        x = _number(agent.get("x"), where, f"{key}.x")
        y = _number(agent.get("y"), where, f"{key}.y")
        ids.append(boat_id)
        coords.append(complex(x, y))
    if len(set(ids)) != len(ids):
        dup = sorted({b for b in ids if ids.count(b) > 1})
        raise ShapeError(f"{where}: key 'agents': boat ids must be unique, repeated: {dup}")
    z = np.array(coords, dtype=complex)
    adj = _build_graph(data.get("graph"), tuple(ids), z, where)
    spec = data.get("generated_from") or data.get("graph") or {"type": "complete"}
    loose = _loose_start(data.get("loose_start"), where)
    spares = _spares(data.get("spares"), tuple(ids), where)
    push_off_folds = data.get("push_off_folds", False)
    if not isinstance(push_off_folds, bool):
        raise ShapeError(f"{where}: key 'push_off_folds': expected true or false, got {push_off_folds!r}")
    return make_shape(name.strip(), ids, z, float(spacing), adj, description, spec, source, loose, spares,
                      push_off_folds)


def _id_list(value: Any, where: str, key: str) -> list[int]:
    if not isinstance(value, list) or any(isinstance(b, bool) or not isinstance(b, int) for b in value):
        raise ShapeError(f"{where}: key '{key}': expected a list of boat ids, got {value!r}")
    if len(set(value)) != len(value):
        raise ShapeError(f"{where}: key '{key}': a boat id is listed twice: {value!r}")
    return list(value)


def _spares(spec: Any, ids: tuple[int, ...], where: str) -> tuple[tuple[int, ...], tuple[int, ...], int] | None:
    """`spares: {bays, fill_order, plan_disabled}` checked against the agents."""
    if spec is None:
        return None
    if not isinstance(spec, Mapping) or "bays" not in spec:
        raise ShapeError(f"{where}: key 'spares': expected {{bays, fill_order, plan_disabled}}, got {spec!r}")
    unknown = sorted(set(spec) - {"bays", "fill_order", "plan_disabled"})
    if unknown:
        raise ShapeError(f"{where}: key 'spares.{unknown[0]}': unknown key (known: bays, fill_order, "
                         "plan_disabled)")
    bays = _id_list(spec["bays"], where, "spares.bays")
    missing = [b for b in bays if b not in ids]
    if not bays or missing:
        raise ShapeError(f"{where}: key 'spares.bays': expected agents' ids, "
                         + (f"no agent {missing[0]}" if missing else "got an empty list"))
    places = [b for b in ids if b not in bays]
    if len(places) < 3:
        raise ShapeError(f"{where}: key 'spares.bays': leaves {len(places)} places; a shape needs at least 3")
    order = _id_list(spec.get("fill_order", places), where, "spares.fill_order")
    if sorted(order) != sorted(places):
        raise ShapeError(f"{where}: key 'spares.fill_order': expected every place once (the agents that "
                         f"are not spares: {places}), got {order!r}")
    plan = spec.get("plan_disabled", len(bays))
    if isinstance(plan, bool) or not isinstance(plan, int) or not 0 <= plan <= len(ids) - 3:
        raise ShapeError(f"{where}: key 'spares.plan_disabled': expected an integer 0..{len(ids) - 3}, "
                         f"got {plan!r}")
    return tuple(bays), tuple(order), plan


def _loose_start(spec: Any, where: str) -> dict[str, float] | None:
    if spec is None:
        return None
    if not isinstance(spec, Mapping) or set(spec) != {"scale", "hold_s", "ramp_s"}:
        raise ShapeError(f"{where}: key 'loose_start': expected {{scale, hold_s, ramp_s}}, "
                         f"got {spec!r}")
    out = {k: _number(spec[k], where, f"loose_start.{k}") for k in ("scale", "hold_s", "ramp_s")}
    if out["scale"] < 1.0 or out["hold_s"] < 0 or out["ramp_s"] < 0:
        raise ShapeError(f"{where}: key 'loose_start': scale must be >= 1 and the times >= 0")
    return out


# ---------------------------------------------------------------- files

def shipped_shape_names() -> list[str]:
    folder = resources.files(SHAPES_PACKAGE).joinpath(SHAPES_DIR)
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".yaml"))


def resolve_shape_path(name_or_path: str | Path) -> Path:
    """A path to an existing file, or the name of a shipped shape ("raft-2x3")."""
    text = str(name_or_path)
    path = Path(text)
    if path.is_file():
        return path
    folder = resources.files(SHAPES_PACKAGE).joinpath(SHAPES_DIR)
    candidate = folder.joinpath(text if text.endswith(".yaml") else text + ".yaml")
    if "/" not in text and candidate.is_file():
        return Path(str(candidate))
    raise ShapeError(f"no shape file {text!r} and no shipped shape of that name "
                     f"(shipped: {', '.join(shipped_shape_names())})")


def load_shape(name_or_path: str | Path) -> Shape:
    """Read and validate a shape YAML (a path, or a shipped shape's name)."""
    path = resolve_shape_path(name_or_path)
    data = read_yaml_document(path, "shape YAML file", ShapeError)
    return shape_from_dict(data, source=str(path))
