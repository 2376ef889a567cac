"""Scenario `spares` end to end (`scarab swarm spares`): eight bays for the 2x3 raft,
bays 3 and 6 disabled mid-run; the spares take their places and the raft completes,
checked on its own numbers (docs/formation.md "Spares")."""
import pytest
from swarm_runs import assert_converged, run_swarm

pytestmark = pytest.mark.timeout(1200)


def _stopped_as_the_fault_says(metrics):
    assert [d["bay"] for d in metrics["disabled"]] == [3, 6]
    assert [d["boat"] for d in metrics["boats_disabled"]] == [3, 6]    # processes killed, not restarted
    for bay in metrics["disabled"]:
        # the autopilot's own failsafe stopped the pods: RC override timeout plus a control period
        assert 0 < bay["thrust_zero_after_disable_s"] <= bay["failsafe_time_s"] + 0.1 + 1e-9


@pytest.mark.slow
def test_with_rf_the_spares_complete_the_raft_with_two_of_eight_bays_disabled(tmp_path):
    # slow: the bus carries the notices in wall time, so the sim time at which they
    # land (and the run after them) depends on the machine's load
    metrics = run_swarm("spares", tmp_path, 21150, "--no-plots", "--rf", timeout_s=1100)
    assert_converged(metrics)                     # e_f on the six places, filled by the bays in them
    _stopped_as_the_fault_says(metrics)
    for bay in metrics["disabled"]:
        assert bay["declared_by"] >= 1 and 0 < bay["swap_s"] < 60
    assert metrics["spares_used"] == [{"spare": 7, "place": 3}, {"spare": 8, "place": 6}]
    assert metrics["declared"] == [3, 6] and metrics["false_alarm_count"] == 0
    assert metrics["refilled_s"] is not None
    assert metrics["live_min_separation_m"] > 0                   # no live boat touched a hull


@pytest.mark.slow
def test_without_rf_the_neighbours_of_a_disabled_bay_declare_it_on_their_own(tmp_path):
    # to 160 s: the first disabled bay declared by the boats beside it, each on its own
    metrics = run_swarm("spares", tmp_path, 21250, "--no-plots", "--duration", "160", timeout_s=1100)
    _stopped_as_the_fault_says(metrics)
    first = metrics["disabled"][0]
    assert first["declared_by"] >= 2 and 120 < first["declared_first_s"] < 150
    # without the bus the run is a function of its seed: no records are left for a stopped boat
    assert metrics["lockstep_timeouts"] == 0 and metrics["unconfirmed_sends"] == 0
