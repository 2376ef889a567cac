"""The pod monitor: a weak pod read from the steering bias that holds course, a dead
one from turning against the steering, and the pods evened out."""
import pytest

from onboard.control.thrust import thruster_force
from onboard.control.thruster_health import (ThrusterHealthConfig, ThrusterHealthMonitor, compensate,
                                             weak_pod_share)

ON = ThrusterHealthConfig(enabled=True)


@pytest.mark.parametrize("share", [0.25, 0.4, 0.6])
def test_the_bias_that_balances_the_pods_gives_the_weak_pods_share(share):
    # the steering s that balances el*(t+s)^2 = er*(t-s)^2 with el = 1, er = share
    t = 0.6
    ratio = share ** 0.5
    s = t * (ratio - 1.0) / (ratio + 1.0)
    pod, found = weak_pod_share(s, t, 2.0)
    assert pod == 2 and found == pytest.approx(share)
    assert weak_pod_share(-s, t, 2.0) == (1, pytest.approx(share))


def test_evened_out_pods_give_equal_thrust_and_stay_in_range():
    s, t = compensate(-0.1, 0.9, (1.0, 0.4), 2.0)
    left, right = t + s, t - s
    assert thruster_force(left, 2.0, 0.76) == pytest.approx(0.4 * thruster_force(0.8, 2.0, 0.76))
    assert right == pytest.approx(1.0) and abs(s) + abs(t) <= 1.0 + 1e-12
    assert compensate(0.2, 0.5, (1.0, 1.0), 2.0) == pytest.approx((0.2, 0.5))


def drive(monitor, seconds, steering, throttle=0.8, error=0.0, yaw_rate=0.0):
    events = []
    for _ in range(int(round(seconds / 0.1))):
        events += monitor.update(steering, throttle, error, yaw_rate, 0.1)
    return [e[0] for e in events]


def held_bias(monitor, true_shares, throttle, yaw_moment):
    """The steady steering with which the heading loop holds course: the pods' thrusts
    (as the monitor evens them out, times what they really give) balance the yaw of
    the wind and the hull (`yaw_moment`, in the thrust of one pod at full command)."""
    low, high = -throttle, throttle
    for _ in range(60):
        mid = 0.5 * (low + high)
        steering, sent_throttle = compensate(mid, throttle, monitor.health.shares, 2.0)
        left, right = sent_throttle + steering, sent_throttle - steering
        yaw = true_shares[0] * left * abs(left) - true_shares[1] * right * abs(right) - yaw_moment
        low, high = (low, mid) if yaw > 0 else (mid, high)
    return 0.5 * (low + high)


def drive_held(monitor, seconds, true_shares, throttle=0.8, yaw_moment=0.0, speed_mps=None):
    """Ticks of a boat whose loop holds course with the bias its pods need (making
    `speed_mps` of a 1.5 m/s command, if given)."""
    events = []
    for _ in range(int(round(seconds / 0.1))):
        if monitor.health.state == "dead":
            break
        steering = held_bias(monitor, true_shares, throttle, yaw_moment)
        events += monitor.update(steering, throttle, 0.0, 0.0, 0.1, speed_mps,
                                 None if speed_mps is None else 1.5)
    return events


def test_a_steady_bias_on_course_is_a_weak_pod_and_its_fading_is_the_recovery():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    assert drive(monitor, 20, 0.05) == []                      # a cross wind's few hundredths
    events = drive_held(monitor, 30, (1.0, 0.4))
    assert [e[0] for e in events] == ["thruster_weak", "thruster_compensated"]
    assert monitor.health.state == "weak" and monitor.health.shares[1] == pytest.approx(0.4, abs=0.1)


@pytest.mark.parametrize("yaw_moment", [-0.15, -0.2])
def test_a_weak_pod_read_below_dead_share_is_evened_out_and_settles(yaw_moment):
    # a yaw the pods must also hold (wind, crab) puts the 40 % pod's reading below a quarter
    monitor = ThrusterHealthMonitor(ON, 2.0)
    events = drive_held(monitor, 40, (1.0, 0.4), yaw_moment=yaw_moment)
    names = [e[0] for e in events]
    assert names[0] == "thruster_weak" and events[0][2]["share"] < ON.dead_share
    assert names[-1] == "thruster_compensated" and "thruster_dead" not in names
    assert monitor.health.state == "weak" and monitor.health.shares[1] == ON.dead_share


def test_a_bias_left_after_evening_out_reads_the_share_again():
    # evened out at a too-high reading, the bias that remains corrects it
    monitor = ThrusterHealthMonitor(ON, 2.0)
    monitor.health.state, monitor.health.shares = "weak", (1.0, 0.6)
    events = drive_held(monitor, 20, (1.0, 0.2))
    assert [e[0] for e in events] == ["thruster_reread", "thruster_compensated"]
    assert events[0][2]["share"] == pytest.approx(0.2, abs=0.01)


def test_a_boat_held_on_course_that_makes_no_way_is_dead():
    # a cross wind can hold a one-pod boat on course; it barely moves
    monitor = ThrusterHealthMonitor(ON, 2.0)
    events = drive_held(monitor, 30, (1.0, 0.4), yaw_moment=-0.2, speed_mps=0.3)
    assert [e[0] for e in events] == ["thruster_weak", "thruster_dead"]
    making_way = ThrusterHealthMonitor(ON, 2.0)
    events = drive_held(making_way, 30, (1.0, 0.4), yaw_moment=-0.2, speed_mps=0.85)
    assert [e[0] for e in events] == ["thruster_weak", "thruster_compensated"]
    assert events[-1][2]["speed_mps"] == 0.85


def test_a_pod_that_cannot_be_evened_out_is_dead():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    names = [e[0] for e in drive_held(monitor, 30, (1.0, 0.08))]
    assert names[0] == "thruster_weak" and names[-1] == "thruster_dead"
    assert "thruster_compensated" not in names and monitor.health.state == "dead"


def test_turns_starts_and_idling_say_nothing():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    assert drive(monitor, 30, 0.6, error=0.8, yaw_rate=0.3) == []      # turning the way it steers
    assert drive(monitor, 30, -0.4, throttle=0.1) == []                  # barely driving
    assert drive(monitor, 30, -0.4, error=0.3, yaw_rate=-0.02) == []     # off course: no steady state
    assert ThrusterHealthMonitor(ThrusterHealthConfig(), 2.0).update(-0.9, 1.0, 0.0, 0.5, 0.1) == []


def test_turning_against_the_steering_is_a_dead_pod():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    assert drive(monitor, 6, -0.6, throttle=1.0, error=0.9, yaw_rate=0.12) == ["thruster_dead"]
    assert monitor.health.state == "dead" and monitor.health.shares == (1.0, 0.0)
    assert drive(monitor, 10, 0.5) == []


def test_a_weak_pod_that_never_settles_is_declared_unable_to_steer():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    assert drive(monitor, 6, -0.2) == ["thruster_weak"]
    assert drive(monitor, 20, -0.2, error=0.3) == ["thruster_dead"]
