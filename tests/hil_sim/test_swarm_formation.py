"""The swarm end to end: boat processes that see their neighbours only as
body-frame positions (sensor fidelity) form the paper's shapes in wind and
current, over real UDP/TCP, with no GPS use, no common heading and no messages
between boats, and with a boat killed and restarted mid-formation."""
import pytest
import yaml
from swarm_runs import assert_converged, killed_runs, run_swarm

from hil_sim.scenario import resolve_scenario_path


def _assert_plots(out):
    for picture in ("formation_error.png", "formation_snapshots.png", "track.png"):
        assert (out / picture).stat().st_size > 10_000


def test_x_forms_from_random_starts(tmp_path):
    """(raft-2x3 from its random starts is the next test's run, made harder.)"""
    metrics = run_swarm("x-5", tmp_path, 19650)
    assert metrics["shape"] == "x-5" and metrics["ended_by"] == "converged"
    assert_converged(metrics)
    _assert_plots(tmp_path)


@pytest.fixture(scope="module")
def blind_raft(tmp_path_factory):
    """raft-2x3 with GPS off on every boat, every boat's heading reference rotated by
    its own random angle and the world frame moved; boat 3 is killed at 25 s and
    started again (`--kill-boat`). One run serves the two tests below."""
    scenario = yaml.safe_load(resolve_scenario_path("raft-2x3").read_text())
    scenario["fleet"]["gps"] = False
    scenario["fleet"]["compass_offsets"] = "random"
    scenario["world_offset_ned_m"] = [5210.0, -3870.0]
    tmp = tmp_path_factory.mktemp("blind-raft")
    path = tmp / "raft-2x3-blind.yaml"
    path.write_text(yaml.safe_dump(scenario))
    out = tmp / "run"
    return out, run_swarm(path, out, 19750, "--kill-boat", "3:25")


@pytest.mark.timeout(900)
def test_no_gps_rotated_compasses_and_a_shifted_world_change_nothing(blind_raft):
    """The controller never reads a world position or another boat's state:
    the same swarm converges with GPS off on every boat, every boat's heading
    reference rotated by its own random angle, and the world frame moved."""
    out, metrics = blind_raft
    assert metrics["shape"] == "raft-2x3" and metrics["ended_by"] == "converged"
    assert_converged(metrics)
    _assert_plots(out)


@pytest.mark.timeout(900)
def test_a_formation_boat_killed_mid_formation_finds_its_place_and_the_raft_converges(blind_raft):
    """Boat 3, killed at 25 s and started again at once, finds its place from what
    it sees (it has nothing else), and its log keeps all but the last second."""
    out, metrics = blind_raft
    assert metrics["converged"] is True and metrics["e_f_final_m"] < 0.1, metrics
    assert metrics["collisions"] == 0
    before, after, _ = killed_runs(out, 3, metrics)
    assert any(r["type"] == "tick" and r["in_control"] for r in after)
    assert metrics["boats_killed"][0]["at_sim_s"] >= 25.0


def _assert_beside_the_bar(metrics, out):
    assert metrics["scenario"] == "sandbar" and metrics["ended_by"] == "converged"
    assert_converged(metrics)
    assert metrics["obstacle_contacts"] == 0
    assert metrics["min_obstacle_distance_m"] > 0.5
    ticks = [line for line in (out / "boat-1.jsonl").read_text().splitlines() if '"hazard_body_m"' in line]
    assert ticks, "boat 1 never saw the sandbar"


def test_sandbar_raft_gathered_across_the_bar_forms_on_one_side_without_touching_it(tmp_path):
    """Seed 5: three boats start north of the bar and three south, and each group
    is held at the clearance towards the others; they agree which side goes round
    (onboard/formation/hazards.py), the raft forms beside the bar and no hull
    touches the bar, the rock or another hull."""
    metrics = run_swarm("sandbar", tmp_path, 19850, "--seed", "5", "--no-plots")   # plots: the runs above
    _assert_beside_the_bar(metrics, tmp_path)


@pytest.mark.slow
def test_sandbar_raft_forms_beside_the_bar_when_every_straight_path_crosses_it(tmp_path):
    """Seed 10: all six boats' straight paths to where they gather cross the sandbar."""
    metrics = run_swarm("sandbar", tmp_path, 19950, "--seed", "10")
    _assert_beside_the_bar(metrics, tmp_path)
