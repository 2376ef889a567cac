"""Property tests (hypothesis): a boat config or a formation shape with any one
thing broken, a value of a wrong kind or a key that does not exist, is refused
with one line that names the key; and any bytes at all as a config file give a
one-line ConfigError, never another exception."""
from __future__ import annotations

import copy
import tempfile
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is a [test] dependency")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from mutations import assert_refused, broken  # noqa: E402
from onboard.config import ConfigError, config_from_mapping, load_config  # noqa: E402
from onboard.formation.shapes import ShapeError, shape_from_dict  # noqa: E402

REPO = Path(__file__).resolve().parents[2]
BASE = yaml.safe_load((REPO / "onboard" / "defaults" / "boat.yaml").read_text())
BASE["mission"] = {"type": "waypoints", "waypoints_ned_m": [[0.0, 0.0], [10.0, 0.0]], "speed_mps": 1.5,
                   "guidance": {"lookahead_m": 6.0, "acceptance_radius_m": 3.0}, "at_end": "hold"}
SHAPE = yaml.safe_load((REPO / "tests" / "data" / "triangle.yaml").read_text())
# preflight.cameras maps camera names (any) to rates: no key of it is unknown
FREE_FORM = frozenset({"cameras"})
PROPERTY = settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def test_the_bases_are_valid():
    config_from_mapping(copy.deepcopy(BASE), "base.yaml")
    shape_from_dict(copy.deepcopy(SHAPE), "triangle.yaml")


@PROPERTY
@given(broken(BASE, skip=FREE_FORM))
def test_a_broken_boat_config_is_refused_naming_the_key(case):
    doc, key = case
    assert_refused(lambda: config_from_mapping(doc, "boat.yaml"), ConfigError, "boat.yaml", key)


@PROPERTY
@given(broken(SHAPE))
def test_a_broken_shape_is_refused_naming_the_key(case):
    doc, key = case
    assert_refused(lambda: shape_from_dict(doc, "shape.yaml"), ShapeError, "shape.yaml", key)


@settings(max_examples=200, deadline=None)
@given(st.binary(max_size=400))
def test_any_bytes_as_a_config_file_give_one_line(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "boat.yaml"
        path.write_bytes(content)
        assert_refused(lambda: load_config(path), ConfigError, str(path))
