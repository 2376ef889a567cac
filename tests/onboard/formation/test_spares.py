"""Spare bays: the shape file's `spares`, who holds which place, the gain sets the
plan needs, and the gains file that carries them."""
import json

import numpy as np
import pytest
import yaml

from onboard.formation.gain_design import GainDesignError, design_gains
from onboard.formation.gains_file import load_gains, save_gains
from onboard.formation.shapes import ShapeError, load_shape, resolve_shape_path, shape_from_dict
from onboard.formation.spares import plan_slot_sets, scored_shape, slot_holders


@pytest.fixture(scope="module")
def shape():
    return load_shape("raft-2x3-spares")


@pytest.fixture(scope="module")
def design(shape):
    return design_gains(shape)


def test_the_shipped_shape_lists_two_spares_beside_the_raft(shape):
    raft = load_shape("raft-2x3")
    assert shape.spares == (7, 8) and shape.fill_order == (3, 6, 2, 5, 1, 4) and shape.plan_disabled == 2
    assert np.array_equal(shape.coords[:6], raft.coords)
    # the raft's places see each other as in raft-2x3: the reserve places hide nothing
    assert np.array_equal(shape.adjacency[:6, :6], raft.adjacency)


def test_free_places_are_taken_in_fill_order_by_the_spares_in_their_order(shape):
    assert slot_holders(shape, ()) == {b: b for b in shape.ids}
    assert slot_holders(shape, {6}) == {1: 1, 2: 2, 3: 3, 4: 4, 5: 5, 6: 7, 8: 8}
    # two out: place 3 comes before place 6 in the fill order, whichever went first
    assert slot_holders(shape, {6, 3}) == {1: 1, 2: 2, 3: 7, 4: 4, 5: 5, 6: 8}
    # a disabled spare is not used; the other one is
    assert slot_holders(shape, {7, 3}) == {1: 1, 2: 2, 3: 8, 4: 4, 5: 5, 6: 6}
    # more out than spares: the later places in the fill order stay empty
    assert slot_holders(shape, {1, 2, 3}) == {2: 8, 3: 7, 4: 4, 5: 5, 6: 6}


def test_e_f_is_scored_on_the_places_filled(shape):
    assert scored_shape(shape, {3, 6}).ids == (1, 2, 7, 4, 5, 8)
    assert scored_shape(shape, ()).ids == (1, 2, 3, 4, 5, 6)
    raft = load_shape("raft-2x3")
    assert scored_shape(raft, {2}) is raft


def test_the_plan_has_one_gain_set_per_set_of_filled_slots(shape, design):
    slots = plan_slot_sets(shape)
    assert slots == [frozenset({1, 2, 3, 4, 5, 6, 8}), frozenset({1, 2, 3, 4, 5, 6, 7}),
                     frozenset({1, 2, 3, 4, 5, 6})]
    assert [s for s, _ in design.plan] == slots
    raft = design_gains(load_shape("raft-2x3"))
    six = design.with_out({3, 6})
    assert six.shape.ids == (1, 2, 7, 4, 5, 8)
    assert six.margin == pytest.approx(raft.margin, abs=1e-3)
    # spare 7 in place 3 has place 3's row, with the bays now in its neighbours' places
    assert set(six.row(7)) == {{6: 8}.get(b, b) for b in raft.row(3)}
    assert design.with_out(()).shape.ids == shape.ids
    assert design.with_out({1, 2, 3}) is None        # beyond the plan


def test_the_gains_file_carries_the_plan_and_checks_it(tmp_path, shape, design):
    path = save_gains(tmp_path / "g.json", design)
    back = load_gains(path)
    assert [s for s, _ in back.plan] == [s for s, _ in design.plan]
    assert all(np.allclose(a, b) for (_, a), (_, b) in zip(back.plan, design.plan))
    data = json.loads(path.read_text())
    data["spare_plan"] = data["spare_plan"][:2]
    path.write_text(json.dumps(data))
    with pytest.raises(GainDesignError, match="key 'spare_plan': no gains for slots \\[7, 8\\] empty"):
        load_gains(path)
    data = json.loads((save_gains(tmp_path / "h.json", design)).read_text())
    data["spare_plan"][0]["gains"]["real"][0][0] += 0.5
    path.write_text(json.dumps(data))
    with pytest.raises(GainDesignError, match="do not hold the shape"):
        load_gains(path)


def test_a_shape_without_spares_writes_the_gains_file_it_always_did(tmp_path):
    raft = design_gains(load_shape("raft-2x3"))
    data = json.loads(save_gains(tmp_path / "r.json", raft).read_text())
    assert "spare_plan" not in data and "spares" not in data["shape"]
    assert raft.plan == ()


def _spares_yaml(**spares):
    data = yaml.safe_load(resolve_shape_path("raft-2x3-spares").read_text())
    data["spares"] = spares
    return data


@pytest.mark.parametrize("spares,names", [
    ({"bays": [9]}, "key 'spares.bays': expected agents' ids, no agent 9"),
    ({"bays": []}, "key 'spares.bays': expected agents' ids, got an empty list"),
    ({"bays": [7, 7]}, "key 'spares.bays': a boat id is listed twice"),
    ({"bays": "7"}, "key 'spares.bays': expected a list of boat ids"),
    ({"bays": [7, 8], "fill_order": [1, 2, 3]}, "key 'spares.fill_order': expected every place once"),
    ({"bays": [7, 8], "fill_order": [1, 2, 3, 4, 5, 7]}, "key 'spares.fill_order'"),
    ({"bays": [7, 8], "plan_disabled": -1}, "key 'spares.plan_disabled': expected an integer"),
    ({"bays": [7, 8], "colour": 1}, "key 'spares.colour': unknown key"),
    ({"bays": [1, 2, 3, 4, 5, 6]}, "key 'spares.bays': leaves 2 places"),
])
def test_a_bad_spares_block_is_refused_naming_the_key(spares, names):
    with pytest.raises(ShapeError) as error:
        shape_from_dict(_spares_yaml(**spares), source="s.yaml")
    assert names in str(error.value) and "\n" not in str(error.value)


def test_a_plan_the_graph_cannot_carry_is_refused_naming_the_spares():
    data = _spares_yaml(bays=[7, 8], plan_disabled=5)
    with pytest.raises(GainDesignError, match="key 'spares': with slots"):
        design_gains(shape_from_dict(data, source="s.yaml"))
