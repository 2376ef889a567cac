import json

import numpy as np
import pytest

from onboard.formation.design_command import design_command
from onboard.formation.gain_design import GainDesignError, design_gains
from onboard.formation.gains_file import gains_to_dict, load_gains, save_gains
from onboard.formation.shapes import load_shape, make_shape, shipped_shape_names

SHIPPED = ["raft-2x3", "x-5", "line", "wedge", "grid-3x3", "grid-5x5", "raft-2x3-spares"]


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_shape_gains(design_for, name):
    design = design_for(name)
    shape, a = design.shape, design.gains
    z = shape.coords
    ones = np.ones(shape.n)
    assert design.kernel_residual < 1e-6
    assert np.linalg.norm(a @ z) < 1e-6 * np.linalg.norm(z) and np.linalg.norm(a @ ones) < 1e-6
    # every translation, rotation and scaling of the shape is an equilibrium
    moved = (2.5 * np.exp(0.7j)) * z + (3 - 4j)
    assert np.linalg.norm(a @ moved) < 1e-5
    assert design.margin > 0.05
    # A = -L, L Hermitian PSD: eigenvalues 0, 0, then in [-1, -margin]
    assert np.allclose(a, a.conj().T, atol=1e-12)
    eig = np.sort(np.linalg.eigvalsh(-a))
    assert abs(eig[0]) < 1e-8 and abs(eig[1]) < 1e-8
    assert eig[2] == pytest.approx(design.margin, abs=1e-8)
    assert eig[-1] <= 1 + 1e-6
    # no gain where nobody senses
    off = ~(shape.adjacency | np.eye(shape.n, dtype=bool))
    assert np.all(a[off] == 0)
    assert np.all(np.abs(design.eigenvalues.imag) < 1e-8)


def test_margins_are_what_the_docs_say(design_for):
    # docs/formation.md quotes these; keep them in step
    expected = {"raft-2x3": 0.460, "x-5": 0.833, "line": 0.225, "wedge": 0.174,
                "grid-3x3": 0.333, "grid-5x5": 0.162}
    for name, value in expected.items():
        assert design_for(name).margin == pytest.approx(value, abs=2e-3), name


def test_solvers_agree_and_fallback_works():
    shape = load_shape("raft-2x3")
    clarabel = design_gains(shape, solvers=("CLARABEL",))
    scs = design_gains(shape, solvers=("NO_SUCH_SOLVER", "SCS"))
    assert scs.solver["name"] == "SCS" and clarabel.solver["name"] == "CLARABEL"
    assert scs.margin == pytest.approx(clarabel.margin, abs=1e-3)


def ring(n):
    adj = np.zeros((n, n), dtype=bool)
    for i in range(n):
        adj[i, (i + 1) % n] = adj[(i + 1) % n, i] = True
    return adj


def test_leaf_node_is_refused():
    z = np.arange(4.0)          # a straight line seen through occluding hulls: a path
    adj = ring(4)
    adj[0, 3] = adj[3, 0] = False
    with pytest.raises(GainDesignError, match=r"boat\(s\) \[1, 4\] sense fewer than 2"):
        design_gains(make_shape("straight", [1, 2, 3, 4], z, 3.0, adj))


def test_exactly_straight_line_with_camera_visibility_cannot_be_carried():
    from onboard.formation.sensing_graph import visible_graph
    z = np.arange(4.0)
    adj = visible_graph(z, 2.5, 0.25)
    with pytest.raises(GainDesignError, match="fewer than 2"):
        design_gains(make_shape("straight", [1, 2, 3, 4], z, 3.0, adj))


def test_collinear_shape_is_fine_with_enough_sensing():
    # complex gains need no triangle around a boat: a line works when boats see 2 each
    z = np.arange(4.0)
    design = design_gains(make_shape("line-complete", [1, 2, 3, 4], z, 3.0,
                                     ~np.eye(4, dtype=bool)))
    assert design.margin > 0.5


def test_disconnected_graph_is_refused():
    adj = np.zeros((6, 6), dtype=bool)
    adj[:3, :3] = adj[3:, 3:] = True
    z = np.array([0, 1, 1j, 3, 4, 3 + 1j])
    with pytest.raises(GainDesignError, match=r"disconnected: \{1, 2, 3\}; \{4, 5, 6\}"):
        design_gains(make_shape("two", range(1, 7), z, 1.0, adj))


def test_two_boats_are_refused():
    with pytest.raises(GainDesignError, match="at least 3 boats"):
        design_gains(make_shape("pair", [1, 2], [0, 1], 1.0, ~np.eye(2, dtype=bool)))


def test_one_way_sensing_is_refused():
    adj = ~np.eye(4, dtype=bool)
    adj[0, 1] = False
    with pytest.raises(GainDesignError, match="boat 2 senses boat 1 but not the other way"):
        design_gains(make_shape("oneway", [1, 2, 3, 4], [0, 1, 1j, 1 + 1j], 1.0, adj))


def test_every_boat_with_two_neighbours_is_not_enough_for_a_generic_shape():
    # a ring carries a regular polygon (by symmetry) but not a perturbed one
    regular = np.exp(2j * np.pi * np.arange(5) / 5)
    assert design_gains(make_shape("pentagon", range(1, 6), regular, 1.0, ring(5))).margin > 0.5
    perturbed = regular * np.array([1.0, 1.2, 0.9, 1.1, 1.3])
    with pytest.raises(GainDesignError, match="cannot carry this shape"):
        design_gains(make_shape("bent", range(1, 6), perturbed, 1.0, ring(5)))


def test_bow_tie_has_a_free_hinge():
    # two triangles sharing boat 3: each boat has 2+ neighbours and gains exist, but
    # each triangle can turn and scale about boat 3 on its own -> margin 0
    z = np.array([-1 + 0.5j, -1 - 0.5j, 0, 1 + 0.5j, 1 - 0.5j])
    adj = np.zeros((5, 5), dtype=bool)
    for i, j in [(0, 1), (0, 2), (1, 2), (2, 3), (2, 4), (3, 4)]:
        adj[i, j] = adj[j, i] = True
    with pytest.raises(GainDesignError, match=r"convergence margin is .*e-"):
        design_gains(make_shape("bowtie", range(1, 6), z, 1.0, adj))


def test_gains_file_round_trip(tmp_path, design_for):
    design = design_for("grid-5x5")
    path = save_gains(tmp_path / "sub" / "g.json", design)
    back = load_gains(path)
    assert np.array_equal(back.gains, design.gains)
    assert back.shape.ids == design.shape.ids
    assert np.allclose(back.shape.coords, design.shape.coords)
    assert np.array_equal(back.shape.adjacency, design.shape.adjacency)
    assert back.shape.spacing_m == design.shape.spacing_m
    assert back.shape.loose_start == design.shape.loose_start
    assert back.margin == pytest.approx(design.margin, abs=1e-12)
    assert back.solver["name"] == design.solver["name"]
    data = json.loads(path.read_text())
    assert data["format"] == "scarab-formation-gains" and data["version"] == 1
    assert len(data["eigenvalues"]["real"]) == 25


def test_gains_file_is_rechecked_on_load(tmp_path, design_for):
    good = gains_to_dict(design_for("raft-2x3"))

    def write(data):
        path = tmp_path / "g.json"
        path.write_text(json.dumps(data))
        return path

    tampered = json.loads(json.dumps(good))
    tampered["gains"]["real"][0][1] += 0.1           # breaks A z = 0
    with pytest.raises(GainDesignError, match="do not hold the shape"):
        load_gains(write(tampered))
    tampered = json.loads(json.dumps(good))
    tampered["gains"]["real"][0][2] = 0.5            # boat 1 does not sense boat 3
    with pytest.raises(GainDesignError, match=r"A\[1, 3\] is non-zero"):
        load_gains(write(tampered))
    tampered = dict(good, version=99)
    with pytest.raises(GainDesignError, match="version"):
        load_gains(write(tampered))
    path = tmp_path / "junk.json"
    path.write_text("{not json")
    with pytest.raises(GainDesignError, match="not valid JSON"):
        load_gains(path)
    with pytest.raises(GainDesignError, match="no such file"):
        load_gains(tmp_path / "missing.json")


def test_design_command_success(tmp_path, capsys):
    out = tmp_path / "x.json"
    assert design_command("x-5", str(out)) == 0
    printed = capsys.readouterr().out
    assert "min eigenvalue (convergence margin) 0.8333" in printed
    assert f"wrote {out}" in printed and "kernel residual" in printed
    assert load_gains(out).shape.name == "x-5"


def test_design_command_default_output_name(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert design_command("line", None) == 0
    assert (tmp_path / "line.gains.json").is_file()


def test_design_command_failures_are_one_line(tmp_path, capsys):
    bad = tmp_path / "straight.yaml"
    bad.write_text("name: straight\nspacing_m: 3\nagents:\n"
                   + "".join(f"  - {{id: {i}, x: {i}, y: 0}}\n" for i in range(1, 5))
                   + "graph: {type: visible, range: 2.5}\n")
    assert design_command(str(bad), str(tmp_path / "o.json")) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "fewer than 2 neighbours" in err
    assert design_command("no-such-shape", None) == 2
    assert "no shape file" in capsys.readouterr().err
    assert not (tmp_path / "o.json").exists()


def test_all_shipped_shapes_are_covered():
    assert sorted(SHIPPED) == sorted(shipped_shape_names())
