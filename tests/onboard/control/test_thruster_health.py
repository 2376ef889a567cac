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


def test_a_steady_bias_on_course_is_a_weak_pod_and_its_fading_is_the_recovery():
    monitor = ThrusterHealthMonitor(ON, 2.0)
    assert drive(monitor, 20, 0.05) == []                      # a cross wind's few hundredths
    assert drive(monitor, 15, -0.2) == ["thruster_weak"]
    assert monitor.health.state == "weak" and monitor.health.shares[1] < 0.7
    assert drive(monitor, 6, -0.01) == ["thruster_compensated"]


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
