"""Boat clock from autopilot time stamps, and the control tick rule."""
from __future__ import annotations

from onboard.clock import AutopilotClock, ControlTicker


def test_boat_time_is_autopilot_time_until_a_reboot():
    clock = AutopilotClock(100)
    assert clock.observe(1000) == (1000, False)
    assert clock.observe(1500) == (1500, False)
    # A small step back (another message type stamped a bit earlier) is no reboot.
    assert clock.observe(1450) == (1450, False)
    assert clock.latest_ms == 1500


def test_reboot_keeps_boat_time_monotonic_and_aligned_to_the_period():
    clock = AutopilotClock(100)
    clock.observe(600_050)
    # the autopilot restarted: its new timeline counts once confirmed, not before
    assert [clock.observe(t) for t in (2_030, 2_080, 2_130, 2_180)] == [(None, False)] * 4
    boat_ms, rebooted = clock.observe(2_230)
    assert rebooted and clock.reboots == 1
    assert boat_ms >= 600_050
    assert clock.offset_ms % 100 == 0                  # ticks stay on autopilot period multiples
    assert clock.observe(2_330)[0] == boat_ms + 100
    assert clock.observe(2_400)[1] is False


def test_replayed_packets_among_live_telemetry_never_reboot_the_clock():
    clock = AutopilotClock(100)
    live = 18_000
    for k in range(3000):
        live += 5
        assert clock.observe(live)[0] == live
        for old in (1_000 + 7 * k, 7_721_000 - k):     # a replay and a stale recording
            assert clock.observe(old) == (None, False)
    assert clock.reboots == 0 and clock.offset_ms == 0 and clock.latest_ms == live
    assert clock.rejected == 6000


def test_a_forward_dated_packet_does_not_move_time_for_good():
    clock = AutopilotClock(100)
    for t in range(1_000, 2_000, 50):
        clock.observe(t)
    assert clock.observe(1_950 + 3_600_000) == (None, False)
    for t in range(2_000, 4_000, 50):
        assert clock.observe(t) == (t, False)
    assert clock.latest_ms == 3_950 and clock.offset_ms == 0
    # a forward step within a second is believed, and the real stamps after it still are
    assert clock.observe(4_800) == (4_800, False)
    assert clock.observe(4_000) == (4_000, False)


def test_a_gap_after_a_silent_link_is_taken_once_confirmed():
    clock = AutopilotClock(100)
    clock.observe(10_000)
    stamps = [15_000 + 50 * k for k in range(6)]        # telemetry again after 5 s down
    results = [clock.observe(t) for t in stamps]
    assert results[:4] == [(None, False)] * 4
    assert results[4] == (15_200, False) and results[5] == (15_250, False)
    assert clock.offset_ms == 0 and clock.reboots == 0


def test_ticks_fire_once_per_period_when_inputs_for_the_boundary_are_in():
    t = ControlTicker(100)
    assert t.poll(fresh_ms=None, latest_ms=None) is None
    assert t.poll(fresh_ms=1000, latest_ms=1000) == 1000
    assert t.poll(fresh_ms=1050, latest_ms=1050) is None
    # attitude at 1100 arrived but position still at 1050: wait for it
    assert t.poll(fresh_ms=1050, latest_ms=1100) is None
    assert t.crossed(1100)
    assert t.poll(fresh_ms=1100, latest_ms=1100) == 1100
    assert t.poll(fresh_ms=1100, latest_ms=1120) is None
    assert not t.crossed(1120)


def test_forced_tick_when_required_inputs_do_not_come():
    t = ControlTicker(100)
    assert t.poll(1000, 1000) == 1000
    # position stopped at 1000; other messages keep time moving
    assert t.poll(1000, 1080) is None and not t.crossed(1080)
    assert t.poll(1000, 1100) is None and t.crossed(1100)
    assert t.force(1100) == 1100
    assert t.force(1150) is None
    assert t.force(1240) == 1200


def test_a_time_jump_gives_one_tick_for_the_latest_boundary():
    t = ControlTicker(100)
    assert t.poll(1000, 1000) == 1000
    assert t.poll(5030, 5030) == 5000
    assert t.skipped == 39
    assert t.poll(5100, 5100) == 5100


def test_first_tick_waits_for_the_next_boundary():
    t = ControlTicker(100)
    assert t.poll(1230, 1230) is None          # next boundary is 1300
    assert not t.crossed(1290)
    assert t.poll(1300, 1300) == 1300
