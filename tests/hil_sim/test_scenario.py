"""Scenario loading: packaged scenarios load; bad files name the key."""
import math
from pathlib import Path

import pytest

from hil_sim.scenario import ScenarioError, autopilot_port, deep_merge, load_scenario


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return str(path)


def test_packaged_line_scenario_loads():
    scenario = load_scenario("line")
    assert scenario.name == "line"
    assert len(scenario.boats) == 1
    assert scenario.boats[0].boat_config["mission"]["waypoints_ned_m"][-1] == [200, 0]
    assert scenario.substeps_per_control_step == 5


def test_seed_override():
    assert load_scenario("line", seed=7).seed == 7


def test_unknown_scenario_lists_known_ones():
    with pytest.raises(ScenarioError, match="known scenarios: .*line"):
        load_scenario("no-such-scenario")


def test_missing_required_key_is_named(tmp_path):
    with pytest.raises(ScenarioError, match=r"duration_s: missing"):
        load_scenario(write(tmp_path, "boats: [{id: 1}]\n"))


def test_wrong_type_names_key_path(tmp_path):
    text = "duration_s: 10\nboats:\n  - id: 1\n    start: {north_m: abc}\n"
    with pytest.raises(ScenarioError, match=r"boats\[0\]\.start\.north_m: expected a number, got 'abc'"):
        load_scenario(write(tmp_path, text))


def test_unknown_key_is_a_typo(tmp_path):
    with pytest.raises(ScenarioError, match=r"durration_s: unknown key"):
        load_scenario(write(tmp_path, "duration_s: 10\ndurration_s: 5\nboats: [{id: 1}]\n"))


def test_duplicate_boat_ids(tmp_path):
    with pytest.raises(ScenarioError, match="unique"):
        load_scenario(write(tmp_path, "duration_s: 10\nboats: [{id: 1}, {id: 1}]\n"))


def test_physics_rate_below_50_hz_refused(tmp_path):
    with pytest.raises(ScenarioError, match="physics_rate_hz: expected a number >= 50"):
        load_scenario(write(tmp_path, "duration_s: 10\nphysics_rate_hz: 20\nboats: [{id: 1}]\n"))


def test_not_yaml(tmp_path):
    with pytest.raises(ScenarioError, match="not valid YAML"):
        load_scenario(write(tmp_path, "duration_s: [10\n"))


def test_heading_degrees_become_radians(tmp_path):
    scenario = load_scenario(write(tmp_path, "duration_s: 10\nboats: [{id: 2, start: {heading_deg: 90}}]\n"))
    assert math.isclose(scenario.boats[0].start.heading_rad, math.pi / 2)


def test_deep_merge_does_not_modify_inputs():
    base = {"a": {"b": 1, "c": 2}}
    merged = deep_merge(base, {"a": {"b": 5}})
    assert merged == {"a": {"b": 5, "c": 2}}
    assert base == {"a": {"b": 1, "c": 2}}


def test_port_convention():
    assert [autopilot_port(14550, i) for i in (1, 2, 3)] == [14550, 14560, 14570]


def test_a_boats_params_file_is_next_to_the_scenario_and_overrides_the_defaults(tmp_path):
    """A scenario names only the parameters it changes; the rest stay the packaged
    SITL values, and a relative path is the scenario file's neighbour."""
    from hil_sim.autopilot import AutopilotEmulator
    from hil_sim.autopilot.params import ParamTable, default_params_path
    (tmp_path / "slow-failsafe.parm").write_text("FS_TIMEOUT 7\n")
    path = write(tmp_path, "name: s\nduration_s: 10\nboats:\n"
                           "  - id: 1\n    params_file: slow-failsafe.parm\n")
    spec = load_scenario(path).boats[0]
    assert spec.params_file == str(tmp_path / "slow-failsafe.parm")
    defaults = ParamTable()
    defaults.load_file(default_params_path())
    with AutopilotEmulator(1, listen_port=0, params_file=spec.params_file) as ap:
        assert ap.params.get("FS_TIMEOUT") == 7.0
        assert ap.params.get("SIM_GPS_NOISE") == defaults.get("SIM_GPS_NOISE")
        assert ap.params.get("SYSID_MYGCS") == 1


def test_a_random_start_is_one_the_boats_can_assemble_from():
    """Every boat within sight (30 m) of the chain of the others: grid-3x3 seed 22's
    first draw left one boat 34.5 m from its nearest, and it never saw anyone."""
    import math

    from hil_sim.scenario import START_CONNECTED_WITHIN_M, load_scenario, within_reach_of_each_other
    assert within_reach_of_each_other([(0.0, 0.0), (20.0, 0.0), (40.0, 0.0)], 21.0)
    assert not within_reach_of_each_other([(0.0, 0.0), (20.0, 0.0), (45.0, 0.0)], 21.0)
    for seed in (12, 22):
        starts = [(b.start.north_m, b.start.east_m) for b in load_scenario("grid-3x3", seed).boats]
        assert within_reach_of_each_other(starts, START_CONNECTED_WITHIN_M)
        assert min(math.dist(a, b) for a in starts for b in starts if a != b) >= 5.0


def test_a_start_that_cannot_be_connected_is_refused_naming_the_key(tmp_path):
    from hil_sim.scenario import ScenarioError, load_scenario
    text = (Path(__file__).resolve().parents[1] / "data" / "formation-triangle.yaml").read_text()
    path = tmp_path / "far.yaml"
    path.write_text(text.replace("start_box_m: [16.0, 16.0]", "start_box_m: [400.0, 400.0]")
                    .replace("min_start_separation_m: 5.0", "min_start_separation_m: 150.0\n  start_connected_within_m: 10.0")
                    .replace("shape: tests/data/triangle.yaml",
                             f"shape: {Path(__file__).resolve().parents[1] / 'data' / 'triangle.yaml'}"))
    with pytest.raises(ScenarioError, match="start_connected_within_m"):
        load_scenario(str(path))


def test_a_scenario_key_given_twice_is_refused(tmp_path):
    text = (Path(__file__).parents[2] / "hil_sim" / "scenarios" / "line.yaml").read_text() + "duration_s: 10\n"
    path = tmp_path / "twice.yaml"
    path.write_text(text)
    with pytest.raises(ScenarioError, match="key 'duration_s' is given twice"):
        load_scenario(path)
