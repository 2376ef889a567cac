from pathlib import Path

import numpy as np
import pytest

from onboard.formation.sensing_graph import knn_graph, visible_graph
from onboard.formation.shapes import (ShapeError, load_shape, make_shape, resolve_shape_path,
                                      shape_from_dict, shipped_shape_names)

EXPECTED = {"raft-2x3": 6, "x-5": 5, "line": 4, "wedge": 5, "grid-3x3": 9, "grid-5x5": 25}


def neighbours(shape, boat_id):
    return set(shape.neighbours(boat_id))


def test_the_shipped_shapes_load_with_their_boat_counts_and_mutual_graphs():
    assert set(EXPECTED) <= set(shipped_shape_names())
    for name, n in EXPECTED.items():
        shape = load_shape(name)
        assert shape.name == name and shape.n == n
        assert shape.spacing_m == 3.0
        assert shape.is_undirected()
        assert shape.adjacency.sum(axis=1).min() >= 2, name
        assert not shape.adjacency.diagonal().any()


def test_raft_graph_is_what_a_camera_rig_with_occlusion_sees():
    raft = load_shape("raft-2x3")
    # front row 1 2 3, back row 4 5 6: 1 cannot see 3 past 2, sees everyone else
    assert neighbours(raft, 1) == {2, 4, 5, 6}
    assert neighbours(raft, 2) == {1, 3, 4, 5, 6}
    assert raft.desired_distance_m(1, 5) == pytest.approx(3.0 * np.sqrt(2))


def test_x_graph_hides_opposite_corners_behind_the_centre():
    x = load_shape("x-5")
    assert neighbours(x, 3) == {1, 2, 4, 5}          # the centre sees all corners
    assert neighbours(x, 1) == {2, 3, 4}             # corner 5 is behind the centre


def test_visible_graph_occlusion_and_range():
    z = np.array([0, 1, 2, 1 + 1j])
    adj = visible_graph(z, range_=5.0, occlusion_radius=0.25)
    assert not adj[0, 2] and adj[0, 1] and adj[1, 2] and adj[0, 3]
    adj = visible_graph(z, range_=1.2, occlusion_radius=0.25)
    assert not adj[0, 3]                              # sqrt(2) > 1.2
    assert np.array_equal(adj, adj.T)


def test_knn_graph_is_mutual():
    z = np.array([0, 1, 3, 10])
    adj = knn_graph(z, 1)
    assert np.array_equal(adj, adj.T)
    assert adj[3, 2] and adj[2, 3]                    # 10's nearest is 3; made mutual


def test_load_by_name_and_by_path(tmp_path):
    path = resolve_shape_path("x-5")
    assert path.is_file()
    assert load_shape(str(path)).n == 5
    with pytest.raises(ShapeError, match="shipped: .*raft-2x3"):
        load_shape("no-such-shape")


def test_round_trip_through_dict_keeps_everything():
    shape = load_shape("grid-5x5")
    back = shape_from_dict(shape.to_dict(), "<dict>")
    assert back.ids == shape.ids
    assert np.allclose(back.coords, shape.coords)
    assert np.array_equal(back.adjacency, shape.adjacency)
    assert back.loose_start == shape.loose_start == {"scale": 1.5, "hold_s": 200.0, "ramp_s": 80.0}


GOOD = """
name: tri
spacing_m: 2.0
agents:
  - {id: 1, x: 0, y: 0}
  - {id: 2, x: 1, y: 0}
  - {id: 3, x: 0, y: 1}
"""


@pytest.mark.parametrize("text, where, what", [
    (GOOD.replace("spacing_m: 2.0", ""), "spacing_m", "missing"),
    (GOOD.replace("spacing_m: 2.0", "spacing_m: -1"), "spacing_m", "positive"),
    (GOOD.replace("x: 1, y: 0", "x: one, y: 0"), "agents[1].x", "number"),
    (GOOD.replace("id: 3", "id: 2"), "agents", "unique"),
    (GOOD.replace("x: 0, y: 1", "x: 1, y: 0"), "same desired position", "distinct"),
    (GOOD + "graph: {type: star}\n", "graph.type", "complete"),
    (GOOD + "graph: {type: edges, edges: [[1, 9]]}\n", "graph.edges[0]", "id 9"),
    (GOOD + "graph: {type: knn, k: 7}\n", "graph.k", "integer"),
    (GOOD + "graph: {type: visible}\n", "graph.range", "number"),
    (GOOD + "colour: red\n", "unknown keys", "colour"),
    (GOOD + "loose_start: {scale: 0.5, hold_s: 1, ramp_s: 1}\n", "loose_start", ">= 1"),
    ("name: [unclosed\n", "not valid YAML", ""),
])
def test_loader_errors_name_the_file_and_key(tmp_path, text, where, what):
    path = tmp_path / "bad.yaml"
    path.write_text(text)
    with pytest.raises(ShapeError) as err:
        load_shape(str(path))
    message = str(err.value)
    assert str(path) in message and where in message and what in message
    assert "\n" not in message


def test_explicit_directed_edges():
    path_text = GOOD + "graph: {type: edges, directed: true, edges: [[1, 2], [2, 3]]}\n"
    shape = shape_from_dict(__import__("yaml").safe_load(path_text), "<t>")
    assert shape.adjacency[0, 1] and not shape.adjacency[1, 0]
    assert not shape.is_undirected()


def test_make_shape_rejects_coincident_points():
    with pytest.raises(ShapeError, match="same desired position"):
        make_shape("dup", [1, 2, 3], [0, 1, 1], 1.0, ~np.eye(3, dtype=bool))


def test_push_off_folds_is_a_shape_key_that_must_be_true_or_false(tmp_path):
    assert load_shape("x-5").push_off_folds and not load_shape("raft-2x3").push_off_folds
    assert load_shape("x-5").to_dict()["push_off_folds"] is True
    text = Path(resolve_shape_path("x-5")).read_text().replace("push_off_folds: true", "push_off_folds: 'yes'")
    bad = tmp_path / "bad.yaml"
    bad.write_text(text)
    with pytest.raises(ShapeError, match="key 'push_off_folds'"):
        load_shape(bad)
