"""The link-loss figures from a run log's samples."""
from hil_sim.faults import Fault
from hil_sim.metrics_faults import failsafe_times_s, link_drop_figures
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
