"""The formation mission's spares: which bays this boat holds out of service, and
the design it steers by for that (docs/formation.md, "Spares").

Every tick it hands the boat's view (the bays seen, its heading and speed through
the water, what the law asks of each bay, the least over the designs that bay
may be running: `_candidate_rows`, and how far each is off its place among the
others seen, in the design it runs: `off_place_m`) to its own `DisabledWatch`
(onboard/formation/disabled.py); with the RF
bus allowed it also tells the fleet what it declared and takes what the fleet
declared (onboard/comms `notify_unit_disabled`, `disabled_units`). When the set of
bays out changes, it picks the gain set the plan holds for it (`GainDesign.with_out`)
and the guidance switches to it. A disabled hull still in view, and any bay seen
closer than a hull is to be kept off, is handed to the law as an obstacle (its
nearest edge, a circle of `hull_radius_m`), so the live boats keep clear of it and
a disabled one drifts out of the formation. Only I/O-free bookkeeping
here; the host gives the events and the bus.
"""
from __future__ import annotations

import math
from typing import Any, Callable, NamedTuple

from itertools import combinations

from onboard.formation.disabled import DisabledConfig, DisabledWatch, least_asked_speeds_mps, off_place_m
from onboard.formation.frames import body_to_compass, body_to_plane
from onboard.formation.gain_design import GainDesign
from onboard.formation.params import AgentGains, ControlParams, agent_gains
from onboard.formation.spares import slot_holders


class HullEdge(NamedTuple):
    """A disabled hull as an obstacle record for the law (formation/hazards.py)."""
    obstacle_id: int
    x_fwd_m: float
    y_stbd_m: float
    inside: bool


_ORIGIN = HullEdge(0, 0.0, 0.0, False)      # this boat, where it sees from


class SpareSwitch:
    def __init__(self, design: GainDesign, boat_id: int, cfg: DisabledConfig, params: ControlParams,
                 emit: Callable[..., None], comms: Callable[[], Any]):
        self.full = design
        self.boat_id = boat_id
        self.cfg = cfg
        self.params = params
        self.watch = DisabledWatch(cfg, boat_id)
        self.out: frozenset[int] = frozenset()
        self._emit = emit
        self._comms = comms
        self._row_cache: dict[frozenset[int], dict[int, AgentGains] | None] = {}
        # _candidate_rows for the latest (bays out, two suspects): the same every tick
        # until one of them changes
        self._candidates_key: tuple[frozenset[int], tuple[int, ...]] | None = None
        self._candidates: list[dict[int, AgentGains]] = []
        self._use(design)

    def _use(self, design: GainDesign) -> None:
        self.current = design
        self.rows: dict[int, AgentGains] = {b: agent_gains(design, b) for b in design.shape.ids}

    def _rows_for(self, out: frozenset[int]) -> dict[int, AgentGains] | None:
        if out not in self._row_cache:
            design = self.full.with_out(out) if out else self.full
            self._row_cache[out] = (None if design is None
                                    else {b: agent_gains(design, b) for b in design.shape.ids})
        return self._row_cache[out]

    def _candidate_rows(self) -> list[dict[int, AgentGains]]:
        """The designs another bay may be running: every set of bays out that this
        boat's own set and the two bays it suspects most can make (what it runs now
        first). Worked out again only when the set out or the suspects change (what
        it runs now changes only with the set out)."""
        suspects = tuple(self.watch.suspects()[:2])
        key = (self.out, suspects)
        if key == self._candidates_key:
            return self._candidates
        pool = sorted(self.out | set(suspects))
        sets = [frozenset(c) for n in range(min(len(pool), self.full.shape.plan_disabled) + 1)
                for c in combinations(pool, n)]
        found = [self.rows]
        for out in sets:
            rows = self._rows_for(out)
            if rows is not None and out != self.out:
                found.append(rows)
        self._candidates_key, self._candidates = key, found
        return found

    def update(self, now_s: float, seen: dict, heading_rad: float, speed_mps: float,
               scale: float = 1.0) -> GainDesign | None:
        """This tick's view (the bays seen, body frame; this boat's compass heading and
        speed through the water; the loose start's scale); the new design when the
        bays out changed (else None)."""
        compass = {j: body_to_compass((r.x_fwd_m, r.y_stbd_m), heading_rad) for j, r in seen.items()}
        row_sets = [{j: g for j, g in rows.items() if j != self.boat_id} for rows in self._candidate_rows()]
        view = {**seen, self.boat_id: _ORIGIN}
        asked = least_asked_speeds_mps(row_sets, view, self.params, scale, self.cfg.judged_coverage)
        asked_any = least_asked_speeds_mps(row_sets, view, self.params, scale, 0.0)
        shape = self.current.shape
        places = {b: scale * complex(z) for b, z in zip(shape.ids, shape.positions_m)}
        plane = {j: body_to_plane(r.x_fwd_m, r.y_stbd_m) for j, r in view.items()}
        off = off_place_m(places, plane, self.cfg.place_agree_m)
        alone = off_place_m(places, plane, self.cfg.place_agree_m, trim=False)
        row = self.rows.get(self.boat_id)
        comms = self._comms()
        for change, bay, why in self.watch.update(now_s, compass, heading_rad, speed_mps, asked,
                                                  self.full.shape.ids, () if row is None else row.gains,
                                                  asked_any, off, alone):
            disabled = change == "disabled"
            self._emit("bay_disabled" if disabled else "bay_back",
                       f"bay {bay} {'disabled' if disabled else 'back in service'}: {why}",
                       bay=bay, reason=why)
            if comms is not None:
                comms.notify_unit_disabled(bay, disabled, why)
        view = set(self.watch.disabled)
        if comms is not None:
            view |= set(comms.disabled_units())
        view.discard(self.boat_id)
        view &= set(self.full.shape.ids)
        if frozenset(view) == self.out:
            return None
        self.watch.settle(now_s)
        design = self.full.with_out(view)
        if design is None:
            self._emit("spares_exhausted", f"no gain set for bays {sorted(view)} out; keeping the last",
                       out=sorted(view))
            self.out = frozenset(view)
            return None
        self.out = frozenset(view)
        self._use(design)
        holders = slot_holders(self.full.shape, view)
        self._emit("spares_switched", f"bays out {sorted(view)}: formation of {design.shape.n}, "
                   + ", ".join(f"{bay} at {slot}" for slot, bay in holders.items() if slot != bay),
                   out=sorted(view), holders=[[slot, bay] for slot, bay in holders.items()])
        return design

    def hull_edges(self, seen: dict, hazard_clearance_m: float) -> tuple[HullEdge, ...]:
        """The hulls to keep off, as obstacles (ids below 0, off the obstacles' ids):
        every disabled hull in view, and every other bay seen nearer than hull_radius_m
        + hull_clearance_m once the formation had formed around it (the watch's
        `watched`). A hull that does not get out of the way is an obstacle whether
        or not this boat has declared it yet (a bay that has just stopped coasts on,
        and the collision cones and separation push count on the other boat backing
        off too); a live bay that close is kept off by its own law as well, and none
        comes that close in a formed raft. Not while the raft gathers: boats pass
        each other closer than that then, and pushing them apart tangled the raft. The law keeps
        hazard_clearance_m from an obstacle's edge; a hull is to be kept
        hull_clearance_m off, so its edge is put the difference further out (or in)."""
        edges = []
        keep_m = self.cfg.hull_radius_m + self.cfg.hull_clearance_m
        shift = keep_m - hazard_clearance_m
        for bay in sorted(seen):
            record = seen[bay]
            x, y = record.x_fwd_m, record.y_stbd_m
            d = math.hypot(x, y)
            if not d > 0.0 or (bay not in self.out and not (d < keep_m and self.watch.watched(bay))):
                continue
            k = (d - shift) / d
            edges.append(HullEdge(-bay, x * k, y * k, d < self.cfg.hull_radius_m))
        return tuple(edges)
