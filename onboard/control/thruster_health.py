"""A failed pod told from commanded against measured motion, and the mixer made
symmetric again around it.

Why the steering bias. A skid-steered boat whose pods both work holds a straight
course with the steering near zero (a cross wind asks for a few hundredths). A
weak pod makes the heading loop hold a steady bias towards it: the weak side's
command must be larger for the two thrusts to balance. With thrust ~ c^e (e =
thrust_exponent) the balance el * cl^e = er * cr^e gives the weak pod's share
directly from the commands the boat is already sending (cl = t + s, cr = t - s
for ArduPilot's mixer), with no model of the hull:

    er / el = (cl / cr)^e        (pod 2 is the weak one when the bias s < 0)

The monitor averages steering and throttle over `window_s` of holding course
(heading error under `on_course_rad`, throttle above `min_throttle`: a turn or a
start is not a steady state), and declares a pod weak when its share is below
`weak_share`. A weak pod is compensated by scaling the strong pod's command down
to the weak one's thrust (the boat is symmetric again, slower: the speed loop
asks for more throttle).

Weak or dead is told by the response, not by the reading. The bias also holds
the yaw of the wind, the current and the hull's crab, which do not scale like the
pods' thrust, so a reading can put a 40 % pod below a quarter. Evened out at the
reading (never below `dead_share`: a pod that gives less cannot be balanced by
cutting the other), a weak pod lets the boat settle: it holds course with a bias
under `bias_threshold` (the bar that starts a reading on a healthy boat) and makes
way, at least `way_fraction` of its speed command (where the boat measures its
speed). A bias that remains says how far the reading was off, and the share is
read again from it (the evened-out pods balance when the estimate times the
bias's own command ratio is the true share). A dead pod can look weak: a cross
wind's weathervaning can hold a one-pod boat on course, but it barely moves, so
the way it makes is what tells. A pod is dead when the boat has not settled
within `recover_within_s` of driving, or when, averaged over `window_s` of
driving, it turns one way while it steers the other (`against_steering`,
`against_yaw_rate_radps`): the pod on the side it turns away from is the only one
pushing. Going ahead a boat on one pod can only turn towards the dead one, so it
cannot hold a heading: it stops (neutral) and says so. Pure: no clocks, no I/O;
events are returned for the caller to log.
"""
from __future__ import annotations

from dataclasses import dataclass, field

from onboard.config_reader import setting
from onboard.control.pid import clamp


@dataclass(frozen=True, slots=True)
class ThrusterHealthConfig:
    enabled: bool = setting(False)                 # missions that run straight legs turn it on
    window_s: float = setting(5.0, gt=0)           # averaging time of steering and throttle
    min_throttle: float = setting(0.3, gt=0, le=1)   # only running ahead says anything
    bias_threshold: float = setting(0.15, gt=0, le=1)   # |mean steering| that starts an estimate
    weak_share: float = setting(0.7, gt=0, lt=1)   # a pod giving less than this share of the other's thrust
    dead_share: float = setting(0.25, ge=0, lt=1)  # the least share the pods are evened out to
    on_course_rad: float = setting(0.2, gt=0)      # |heading error| of a boat holding its course
    recover_within_s: float = setting(15.0, gt=0)  # evened out, the loop must settle by then, else it cannot steer
    way_fraction: float = setting(0.4, ge=0, le=1)  # settled: the speed made good over the speed command
    against_steering: float = setting(0.3, gt=0, le=1)    # mean steering one way ...
    against_yaw_rate_radps: float = setting(0.05, gt=0)   # ... while it turns the other way this fast


@dataclass
class ThrusterHealth:
    """What the monitor knows: the pods' shares of full thrust (1 = healthy)."""
    shares: tuple[float, float] = (1.0, 1.0)
    state: str = "ok"                              # ok | weak | dead
    recovered: bool = False
    weak_for_s: float = 0.0                        # time driving since the pods were evened out


def weak_pod_share(steering: float, throttle: float, exponent: float) -> tuple[int, float]:
    """(weak pod 1 or 2, its thrust share of the other pod's) from the steady
    (steering, throttle) that holds a straight course."""
    left, right = throttle + steering, throttle - steering
    if left <= 0.0 or right <= 0.0:
        return (1 if left < right else 2), 0.0
    if steering < 0.0:
        return 2, (left / right) ** exponent
    return 1, (right / left) ** exponent


def share_evened_out(steering: float, throttle: float, weak_pod: int, share: float,
                      exponent: float) -> float:
    """The weak pod's share read again from the steady (steering, throttle) that
    holds course while the pods are evened out at `share`: the strong pod then gives
    `share` of its thrust, so the balance el * cl^e = er * cr^e puts the weak one
    at share * (its side's command ratio)^e."""
    left, right = throttle + steering, throttle - steering
    if left <= 0.0 or right <= 0.0:
        return 0.0
    ratio = left / right if weak_pod == 2 else right / left
    return share * ratio ** exponent


def compensate(steering: float, throttle: float, shares: tuple[float, float],
               exponent: float) -> tuple[float, float]:
    """(steering, throttle) whose pod commands give each pod the thrust it would have
    if both pods had the weaker pod's share: the stronger pod's command is cut by
    (weak share / its share)^(1/e). |s| + |t| <= 1 stays true."""
    weakest = min(shares)
    left, right = throttle + steering, throttle - steering
    left *= (weakest / shares[0]) ** (1.0 / exponent)
    right *= (weakest / shares[1]) ** (1.0 / exponent)
    left, right = clamp(left, -1.0, 1.0), clamp(right, -1.0, 1.0)
    return 0.5 * (left - right), 0.5 * (left + right)


def _follow(mean: float, value: float, alpha: float, fresh: bool) -> float:
    """One step of an exponential average (restarted at `value` when fresh)."""
    return value if fresh else mean + alpha * (value - mean)


@dataclass
class ThrusterHealthMonitor:
    cfg: ThrusterHealthConfig
    exponent: float
    health: ThrusterHealth = field(default_factory=ThrusterHealth)
    _mean_steering: float = 0.0
    _mean_throttle: float = 0.0
    _mean_speed_mps: float | None = None
    _mean_speed_cmd_mps: float | None = None
    _running_s: float = 0.0
    _driving_s: float = 0.0
    _drive_steering: float = 0.0
    _drive_yaw_rate: float = 0.0

    def _declare(self, pod: int, state: str, share: float) -> int:
        self.health.state = state
        self.health.shares = (share, 1.0) if pod == 1 else (1.0, share)
        return pod

    def update(self, steering: float, throttle: float, heading_error_rad: float, yaw_rate_radps: float,
               dt_s: float, speed_mps: float | None = None,
               speed_cmd_mps: float | None = None) -> list[tuple[str, str, dict]]:
        """One tick's commands (before compensation), heading error, measured yaw rate
        and (where the boat has them) its speed over ground and speed command; the
        events it gives rise to, as (event, message, fields)."""
        if not self.cfg.enabled or self.health.state == "dead":
            return []
        if throttle < self.cfg.min_throttle:
            self._running_s = self._driving_s = 0.0
            return []
        alpha = min(1.0, dt_s / self.cfg.window_s)
        fresh = self._driving_s == 0.0
        self._drive_steering = _follow(self._drive_steering, steering, alpha, fresh)
        self._drive_yaw_rate = _follow(self._drive_yaw_rate, yaw_rate_radps, alpha, fresh)
        self._driving_s += dt_s
        if (self._driving_s >= self.cfg.window_s and abs(self._drive_steering) >= self.cfg.against_steering
                and abs(self._drive_yaw_rate) >= self.cfg.against_yaw_rate_radps
                and (self._drive_steering > 0.0) != (self._drive_yaw_rate > 0.0)):
            # it turns, on average, against its steering: the pod on the side it
            # turns away from pushes and the other does not
            pod = self._declare(2 if self._drive_yaw_rate > 0.0 else 1, "dead", 0.0)
            return [("thruster_dead", f"turning at {self._drive_yaw_rate:+.2f} rad/s against its steering "
                     f"({self._drive_steering:+.2f}): pod {pod} has failed and going ahead the boat can only "
                     "turn one way; it cannot hold a heading: stopping",
                     {"pod": pod, "steering_bias": round(self._drive_steering, 3),
                      "yaw_rate_radps": round(self._drive_yaw_rate, 3)})]
        if self.health.state == "weak" and not self.health.recovered:
            self.health.weak_for_s += dt_s
            if self.health.weak_for_s > self.cfg.recover_within_s:
                pod = self._declare(1 if self.health.shares[0] < 1.0 else 2, "dead", 0.0)
                return [("thruster_dead", f"pod {pod} evened out, the boat still cannot hold course making way "
                         f"after {self.cfg.recover_within_s:.0f} s of driving: it cannot steer; stopping",
                         {"pod": pod, "steering_bias": round(self._drive_steering, 3)})]
        if abs(heading_error_rad) > self.cfg.on_course_rad:
            self._running_s = 0.0
            return []
        fresh = self._running_s == 0.0
        self._mean_steering = _follow(self._mean_steering, steering, alpha, fresh)
        self._mean_throttle = _follow(self._mean_throttle, throttle, alpha, fresh)
        measured = speed_mps is not None and speed_cmd_mps is not None
        self._mean_speed_mps = (_follow(self._mean_speed_mps or 0.0, speed_mps, alpha, fresh)
                                if measured else None)
        self._mean_speed_cmd_mps = (_follow(self._mean_speed_cmd_mps or 0.0, speed_cmd_mps, alpha, fresh)
                                    if measured else None)
        self._running_s += dt_s
        if self._running_s < self.cfg.window_s:
            return []
        if self.health.state == "weak":
            if self.health.recovered:
                return []
            if not self._making_way():
                return []
            if abs(self._mean_steering) < self.cfg.bias_threshold:
                self.health.recovered = True
                fields = {"steering_bias": round(self._mean_steering, 3), "share": round(min(self.health.shares), 3)}
                if self._mean_speed_mps is not None:
                    fields["speed_mps"] = round(self._mean_speed_mps, 2)
                return [("thruster_compensated", "the heading loop holds course again with the pods "
                         "evened out", fields)]
            return self._read_again()
        if abs(self._mean_steering) < self.cfg.bias_threshold:
            return []
        pod, share = weak_pod_share(self._mean_steering, self._mean_throttle, self.exponent)
        fields = {"pod": pod, "share": round(share, 3), "steering_bias": round(self._mean_steering, 3),
                  "throttle": round(self._mean_throttle, 3)}
        if share < self.cfg.weak_share:
            # below dead_share too it is evened out first: the response tells (above)
            self._declare(pod, "weak", max(share, self.cfg.dead_share))
            self._running_s = 0.0
            return [("thruster_weak", f"pod {pod} gives ~{100 * share:.0f} % of the other's thrust; "
                     "evening out the pods (the boat is slower)", fields)]
        return []

    def _making_way(self) -> bool:
        """Over the window, the speed made good is `way_fraction` of the command (true
        where the boat does not measure its speed)."""
        if self._mean_speed_mps is None or self._mean_speed_cmd_mps is None:
            return True
        return self._mean_speed_mps >= self.cfg.way_fraction * self._mean_speed_cmd_mps

    def _read_again(self) -> list[tuple[str, str, dict]]:
        """Evened out, the loop still holds a bias: the share read again from it."""
        pod = 1 if self.health.shares[0] < 1.0 else 2
        was = self.health.shares[pod - 1]
        share = share_evened_out(self._mean_steering, self._mean_throttle, pod, was, self.exponent)
        fields = {"pod": pod, "share": round(share, 3), "was": round(was, 3),
                  "steering_bias": round(self._mean_steering, 3), "throttle": round(self._mean_throttle, 3)}
        self._running_s = 0.0
        self._declare(pod, "weak", min(max(share, self.cfg.dead_share), 1.0))
        return [("thruster_reread", f"evened out, pod {pod} reads ~{100 * share:.0f} % of the other's "
                 "thrust; evening out again", fields)]
