"""The fault scenarios end to end (`scarab swarm NAME`), each checked on its own numbers."""
import pytest
from swarm_runs import assert_converged, run_swarm

pytestmark = pytest.mark.timeout(900)


def test_link_loss_stops_the_pods_within_the_failsafe_time_and_resumes(tmp_path):
    metrics = run_swarm("link-loss", tmp_path, 20550, "--no-plots")
    assert_converged(metrics)
    assert metrics["failsafe_time_s"] == 1.0
    assert 0 < metrics["thrust_zero_after_loss_s"] <= 1.1 and metrics["thrust_stopped_in_time"]
    assert metrics["resumed"] is True
    (drop,) = metrics["faults"]
    # longer than FS_GCS_TIMEOUT + FS_TIMEOUT: the GCS failsafe held it too
    assert drop["hold_after_loss_s"] is not None and 6.5 <= drop["hold_after_loss_s"] <= 6.7
    assert drop["resumed_after_s"] < 3.0
