"""The fault figures: link loss from a run log's samples, a lost fix from a boat's own events."""
import json

from hil_sim.faults import Fault
from hil_sim.metrics_faults import failsafe_times_s, fault_figures, link_drop_figures
from hil_sim.scenario import load_scenario


def _samples(stop_at_s, hold_at_s, back_at_s):
    out = []
    for step in range(0, 400):
        t = round(step * 0.1, 3)
        moving = t < stop_at_s or t >= back_at_s
        mode = "HOLD" if hold_at_s <= t < back_at_s else "MANUAL"
        out.append({"t": t, "thrusters": [0.5, 0.4] if moving else [0.0, 0.0], "mode": mode, "armed": True,
                    "attached": not (20.0 <= t < back_at_s)})
    return out


def test_link_drop_figures_time_the_stop_the_hold_and_the_return():
    spec = load_scenario("link-loss").boats[2]
    fault = Fault("link_drop", 3, 20.0, 28.0)
    figures = link_drop_figures(fault, _samples(21.0, 26.6, 29.0), spec, "steer_throttle", 0.1)
    assert figures["failsafe_time_s"] == 1.0 and figures["failsafe_hold_time_s"] == 6.5
    assert figures["thrust_zero_after_loss_s"] == 1.0 and figures["thrust_stopped_in_time"]
    assert figures["hold_after_loss_s"] == 6.6
    assert figures["resumed"] and figures["resumed_after_s"] == 1.0
    late = link_drop_figures(fault, _samples(22.0, 26.6, 29.0), spec, "steer_throttle", 0.1)
    assert late["thrust_zero_after_loss_s"] == 2.0 and not late["thrust_stopped_in_time"]
    never = link_drop_figures(fault, _samples(21.0, 26.6, 99.0), spec, "steer_throttle", 0.1)
    assert not never["resumed"] and never["resumed_after_s"] is None


def test_the_failsafe_times_are_the_bays_parameters():
    spec = load_scenario("link-loss").boats[0]
    assert failsafe_times_s(spec, "steer_throttle") == (1.0, 6.5)
    assert failsafe_times_s(spec, "guided") == (3.0, 6.5)


def _event(t_s, name):
    return {"type": "event", "event": name, "t_s": t_s}


def _write_events(path, events, tail=""):
    path.write_text("".join(json.dumps(e, separators=(",", ":")) + "\n" for e in events) + tail)


def test_a_dock_boats_lost_fix_is_timed_from_its_own_log(tmp_path):
    scenario = load_scenario("dock-gps-loss")
    (fault,) = scenario.faults
    start = fault.start_s
    events = [_event(3.0, "in_control"), _event(start + 1.0, "position_coasting"),
              _event(start + 8.2, "position_uncertain_hold"), _event(fault.end_s + 0.1, "position_regained"),
              _event(fault.end_s + 0.2, "dock_resumed"), _event(fault.end_s + 150.0, "mission_complete")]
    _write_events(tmp_path / "boat-1.jsonl", events, '{"type":"eve')      # and a torn last line
    figures = fault_figures(scenario, [], tmp_path)
    assert figures["time_to_react_s"] == 1.0 and figures["faults"][0]["reaction"] == "position_coasting"
    assert figures["time_to_recover_s"] == round(fault.end_s - start + 0.1, 3)
    assert figures["time_to_hold_s"] == 8.2
    assert figures["time_to_resume_s"] == round(fault.end_s - start + 0.2, 3)
    assert figures["docked"] is True
    # stopped and never driven on, nor docked
    _write_events(tmp_path / "boat-1.jsonl", events[:3])
    figures = fault_figures(scenario, [], tmp_path)
    assert figures["time_to_hold_s"] == 8.2 and figures["time_to_resume_s"] is None
    assert figures["time_to_recover_s"] is None and figures["docked"] is False


def test_a_waypoint_boats_lost_fix_has_no_dock_figures(tmp_path):
    scenario = load_scenario("gps-loss")
    events = [_event(40.6, "position_coasting"), _event(60.1, "position_regained")]
    _write_events(tmp_path / "boat-1.jsonl", events)
    figures = fault_figures(scenario, [], tmp_path)
    assert figures["time_to_react_s"] == 0.6 and figures["time_to_recover_s"] == 20.1
    assert "docked" not in figures and "time_to_hold_s" not in figures
