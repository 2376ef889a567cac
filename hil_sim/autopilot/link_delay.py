"""A link's latency in simulated time: what enters now leaves `delay_s` later, in
the order it entered.

The autopilot emulator holds one line each way (hil_sim/autopilot/emulator.py):
the boat's messages wait before the autopilot acts on them, the autopilot's
datagrams wait before they are sent. Time is the simulator's, so under lockstep
a delay is the same every run. A longer delay leaves a gap (nothing arrives until
the first delayed item is due); a shorter one would let new items overtake those
in flight, so those are lost instead (a link that catches up drops what is
stale), and what arrives stays in order.
"""
from __future__ import annotations

from collections import deque
from typing import Any, Iterator

# a due time computed as now + delay must not miss the instant it lands on by rounding
_DUE_SLACK_S = 1e-9
# two due times this close are one instant (sums of a delay and a step instant differ in the last bits)
_SAME_INSTANT_S = 1e-6


def stepped_link_delay(held_s: float, wanted_s: float, step: int, dt_s: float,
                       substeps_per_control_step: int, control_period_s: float) -> tuple[float, float]:
    """(from when, delay) for a link holding held_s and asked for wanted_s, at the
    start of physics step `step` of dt_s. A longer delay applies at once (the link
    falls silent until the first delayed message is due). A shorter one is caught up
    one control period every second control step, losing the period of messages in
    flight just before that step's boundary: the boat keeps receiving, its
    autopilot's time advancing two periods a step (cut at once, it would jump by the
    whole delay, which the boat's clock takes for a gap when it is over 1 s), and
    what it receives after each loss starts on a boundary, at a boundary, so the
    boundary telemetry it answers stays on the steps' boundaries."""
    if wanted_s >= held_s:
        return step * dt_s, wanted_s
    if (step + 1) % (2 * substeps_per_control_step):
        return step * dt_s, held_s
    # what this step sends leaves at its end, the boundary
    return (step + 1) * dt_s, max(wanted_s, (round(held_s / control_period_s) - 1) * control_period_s)


class DelayLine:
    def __init__(self) -> None:
        self.delay_s = 0.0
        self._held: deque[tuple[float, Any]] = deque()

    @property
    def active(self) -> bool:
        return self.delay_s > 0.0

    def set_delay(self, from_s: float, delay_s: float) -> list[Any]:
        """Items entering from from_s on wait delay_s; returns what that lost: held
        items that would come with or after the first of them."""
        if delay_s == self.delay_s:
            return []
        lost = []
        if delay_s < self.delay_s:
            first_due_s = from_s + delay_s - _SAME_INSTANT_S
            while self._held and self._held[-1][0] >= first_due_s:
                lost.append(self._held.pop()[1])
            lost.reverse()
        self.delay_s = delay_s
        return lost

    def hold(self, now_s: float, item: Any) -> None:
        self._held.append((now_s + self.delay_s, item))

    def due(self, now_s: float) -> list[Any]:
        """What has waited its delay by now_s, oldest first."""
        out = []
        while self._held and self._held[0][0] <= now_s + _DUE_SLACK_S:
            out.append(self._held.popleft()[1])
        return out

    def __iter__(self) -> Iterator[Any]:
        return (item for _, item in self._held)

    def __len__(self) -> int:
        return len(self._held)
