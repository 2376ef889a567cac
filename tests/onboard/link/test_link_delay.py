"""What the autopilot client knows of its link's delay (onboard/link/link_delay.py)."""
from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.config import AutopilotConfig
from onboard.link.link_delay import LinkDelay


def _delay(**cfg):
    events = []
    cfg = AutopilotConfig(url="udpin:127.0.0.1:14550", system_id=1, **cfg)
    delay = LinkDelay(cfg, lambda name, text, **fields: events.append((name, fields)), text_keep_s=10.0)
    return delay, events


def _answer(delay, ts1, now_ms):
    delay.now_ms = now_ms
    delay.on_timesync(mavlink2.MAVLink_timesync_message(7, ts1))


def test_requests_go_out_every_period_of_boat_time_and_none_with_period_zero():
    delay, _ = _delay(timesync_period_s=1.0)
    due = [t / 10 for t in range(0, 35) if delay.request_due(t / 10)]
    assert due == [0.0, 1.0, 2.0, 3.0]
    delay.on_reboot()
    assert delay.request_due(3.2)                      # a rebooted autopilot is asked at once
    off, _ = _delay(timesync_period_s=0.0)
    assert not any(off.request_due(t / 10) for t in range(30))


def test_a_long_round_trip_is_reported_once_and_its_end_once():
    delay, events = _delay(reclaim_round_trip_s=1.0)
    _answer(delay, delay.round_trip.request(0), 200)
    slow = delay.round_trip.request(1000)
    delay.now_ms = 2500                                # waited 1.5 s: at least that
    delay.after_requests()
    assert events == []                                # only watched once found long by an answer
    _answer(delay, slow, 2600)
    delay.after_requests()
    assert [name for name, _ in events] == ["round_trip_long"] and events[0][1]["round_trip_s"] == 1.6
    _answer(delay, delay.round_trip.request(3000), 3100)
    delay.after_requests()
    assert [name for name, _ in events] == ["round_trip_long", "round_trip_normal"]


def test_a_mode_change_is_held_as_the_failsafe_s_only_when_it_said_so_on_a_measured_link():
    delay, events = _delay()
    delay.now_ms = 5000
    assert not delay.hold_failsafe(0.0, "HOLD", True)  # nothing said, nothing measured
    delay.heard_text("Radio Failsafe", 1.0)
    assert not delay.hold_failsafe(1.0, "HOLD", True)  # said, but no round trip known
    _answer(delay, delay.round_trip.request(5000), 5100)
    assert not delay.hold_failsafe(20.0, "HOLD", True)  # said too long ago
    delay.heard_heartbeat(critical=True)
    assert delay.hold_failsafe(20.0, "HOLD", True) and delay.hold is not None
    assert events[-1][0] == "failsafe_hold" and events[-1][1]["mode"] == "HOLD"
