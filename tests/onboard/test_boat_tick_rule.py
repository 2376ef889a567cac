"""Which telemetry a control tick waits for (onboard/clock.py BoundaryInputs): the
mission's required inputs, narrowed to those that arrive on control boundaries,
so that a burst torn by the scheduler cannot change which ATTITUDE a tick uses."""
from __future__ import annotations

from onboard.clock import BoundaryInputs, ControlTicker, oldest_stamp_ms
from onboard.mission.registry import mission_class

FORMATION = mission_class("formation").steering_telemetry

P = 100


def test_the_missions_declare_what_they_need():
    assert FORMATION == ("ATTITUDE",)             # no GPS: never LOCAL_POSITION_NED
    assert mission_class("dock").steering_telemetry == ("ATTITUDE",)
    assert mission_class("waypoints").steering_telemetry == ("ATTITUDE", "LOCAL_POSITION_NED")


def test_oldest_stamp():
    assert oldest_stamp_ms([300, 200]) == 200
    assert oldest_stamp_ms([300, None]) is None
    assert oldest_stamp_ms([]) is None


def test_formation_ticks_on_attitude_without_any_position():
    inputs = BoundaryInputs(FORMATION, P)
    ticker = ControlTicker(P)
    inputs.observe("RAW_IMU", 1000)               # not required: ignored
    inputs.observe("ATTITUDE", 1000)
    assert ticker.poll(inputs.fresh_ms(ticker.next_ms), 1000) == 1000
    inputs.observe("LOCAL_POSITION_NED", 1100)    # would not matter either
    inputs.observe("ATTITUDE", 1100)
    assert ticker.poll(inputs.fresh_ms(ticker.next_ms), 1100) == 1100


def test_an_input_seen_on_the_last_boundary_is_waited_for_not_settled():
    inputs = BoundaryInputs(("ATTITUDE", "LOCAL_POSITION_NED"), P)
    ticker = ControlTicker(P)
    for kind in inputs.required:
        inputs.observe(kind, 1000)
    assert ticker.poll(inputs.fresh_ms(ticker.next_ms), 1000) == 1000
    # boundary 1100: both came on 1000, so both are expected; ATTITUDE comes first
    inputs.observe("ATTITUDE", 1100)
    assert inputs.expected(1100) == ("ATTITUDE", "LOCAL_POSITION_NED")
    assert ticker.poll(inputs.fresh_ms(ticker.next_ms), 1100) is None
    assert inputs.settle_s(1100) == BoundaryInputs.EXPECTED_WAIT_S     # long: it is coming
    inputs.observe("LOCAL_POSITION_NED", 1100)
    assert ticker.poll(inputs.fresh_ms(ticker.next_ms), 1100) == 1100


def test_an_input_off_the_boundaries_is_not_waited_for_once_another_is():
    """A GPS at 5 Hz stamped between boundaries: the tick must not wait for it when
    ATTITUDE is on every boundary (it uses the latest position it has)."""
    inputs = BoundaryInputs(("ATTITUDE", "LOCAL_POSITION_NED"), P)
    inputs.observe("ATTITUDE", 1000)
    inputs.observe("LOCAL_POSITION_NED", 980)
    assert inputs.expected(1100) == ("ATTITUDE",)
    inputs.observe("ATTITUDE", 1100)
    assert inputs.fresh_ms(1100) == 1100


def test_nothing_on_the_boundaries_falls_back_to_all_required_and_the_short_settle():
    """A real autopilot streams at its own phase: no stamp is a boundary multiple."""
    inputs = BoundaryInputs(("ATTITUDE", "LOCAL_POSITION_NED"), P)
    inputs.observe("ATTITUDE", 1013)
    inputs.observe("LOCAL_POSITION_NED", 1031)
    assert inputs.expected(1100) == ()
    assert inputs.fresh_ms(1100) == 1013
    assert inputs.settle_s(1100) == ControlTicker.SETTLE_S
    inputs.reset()
    assert inputs.fresh_ms(1100) is None
