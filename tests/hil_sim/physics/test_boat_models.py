"""Boat model YAML: both shipped boats load; bad files name the key."""
from __future__ import annotations

import math
import textwrap
from pathlib import Path

import pytest

from hil_sim.physics.hull import BOATS_DIR, BoatModelError, load_boat_model

GOOD = textwrap.dedent("""\
    name: test
    hull:
      length_m: 1.0
      beam_m: 0.4
      draft_m: 0.1
      mass_kg: 10.0
      Iz_kgm2: 0.8
      added_mass: {X_udot: -1.0, Y_vdot: -5.0, N_rdot: -0.5}
      linear_damping: {X_u: -2.0, Y_v: -10.0, N_r: -1.0}
    thrusters:
      - {name: left, servo_channel: 1, x_m: -0.4, y_m: -0.1, k_fwd: 0.01, k_rev: 0.008,
         n_max_rev_s: 40, time_constant_s: 0.1}
      - {name: right, servo_channel: 3, x_m: -0.4, y_m: 0.1, k_fwd: 0.01, k_rev: 0.008,
         n_max_rev_s: 40, time_constant_s: 0.1, pod: {max_angle_deg: 30, max_rate_deg_s: 60}}
    """)


def write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "boat.yaml"
    p.write_text(text)
    return p


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_shipped_boats_load_by_name(name):
    model = load_boat_model(name)
    assert model.name == name
    assert [t.servo_channel for t in model.thrusters] == [1, 3]
    assert model.thrusters[0].y_m < 0 < model.thrusters[1].y_m   # left to port
    assert model.source == str(BOATS_DIR / f"{name}.yaml")


def test_load_by_path_and_pod(tmp_path):
    model = load_boat_model(write(tmp_path, GOOD))
    assert not model.thrusters[0].steerable
    pod = model.thrusters[1]
    assert pod.steerable and math.isclose(pod.max_angle_rad, math.radians(30))
    assert math.isclose(pod.max_rate_radps, math.radians(60))


@pytest.mark.parametrize("old,new,key", [
    ("  mass_kg: 10.0\n", "", "hull.mass_kg"),                                  # missing
    ("mass_kg: 10.0", "mass_kg: heavy", "hull.mass_kg"),                           # wrong type
    ("mass_kg: 10.0", "mass_kg: -1", "hull.mass_kg"),                              # impossible
    ("X_u: -2.0", "X_u: 2.0", "hull.linear_damping.X_u"),                          # feeds energy
    ("X_u: -2.0", "X_uu: -2.0", "hull.linear_damping.X_uu"),                       # unknown key
    ("Y_vdot: -5.0, ", "", "hull.added_mass.Y_vdot"),
    ("servo_channel: 3", "servo_channel: 1", "thrusters[1].servo_channel"),        # duplicate
    ("servo_channel: 3", "servo_channel: three", "thrusters[1].servo_channel"),
    (", time_constant_s: 0.1}", "}", "thrusters[0].time_constant_s"),
    ("max_rate_deg_s: 60", "max_rate: 60", "thrusters[1].pod.max_rate"),
    ("name: test\n", "name: test\nhul: {}\n", "hul"),
    ("Iz_kgm2: 0.8", "Iz_kgm2: true", "hull.Iz_kgm2"),
])
def test_bad_yaml_names_file_and_key(tmp_path, old, new, key):
    assert old in GOOD
    path = write(tmp_path, GOOD.replace(old, new, 1))
    with pytest.raises(BoatModelError) as err:
        load_boat_model(path)
    msg = str(err.value)
    assert str(path) in msg
    assert f"'{key}'" in msg


def test_not_yaml_and_missing_file(tmp_path):
    with pytest.raises(BoatModelError, match="not valid YAML"):
        load_boat_model(write(tmp_path, "name: [unclosed\n"))
    with pytest.raises(BoatModelError, match="not found.*bay"):
        load_boat_model("no_such_boat")
    with pytest.raises(BoatModelError, match="expected a mapping"):
        load_boat_model(write(tmp_path, "- 1\n- 2\n"))


def test_mass_matrix_must_be_positive_definite(tmp_path):
    text = GOOD.replace("  Iz_kgm2: 0.8\n", "  Iz_kgm2: 0.01\n  x_g_m: 0.5\n")
    assert text != GOOD
    with pytest.raises(BoatModelError, match="hull.Iz_kgm2"):
        load_boat_model(write(tmp_path, text))
