"""The campaign file: seeds, groups, overrides, and one-line errors naming the key."""
from pathlib import Path

import pytest

from hil_sim.campaign.results import judge, percentile
from hil_sim.campaign.spec import CampaignSpecError, load_campaign, parse_seeds

DATA = Path(__file__).resolve().parents[2] / "data"


def write(tmp_path, text):
    path = tmp_path / "c.yaml"
    path.write_text(text)
    return path


def test_seeds_as_a_range_a_single_seed_or_a_list():
    assert parse_seeds("1-5") == (1, 2, 3, 4, 5)
    assert parse_seeds("7") == (7,)
    assert parse_seeds(3) == (3,)
    assert parse_seeds([5, 1, 9]) == (5, 1, 9)


@pytest.mark.parametrize("bad", ["5-1", "a-b", [1, 1], [], True, [1.5], "-3"])
def test_bad_seeds_are_refused(bad):
    with pytest.raises(ValueError):
        parse_seeds(bad)


def test_the_suite_campaign_expands_to_its_runs(tmp_path):
    spec = load_campaign(DATA / "campaigns" / "small.yaml")
    tasks = spec.tasks(tmp_path)
    assert [t.run_id for t in tasks] == ["triangle/seed-1", "triangle/seed-2", "line/seed-1", "line/seed-2"]
    assert Path(tasks[0].scenario) == (DATA / "formation-triangle.yaml").resolve()   # next to the file
    assert tasks[2].scenario == "line"                                                # a packaged name
    assert tasks[3].overrides["environment"] == {"wind_speed_mps": 6.0}
    assert tasks[0].run_dir == str(tmp_path / "runs" / "triangle" / "seed-1")


@pytest.mark.parametrize("text,message", [
    ("groups: []", "groups: expected a non-empty list"),
    ("groups: [{name: a, scenario: line}]", "groups[0].seeds: missing"),
    ("groups: [{name: a, scenario: line, seeds: 1-2, fidelty: camera}]", "groups[0].fidelty: unknown key"),
    ("groups: [{name: a, scenario: line, seeds: 1-2, fidelity: lidar}]", "expected one of sensor, camera"),
    ("groups: [{name: a, scenario: line, seeds: 2-1}]", "groups[0].seeds: range '2-1' ends before"),
    ("groups: [{name: a, scenario: line, seeds: 1, time_limit_s: 0}]", "groups[0].time_limit_s: expected a number > 0"),
    ("groups: [{name: a, scenario: line, seeds: 1}, {name: a, scenario: line, seeds: 2}]", "'a' is used twice"),
    ("groups: [{name: 'a b', scenario: line, seeds: 1}]", "groups[0].name"),
    ("grups: []", "grups: unknown key"),
])
def test_a_bad_campaign_file_names_the_key(tmp_path, text, message):
    path = write(tmp_path, text)
    with pytest.raises(CampaignSpecError) as caught:
        load_campaign(path)
    assert str(path) in str(caught.value) and message in str(caught.value)
    assert "\n" not in str(caught.value)


@pytest.mark.parametrize("content,message", [
    (None, "no such file"),
    ("name: caf\xe9\n".encode("latin-1"), "not UTF-8"),
    (b"groups: [unclosed\n", "not valid YAML"),
])
def test_a_campaign_file_that_cannot_be_read_is_one_line(tmp_path, content, message):
    path = tmp_path / "c.yaml"
    if content is not None:
        path.write_bytes(content)
    with pytest.raises(CampaignSpecError) as caught:
        load_campaign(path)
    assert str(path) in str(caught.value) and message in str(caught.value)
    assert "\n" not in str(caught.value)


FORMED = {"status": "ok", "converged": True, "ended_by": "converged", "e_t_s": 80.0, "e_f_final_m": 0.05,
          "min_separation_m": 0.3, "collisions": 0, "sim_time_s": 100.0}


def test_a_row_passes_only_formed_held_without_contact_and_in_time():
    assert judge(FORMED, None) == (True, "formed at 80.0 s, smallest hull gap 0.3 m")
    assert judge(FORMED, 120.0)[0]
    assert judge(FORMED, 60.0) == (False, "formed late: e_t 80.0 s > 60 s")
    assert judge(FORMED | {"collisions": 1, "min_separation_m": -0.1}, None)[1].startswith("contact: 1 collision")
    assert judge(FORMED | {"min_separation_m": 0.0}, None)[1].startswith("contact")
    assert judge(FORMED | {"obstacle_contacts": 1, "min_obstacle_distance_m": -0.2}, None)[1].startswith("aground: 1")
    assert judge(FORMED | {"obstacle_contacts": 0, "min_obstacle_distance_m": 0.5}, None)[0]
    assert judge(FORMED | {"ended_by": "duration"}, None)[1].startswith("formed at 80.0 s but did not hold")
    assert judge(FORMED | {"converged": False, "e_t_s": None}, None)[1].startswith("did not form")
    assert judge({"status": "timeout", "reason": "killed"}, None) == (False, "killed")
    assert judge({"status": "ok", "completed": True}, None) == (True, "completed")


def test_percentile_interpolates():
    assert percentile([], 50) is None
    assert percentile([1.0, 2.0, 3.0, 4.0], 50) == 2.5
    assert percentile([3.0, 1.0, 2.0], 100) == 3.0


def test_runs_are_handed_out_group_by_group_in_turn(tmp_path):
    from hil_sim.campaign.command import interleaved
    path = write(tmp_path, "groups:\n  - {name: a, scenario: line, seeds: 1-3}\n  - {name: b, scenario: line, seeds: [7]}\n")
    order = [t.run_id for t in interleaved(load_campaign(path).tasks(tmp_path))]
    assert order == ["a/seed-1", "b/seed-7", "a/seed-2", "a/seed-3"]


def test_a_row_whose_run_broke_lockstep_says_so():
    from hil_sim.campaign.run_task import run_row
    from hil_sim.campaign.spec import RunTask
    task = RunTask(group="cam", scenario="raft-2x3", seed=4, fidelity="camera", overrides={}, time_limit_s=60.0,
                   e_t_limit_s=None, run_dir="/nowhere", keep_run_folder=False, workdir="/")
    metrics = {"converged": True, "ended_by": "converged", "e_t_s": 50.0, "e_f_final_m": 0.05,
               "min_separation_m": 0.3, "collisions": 0, "lockstep_timeouts": 6, "unconfirmed_sends": 0}
    row = run_row(task, "ok", "", metrics, run_wall_s=1.0, port_base=20000, attempt=1)
    assert row["passed"] and row["lockstep_kept"] is False
    assert row["reason"].endswith("lockstep broken (6 timeouts, 0 unconfirmed sends): not a function of its seed")
    kept = run_row(task, "ok", "", metrics | {"lockstep_timeouts": 0}, run_wall_s=1.0, port_base=20000, attempt=1)
    assert kept["lockstep_kept"] is True and "lockstep" not in kept["reason"]


def test_a_summary_written_mid_campaign_counts_the_invocation_under_way(tmp_path):
    from hil_sim.campaign.command import write_results
    from hil_sim.campaign.results import append_row
    spec = load_campaign(write(tmp_path, "groups:\n  - {name: a, scenario: line, seeds: 1-4}\n"))
    out = tmp_path / "out"
    out.mkdir()
    for seed in (1, 2):
        append_row(out, {"group": "a", "scenario": "line", "seed": seed, "fidelity": "sensor", "status": "ok",
                         "passed": True, "reason": "completed", "run_dir": None})
    summary = write_results(spec, spec.tasks(tmp_path), out, {"wall_s": 1800.0, "runs": 2, "workers": 1}).read_text()
    assert "2 of 4 runs done" in summary and "Throughput: 4.0 runs per hour on 1 worker(s)" in summary


def test_the_summary_tabulates_the_spares_figures_of_a_group_that_has_them(tmp_path):
    from hil_sim.campaign.summary import summary_text
    spec = load_campaign(write(tmp_path, "groups:\n  - {name: sp, scenario: spares, seeds: 1-3}\n"
                                         "  - {name: ln, scenario: line, seeds: 1}\n"))
    rows = [{"seed": 1, "status": "ok", "passed": True, "refilled_s": 60.0, "false_alarm_count": 0,
             "declare_s_max": 20.0, "swap_s_max": 25.0, "min_separation_m": 0.3},
            {"seed": 2, "status": "ok", "passed": True, "refilled_s": 80.0, "false_alarm_count": 1,
             "declare_s_max": 30.0, "swap_s_max": 40.0, "min_separation_m": 0.2},
            {"seed": 3, "status": "ok", "passed": False, "refilled_s": None, "false_alarm_count": 2,
             "declare_s_max": None, "swap_s_max": None, "min_separation_m": -0.05,
             "live_min_separation_m": 0.4}]
    text = summary_text(spec, {"sp": rows, "ln": [{"seed": 1, "status": "ok", "passed": True}]}, [], [])
    row = next(line for line in text.splitlines() if line.startswith("| sp | 3/3"))
    assert row == "| sp | 3/3 | 2 | 1 | 2 (3) | 25.0 / 30.0 | 32.5 / 40.0 | 70.0 / 80.0 | -0.050 | 0.400 |"
    assert not any(line.startswith("| ln | 1/1 |") for line in text.splitlines())   # no spares figures


def test_a_group_scenario_with_a_key_given_twice_is_refused_before_any_run(tmp_path):
    # with overrides the scenario is merged and written again: read plainly, only
    # the second duration_s would reach the run
    from hil_sim.campaign.command import first_bad_group
    scenario = tmp_path / "twice.yaml"
    scenario.write_text((DATA.parent.parent / "hil_sim" / "scenarios" / "line.yaml").read_text()
                        + "duration_s: 5\n")
    line = scenario.read_text().count("\n")
    path = write(tmp_path, f"groups:\n  - {{name: a, scenario: {scenario}, seeds: [1],\n"
                           "      overrides: {environment: {wind_speed_mps: 2.0}}}\n")
    spec = load_campaign(path)
    message = first_bad_group(spec, spec.tasks(tmp_path), tmp_path)
    assert message == f"group a: {scenario}: line {line}, column 1: not valid YAML (key 'duration_s' is given twice)"
