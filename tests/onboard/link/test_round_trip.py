"""The TIMESYNC round-trip estimator and the failsafe-HOLD verdict, pure."""
from onboard.link.failsafe_hold import FailsafeHold, says_link_failsafe
from onboard.link.round_trip import NS_PER_MS, RoundTrip


def test_a_round_trip_is_the_time_from_the_request_to_its_answer():
    rt = RoundTrip()
    assert rt.latest_s is None and rt.bound_s(0) is None
    ts1 = rt.request(1000)
    assert ts1 == 1000 * NS_PER_MS
    assert rt.answer(ts1, 0, 1200) is None              # tc1 = 0 is a request, not an answer
    assert rt.bound_s(1300) == 0.3                     # still waiting: at least 0.3 s
    assert rt.answer(ts1, 5_000_000_123, 1800) == 0.8
    assert rt.latest_s == 0.8 and rt.bound_s(1900) == 0.8
    assert rt.answer(ts1, 5_000_000_123, 1900) is None  # answered once only
    assert rt.answer(123, 5, 1900) is None             # not a request of ours


def test_an_unanswered_request_bounds_the_round_trip_until_a_later_one_is_answered():
    rt = RoundTrip()
    rt.answer(rt.request(0), 1, 100)
    lost = rt.request(1000)                            # never answered (dropped)
    assert rt.bound_s(4000) == 3.0 and rt.peak_since_s(0, 4000) == 3.0
    later = rt.request(4000)
    assert rt.answer(later, 1, 4200) == 0.2
    # the lost request no longer counts: the link is quick again
    assert rt.bound_s(4300) == 0.2 and rt.waiting_s(4300) == 0.0
    assert rt.answer(lost, 1, 4400) is None
    assert rt.peak_since_s(4100, 4300) == 0.2 and rt.peak_since_s(5000, 5000) is None
    rt.reset()
    assert rt.latest_s is None and rt.bound_s(5000) is None


def test_failsafe_texts_of_the_link_and_not_others():
    assert says_link_failsafe("GCS Failsafe") and says_link_failsafe(" Radio Failsafe ")
    assert not says_link_failsafe("GCS Failsafe Cleared") and not says_link_failsafe("EKF failsafe!")


def _requests(rt, from_ms, to_ms, answer_after_ms=None):
    """One request a second; answered answer_after_ms later (None: never)."""
    for t in range(from_ms, to_ms, 1000):
        ts1 = rt.request(t)
        if answer_after_ms is not None:
            rt.answer(ts1, 1, t + answer_after_ms)


def test_a_failsafe_on_a_slow_link_is_the_links_doing_and_is_reclaimed_once_it_is_quick():
    rt = RoundTrip()
    _requests(rt, 0, 10_000, answer_after_ms=0)
    _requests(rt, 10_000, 17_000)                      # from 10 s the link takes 8 s a round trip
    hold = FailsafeHold(seen_ms=16_500, failsafe_s=6.5, reclaim_below_s=1.0)
    assert hold.update(rt, 16_500) is None             # 6.5 s waited: not over it yet
    assert hold.update(rt, 16_600) == "delayed" and hold.peak_s == 6.6
    assert hold.update(rt, 17_000) is None
    rt.answer(10_000 * NS_PER_MS, 1, 18_000)           # 8 s
    assert hold.update(rt, 18_000) is None and hold.peak_s == 8.0
    ts1 = rt.request(30_000)
    rt.answer(ts1, 1, 30_100)                          # quick again
    assert hold.update(rt, 30_100) == "reclaim"


def test_a_failsafe_on_a_quick_link_is_left_as_a_takeover():
    rt = RoundTrip()
    _requests(rt, 0, 16_000, answer_after_ms=100)
    hold = FailsafeHold(seen_ms=16_500, failsafe_s=6.5, reclaim_below_s=1.0)
    assert hold.update(rt, 16_500) is None             # nothing yet measured after it
    rt.answer(rt.request(17_000), 1, 17_100)
    assert hold.update(rt, 17_100) == "takeover" and not hold.delayed


def test_a_reclaim_bound_not_under_the_failsafe_time_is_refused_by_name():
    import pytest

    from onboard.config import config_from_mapping
    from onboard.config_reader import ConfigError
    with pytest.raises(ConfigError, match=r"autopilot.reclaim_round_trip_s: expected a number < link_failsafe_s"):
        config_from_mapping({"boat_id": 1, "autopilot": {"reclaim_round_trip_s": 7},
                             "mission": {"waypoints_ned_m": [[0, 0], [10, 0]]}}, "t")
