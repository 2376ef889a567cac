"""Property tests (hypothesis): a scenario with any one thing broken, a value of
a wrong kind or a key that does not exist, is refused before anything starts
with one line that names the key; any bytes at all as a scenario file give one
line too. (`boat_config` is a boat config, checked by `scarab swarm` with the
boat's own loader: tests/onboard/test_boat_config_properties.py.)"""
from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
import yaml

hypothesis = pytest.importorskip("hypothesis", reason="hypothesis is a [test] dependency")
from hypothesis import HealthCheck, given, settings, strategies as st  # noqa: E402

from hil_sim.scenario import ScenarioError, load_scenario, resolve_scenario_path  # noqa: E402
from mutations import assert_refused, broken  # noqa: E402

BASES = {name: yaml.safe_load(resolve_scenario_path(name).read_text()) for name in ("line", "raft-2x3", "dock")}
PROPERTY = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def _load(doc) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.yaml"
        path.write_text(yaml.safe_dump(doc))
        load_scenario(str(path))


@pytest.mark.parametrize("name", sorted(BASES))
def test_the_bases_are_valid(name):
    load_scenario(name)


@pytest.mark.parametrize("name", sorted(BASES))
def test_a_broken_scenario_is_refused_naming_the_key(name):
    @PROPERTY
    @given(broken(BASES[name], skip=frozenset({"boat_config"})))
    def check(case):
        doc, key = case
        assert_refused(lambda: _load(doc), ScenarioError, "s.yaml", key)
    check()


@settings(max_examples=150, deadline=None)
@given(st.binary(max_size=400))
def test_any_bytes_as_a_scenario_file_give_one_line(content):
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "s.yaml"
        path.write_bytes(content)
        assert_refused(lambda: load_scenario(str(path)), ScenarioError, str(path))
