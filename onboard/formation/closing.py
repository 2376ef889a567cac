"""Keeping off a hull that closes faster than the braking envelope allows.

The cones, the braking envelope and the separation push treat every boat seen as
standing still: they limit what this boat does towards it. When something else
closes the gap (a squall sets two boats downwind at different rates, because
their headings give them different windage, while neither can turn because the
wind holds its heading loop at its limit), nothing answers until the hull is
inside the keep-out radius, and then only by turning first. So each boat watches
the range to every boat near it (within `detect_radius_m`): the range, unlike the
body-frame position, does not change when the boat turns, so its rate is the
relative motion along the line between the two. The braking envelope lets each
boat close on the other at `sqrt(decel * (d - avoid_radius))` (0 inside the
keep-out), so two boats under it close at most twice that. Where the gap closes
faster than that by more than `closing_margin_mps`, the boat is pushed away
along that line at `closing_gain` times the excess, capped at `escape_speed_mps`
(with the separation push).

While it acts, the boat's speed is that push's size along its axis, ahead or
astern, whichever end leads away (`keep_off_command`); the heading change stays
the law's. What failed before was the speed: with the heading loop at its limit
the law's speed along the axis (the velocity's component on the bow, nearly
abeam) was a few cm/s and flipped sign as the bow swung, so a boat turning first
made nothing while the wind set it in. The mixer keeps the net thrust and cuts
the turn (`pair_for_net_and_yaw`), so the speed is made at once; two boats side
by side, each seeing the other on the opposite side of its beam, slide apart.

The law's own moves keep within that allowance but for the surge lag and the
turns, so in calm water the push acts, if at all, only where two hulls come to
the keep-out's edge; boats that never come within detect_radius_m of each other
see no change. docs/formation.md, "Closing push".
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

from onboard.formation.avoidance import Surroundings, braking_speed_limit
from onboard.formation.hull_command import FormationCommand
from onboard.formation.law import saturate
from onboard.formation.observations import Observations
from onboard.formation.params import ControlParams

# A rate needs samples spanning at least this share of the window: one or two
# noisy ranges a tick apart would give a rate of noise.
MIN_SPAN_SHARE = 0.5


def range_rate_mps(samples) -> float | None:
    """The least-squares slope of (time_s, range_m) samples, m/s; None with fewer than
    three or all at one time."""
    n = len(samples)
    if n < 3:
        return None
    mean_t = sum(t for t, _ in samples) / n
    mean_r = sum(r for _, r in samples) / n
    var = sum((t - mean_t) ** 2 for t, _ in samples)
    if var <= 0.0:
        return None
    return sum((t - mean_t) * (r - mean_r) for t, r in samples) / var


def allowed_closing_mps(distance_m: float, params: ControlParams) -> float:
    """How fast two boats under the braking envelope may close distance_m apart
    (centres): each at sqrt(decel * gap to the keep-out), 0 inside it."""
    return 2.0 * math.sqrt(params.brake_decel_mps2 * max(0.0, distance_m - params.avoid_radius_m))


def closing_push(around: Surroundings, rates: dict[int, float], params: ControlParams) -> tuple[float, float]:
    """Away from every boat within detect_radius_m whose range falls faster than
    allowed_closing_mps + closing_margin_mps, at closing_gain times the excess, the
    total capped at escape_speed_mps (body frame). rates: range rate per boat id, m/s
    (< 0: closing)."""
    if params.closing_gain <= 0.0:
        return (0.0, 0.0)
    sx = sy = 0.0
    for o in around.obstacles:
        rate = rates.get(o.boat_id)
        if rate is None or not 0.0 < o.distance_m < params.detect_radius_m:
            continue
        excess = -rate - allowed_closing_mps(o.distance_m, params) - params.closing_margin_mps
        if excess > 0.0:
            push = params.closing_gain * excess
            sx -= push * o.x_fwd_m / o.distance_m
            sy -= push * o.y_stbd_m / o.distance_m
    return saturate((sx, sy), params.escape_speed_mps)


@dataclass
class RangeWatch:
    """The ranges to the boats seen within detect_radius_m over the last window_s, and
    their rates. Only boats seen this step count: a boat recalled from memory has no
    new range."""
    params: ControlParams
    _ranges: dict = field(default_factory=dict)     # id -> deque of (time_s, range_m)

    def update(self, seen: Observations, now_s: float) -> dict[int, float]:
        """Record this step's ranges; the rate per boat seen now with enough history."""
        p = self.params
        window = p.closing_window_s
        rates = {}
        for j, o in seen.items():
            distance = math.hypot(o.x_fwd_m, o.y_stbd_m)
            if distance >= p.detect_radius_m:
                self._ranges.pop(j, None)
                continue
            samples = self._ranges.setdefault(j, deque())
            samples.append((now_s, distance))
            while now_s - samples[0][0] > window:
                samples.popleft()
            if now_s - samples[0][0] >= MIN_SPAN_SHARE * window:
                rate = range_rate_mps(samples)
                if rate is not None:
                    rates[j] = rate
        for j in [j for j, s in self._ranges.items() if now_s - s[-1][0] > window]:
            del self._ranges[j]
        return rates


def keep_off_command(command: FormationCommand, away_body: tuple[float, float], around: Surroundings,
                     params: ControlParams) -> FormationCommand:
    """command with its speed replaced: along the axis at |away_body| (or command's
    own speed, if that is faster the same way), ahead if away_body leads forward of
    the beam, else astern (at most reverse_speed_mps), within the braking envelope
    towards the boats on that side; its heading change kept (mode `keeping_off`)."""
    speed = math.hypot(*away_body)
    if away_body[0] >= 0.0:
        along = min(max(speed, command.speed_mps), braking_speed_limit(0.0, around, params))
    else:
        along = -min(max(speed, -command.speed_mps), params.reverse_speed_mps,
                     braking_speed_limit(math.pi, around, params))
    return FormationCommand(command.heading_rel_rad, along, "keeping_off", command.velocity_body)
