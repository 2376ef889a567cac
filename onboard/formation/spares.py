"""Spare bays: who holds which place when some bays are out of service. Pure.

A shape with spares (shapes.py, `spares:`) draws every bay at a slot: the places
of the shape proper, and a reserve slot beside it for each spare. When bays are
disabled, the free places are taken in the shape's `fill_order` by the spares
still in service, in the order `spares.bays` lists them; a spare that takes a
place leaves its reserve slot empty, and a disabled spare's slot is empty too.
The rule is a function of the set of disabled bays alone, not of the order in
which a boat learnt of them, so two boats that agree on who is out agree on who
is where (docs/formation.md, "Spares").

The gains depend only on which slots are filled (the bays' ids are labels), so the
gain sets a plan needs are one per distinct set of filled slots (`plan_slot_sets`),
designed by `scarab formation design` and carried in the gains file.
"""
from __future__ import annotations

from itertools import combinations
from typing import Iterable

import numpy as np

from onboard.formation.shapes import Shape, make_shape


def places(shape: Shape) -> tuple[int, ...]:
    """The slots of the shape proper (by the id of the bay drawn there), agents' order."""
    return tuple(b for b in shape.ids if b not in shape.spares)


def slot_holders(shape: Shape, disabled: Iterable[int]) -> dict[int, int]:
    """Filled slot (by the id of the bay drawn there) -> the bay in it now, for the
    bays in `disabled` out of service. Without spares: every bay not disabled at
    its own slot."""
    out = set(int(b) for b in disabled)
    if not shape.spares:
        return {b: b for b in shape.ids if b not in out}
    ready = [b for b in shape.spares if b not in out]
    holders: dict[int, int] = {}
    for place in shape.fill_order:
        if place not in out:
            holders[place] = place
        elif ready:
            holders[place] = ready.pop(0)
    for spare in ready:              # unused: still at its reserve slot
        holders[spare] = spare
    return {slot: holders[slot] for slot in shape.ids if slot in holders}


def sub_shape(shape: Shape, holders: dict[int, int], slots: Iterable[int] | None = None) -> Shape:
    """The shape of the filled slots (or of `slots` among them), each named by the
    bay in it, the sensing graph the full one's restricted to them."""
    keep = [k for k, b in enumerate(shape.ids) if b in holders and (slots is None or b in set(slots))]
    index = np.array(keep, dtype=int)
    return make_shape(shape.name, [holders[shape.ids[k]] for k in keep], shape.coords[index],
                      shape.spacing_m, shape.adjacency[np.ix_(index, index)], shape.description,
                      shape.graph_spec, shape.source, shape.loose_start)


def scored_shape(shape: Shape, disabled: Iterable[int]) -> Shape:
    """The places that are filled, named by their bays: what e_f is measured on.
    A shape without spares is returned as it is."""
    if not shape.spares:
        return shape
    return sub_shape(shape, slot_holders(shape, disabled), places(shape))


def plan_slot_sets(shape: Shape) -> list[frozenset[int]]:
    """Every set of filled slots that up to `plan_disabled` bays out can leave, other
    than all of them, in a fixed order (fewest missing first, then by slot)."""
    found: set[frozenset[int]] = set()
    full = frozenset(shape.ids)
    for count in range(1, shape.plan_disabled + 1):
        for out in combinations(shape.ids, count):
            slots = frozenset(slot_holders(shape, out))
            if slots != full:
                found.add(slots)
    order = {b: k for k, b in enumerate(shape.ids)}
    return sorted(found, key=lambda s: (-len(s), sorted(order[b] for b in full - s)))
