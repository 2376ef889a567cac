"""The fault scenarios end to end (`scarab swarm NAME`), each checked on its own numbers."""
import json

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


def test_thruster_fail_is_noticed_evened_out_and_the_line_finished(tmp_path):
    metrics = run_swarm("thruster-fail", tmp_path, 20650, "--no-plots")
    assert metrics["ended_by"] == "mission_complete"
    (fault,) = metrics["faults"]
    assert fault["reaction"] == "thruster_weak"
    assert 0 < metrics["time_to_react_s"] < 40 and metrics["time_to_recover_s"] > metrics["time_to_react_s"]
    assert metrics["cross_track_max_m"] < 2.0


def test_a_dead_pod_is_told_from_a_weak_one_and_the_boat_stops(tmp_path):
    metrics = run_swarm("thruster-fail", tmp_path, 20750, "--no-plots", "--duration", "90",
                        "--fault", "thruster:1:30::pod=2,mode=dead")
    dead = [f for f in metrics["faults"] if f["mode"] == "dead"]
    # a cross wind holds the one-pod boat on course, so its reading says weak; evened
    # out it makes no way, and that is what says dead
    assert dead and dead[0]["reaction"] in ("thruster_weak", "thruster_dead")
    assert dead[0]["time_to_recover_s"] is None and dead[0]["time_to_dead_s"] is not None


def test_gps_loss_coasts_slows_holds_and_takes_the_line_up_again(tmp_path):
    metrics = run_swarm("gps-loss", tmp_path, 20850, "--no-plots")
    assert metrics["ended_by"] == "mission_complete"
    (fault,) = metrics["faults"]
    assert fault["reaction"] == "position_coasting"
    assert metrics["time_to_react_s"] <= 1.0                 # coast after 0.5 s without a fix
    assert 20.0 <= metrics["time_to_recover_s"] <= 21.0      # the fix returns at 20 s
    events = (tmp_path / "boat-1.jsonl").read_text()
    assert '"event":"position_uncertain_hold"' in events
    # neutral commands through the 20 s drifted the boat 7.7 m off the line (seed 1)
    assert metrics["cross_track_max_m"] < 5.0


@pytest.mark.slow
@pytest.mark.timeout(1800)
def test_the_dock_loses_gps_mid_approach_coasts_stops_past_its_bound_and_docks(tmp_path):
    # ~190 s of camera fidelity: slow; the default suite has the watch, the
    # coasting EKF and the figures as pure tests
    import json
    metrics = run_swarm("dock-gps-loss", tmp_path, 22850, "--no-plots", timeout_s=1700)
    assert metrics["ended_by"] == "station_held" and metrics["docked"] is True
    (fault,) = metrics["faults"]
    assert fault["reaction"] == "position_coasting"
    assert metrics["time_to_react_s"] <= 1.5                 # five missed fixes at 5 Hz
    assert 3.0 < metrics["time_to_hold_s"] < 30.0            # stopped while the fix was still lost
    assert 30.0 <= metrics["time_to_recover_s"] <= 31.0      # the fix returns at 30 s
    assert metrics["time_to_recover_s"] <= metrics["time_to_resume_s"] <= metrics["time_to_recover_s"] + 1.0
    assert metrics["hold_rms_m"] < 0.3
    ticks = [json.loads(line) for line in (tmp_path / "boat-1.jsonl").read_text().splitlines()
             if '"type":"tick"' in line]
    lost = [t for t in ticks if t.get("ready") and fault["start_s"] + 1.5 <= t["t_s"] < fault["end_s"]]
    sigmas = [t["est_sigma_m"] for t in lost]
    assert all(b >= a for a, b in zip(sigmas, sigmas[1:])) and sigmas[-1] > 2.0   # grew all the while
    assert {t["phase"] for t in lost if t["est_sigma_m"] > 2.0} == {"reacquire"}
    assert all(t["speed_cmd_mps"] == 0.0 for t in lost if t["phase"] == "reacquire")


def test_camera_blackout_slows_holds_and_rejoins(tmp_path):
    metrics = run_swarm("camera-blackout", tmp_path, 20950, "--no-plots")
    assert_converged(metrics)
    (fault,) = metrics["faults"]
    assert fault["reaction"] == "sight_lost"
    assert metrics["time_to_react_s"] <= 2.0                 # perception max age + slow_after_s
    assert 10.0 <= metrics["time_to_recover_s"] <= 11.0      # the cameras see again at 10 s


def test_the_raft_forms_through_a_fog_bank(tmp_path):
    metrics = run_swarm("fog", tmp_path, 21050, "--no-plots")
    assert_converged(metrics)
    assert len(metrics["faults"]) == 6 and metrics["reacted"] >= 1
    assert metrics["time_to_react_s"] <= 2.0
    assert metrics["time_to_recover_s"] is not None and metrics["time_to_recover_s"] < 40.0


def _steps_and_events(out):
    steps = [json.loads(line) for line in (out / "sim.jsonl").read_text().splitlines() if line.startswith('{"t":')]
    events = [json.loads(line)["event"] for line in (out / "boat-1.jsonl").read_text().splitlines()
              if '"type":"event"' in line]
    return steps, events


def test_a_link_delay_within_the_timeouts_is_not_taken_for_a_loss(tmp_path):
    # 300 ms each way: the boat's commands reach its autopilot 0.6 s after the
    # telemetry they answer, inside RC_OVERRIDE_TIME (1 s)
    metrics = run_swarm("line", tmp_path, 21150, "--no-plots", "--duration", "35",
                        "--fault", "link_delay:1:10:25:delay_ms=300")
    assert metrics["lockstep_timeouts"] == 0
    steps, events = _steps_and_events(tmp_path)
    delayed = [s for s in steps if 10.0 <= s["t"] < 25.0]
    assert all(s["mode"] == "MANUAL" and s["armed"] for s in steps if s["t"] >= 2.0)
    assert all(max(map(abs, s["thrusters"])) > 0.2 for s in delayed)       # it drove all through
    assert not {"link_lost", "control_taken_over", "stamp_rejected"} & set(events)


def test_a_failsafe_hold_on_a_delayed_link_is_told_from_a_takeover_and_the_boat_finishes(tmp_path):
    # 4 s each way from 10 s to 30 s: at its start nothing reaches the autopilot for
    # 8 s (its commands answer telemetry that is 4 s on its way); RC_OVERRIDE_TIME
    # stops the pods after 1 s, FS_GCS_TIMEOUT + FS_TIMEOUT (6.5 s) takes HOLD. The
    # boat measures the round trip (TIMESYNC) over 6.5 s, waits for the link to be
    # quick again after the delay, takes MANUAL back and finishes the line.
    metrics = run_swarm("line", tmp_path, 21250, "--no-plots",
                        "--fault", "link_delay:1:10:30:delay_ms=4000")
    assert metrics["lockstep_timeouts"] == 0 and metrics["ended_by"] == "mission_complete"
    steps, events = _steps_and_events(tmp_path)
    stopped = next(s["t"] for s in steps if s["t"] >= 10.0 and s["thrusters"] == [0.0, 0.0])
    held = next(s["t"] for s in steps if s["mode"] == "HOLD")
    assert 10.9 <= stopped <= 11.2 and 16.4 <= held <= 16.7
    assert not {"control_taken_over", "link_lost"} & set(events)
    said = [e for e in events if e.startswith("failsafe_")]
    assert said == ["failsafe_hold", "failsafe_delayed_link", "failsafe_reclaim"]
    records = [json.loads(line) for line in (tmp_path / "boat-1.jsonl").read_text().splitlines()]
    at = {r["event"]: r for r in records if r.get("type") == "event"}
    assert at["failsafe_delayed_link"]["round_trip_s"] > 6.5
    assert 30.0 <= at["failsafe_reclaim"]["t_s"] <= 45.0 and at["failsafe_reclaim"]["round_trip_s"] < 1.0
    back = next(s["t"] for s in steps if s["t"] > held and s["mode"] == "MANUAL")
    assert back - at["failsafe_reclaim"]["t_s"] < 1.0
