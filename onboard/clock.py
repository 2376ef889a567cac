"""The boat's clock is the autopilot's clock.

Every time-stamped message from the autopilot (time_boot_ms, or time_usec since
boot) moves the boat clock; nothing that feeds estimation or control reads the
wall clock. On a boat this time runs at wall speed; under the simulator's
lockstep it runs as fast as the simulator steps, and the same code gives the
same answer for the same seed.

Times are kept in integer milliseconds so that control-tick boundaries (k *
period) are exact and comparisons never suffer float rounding.
"""
from __future__ import annotations

# An autopilot that reboots restarts time_boot_ms near zero. Small backward steps
# are normal between message types (each is stamped when it was produced), so
# only a step back of more than this counts as a reboot; a step forward of more
# than this is a gap (a link that was down) or a forged stamp.
REBOOT_BACKSTEP_MS = 1000
FORWARD_STEP_MS = REBOOT_BACKSTEP_MS
# A new timeline (a reboot or a gap) is believed once this many messages on it
# have spanned this much of its time with no message on the current timeline in
# between: the real autopilot streams at several hertz, so a replayed or
# forward-dated packet among its telemetry never gets there.
CONFIRM_MESSAGES = 5
CONFIRM_SPAN_MS = 200


class _Timeline:
    """Stamps that fall together: first, latest and how many."""

    def __init__(self, ap_ms: int):
        self.first_ms = self.latest_ms = ap_ms
        self.count = 1

    def holds(self, ap_ms: int) -> bool:
        return self.first_ms - REBOOT_BACKSTEP_MS <= ap_ms <= self.latest_ms + FORWARD_STEP_MS

    def add(self, ap_ms: int) -> None:
        self.latest_ms = max(self.latest_ms, ap_ms)
        self.count += 1

    def confirmed(self) -> bool:
        return self.count >= CONFIRM_MESSAGES and self.latest_ms - self.first_ms >= CONFIRM_SPAN_MS


class AutopilotClock:
    """Autopilot time -> monotonic boat time (ms). Boat time equals autopilot time
    until the first reboot; after a reboot an offset (a whole number of control
    periods, so ticks stay aligned to the autopilot's period multiples) keeps it
    from going backwards.

    A stamp more than a second behind or ahead of the current time is not used
    (`observe` gives None) until enough messages confirm the new timeline
    (`_Timeline.confirmed`): then a step back is a reboot and a step forward a gap,
    and time goes on from there. A replayed or forward-dated packet therefore never
    moves the clock for good: the autopilot's own telemetry, still on the current
    timeline, cancels it. The first stamp ever heard is taken as it is."""

    def __init__(self, period_ms: int):
        self.period_ms = period_ms
        self.offset_ms = 0
        self.latest_ap_ms: int | None = None
        self.latest_ms: int | None = None
        self.reboots = 0
        self.rejected = 0                 # stamps off the current timeline not (yet) used
        self._candidate: _Timeline | None = None

    def observe(self, ap_time_ms: int) -> tuple[int | None, bool]:
        """Boat time of a message stamped ap_time_ms (None: not on a timeline we
        believe, do not use the message), and whether it confirmed a reboot."""
        rebooted = False
        latest = self.latest_ap_ms
        if latest is not None and not latest - REBOOT_BACKSTEP_MS <= ap_time_ms <= latest + FORWARD_STEP_MS:
            candidate = self._candidate
            if candidate is not None and candidate.holds(ap_time_ms):
                candidate.add(ap_time_ms)
            else:
                candidate = self._candidate = _Timeline(ap_time_ms)
            if not candidate.confirmed():
                self.rejected += 1
                return None, False
            self._candidate = None
            if candidate.first_ms < latest:
                need = self.latest_ms - candidate.first_ms
                self.offset_ms = -(-need // self.period_ms) * self.period_ms  # ceil to a period multiple
                self.reboots += 1
                rebooted = True
            self.latest_ap_ms = None
        else:
            self._candidate = None
        boat_ms = ap_time_ms + self.offset_ms
        if self.latest_ap_ms is None or ap_time_ms > self.latest_ap_ms:
            self.latest_ap_ms = ap_time_ms
            self.latest_ms = boat_ms
        return boat_ms, rebooted


def oldest_stamp_ms(stamps_ms) -> int | None:
    """The `fresh_ms` of ControlTicker.poll: the oldest of the required inputs' latest
    stamps, None while one of them has never arrived."""
    stamps = list(stamps_ms)
    if not stamps or any(s is None for s in stamps):
        return None
    return min(stamps)


class ControlTicker:
    """Decides when the control loop runs: once per period of boat time.

    The tick for boundary B = k*period fires as soon as the inputs the
    controllers need are all stamped at or after B. Which inputs the mission
    declares: a waypoint mission needs ATTITUDE and LOCAL_POSITION_NED; the
    formation mission needs only ATTITUDE (it has no GPS, and without GPS the
    autopilot sends no LOCAL_POSITION_NED at all). When they are all in,
    the tick uses exactly the telemetry of that instant, which under lockstep
    makes the run deterministic. If time has crossed B (any message stamped >= B)
    but those inputs are not (yet) there - they may come a few microseconds later
    in the same burst, or the autopilot streams them at another phase, or not at
    all - the app waits a few milliseconds of wall time (`SETTLE_S`) for the
    rest of the burst and then forces the tick with what it has. Either way the
    boat answers every step. When time jumped over several boundaries, one tick
    fires for the latest.
    """

    SETTLE_S = 0.003

    def __init__(self, period_ms: int):
        self.period_ms = period_ms
        self.next_ms: int | None = None
        self.last_tick_ms: int | None = None
        self.skipped = 0

    def reset(self) -> None:
        self.next_ms = None

    def _start(self, ms: int) -> None:
        if self.next_ms is None:
            self.next_ms = -(-ms // self.period_ms) * self.period_ms

    def _fire(self, reached_ms: int) -> int:
        p = self.period_ms
        tick_ms = (reached_ms // p) * p
        self.skipped += (tick_ms - self.next_ms) // p
        self.next_ms = tick_ms + p
        self.last_tick_ms = tick_ms
        return tick_ms

    def poll(self, fresh_ms: int | None, latest_ms: int | None) -> int | None:
        """Tick time (ms, a period multiple) if the required inputs reached the next
        boundary, else None. fresh_ms: the oldest of the required inputs' latest
        stamps (None while one is missing); latest_ms: latest stamp of any message."""
        if latest_ms is None:
            return None
        self._start(fresh_ms if fresh_ms is not None else latest_ms)
        if fresh_ms is not None and fresh_ms >= self.next_ms:
            return self._fire(fresh_ms)
        return None

    def crossed(self, latest_ms: int | None) -> bool:
        """Time is past the next boundary although the inputs are not: settle, then force()."""
        if latest_ms is None:
            return False
        self._start(latest_ms)
        return latest_ms >= self.next_ms

    def force(self, latest_ms: int) -> int | None:
        """Tick for the latest boundary time has crossed (None if it has not)."""
        if not self.crossed(latest_ms):
            return None
        return self._fire(latest_ms)


class BoundaryInputs:
    """Which of the mission's required inputs the control tick waits for, learnt
    from when they arrive.

    Under the simulator's lockstep the autopilot sends the telemetry of a boundary
    instant as a burst of datagrams, one message each, in its own order. If the
    tick fired on "time crossed the boundary + a 3 ms wall settle", a simulator
    process descheduled for a few milliseconds in the middle of the burst (two
    cores, many processes) would make the tick use the previous ATTITUDE in one
    run and this one in the next: not repeatable. So a required input that came
    stamped exactly on the previous boundary (or already on this one) is
    EXPECTED on this boundary: the tick waits for it, without a wall-time race,
    and only if it still does not come within `EXPECTED_WAIT_S` (its stream
    stopped) is the tick forced. Inputs that do not fall on boundaries (a real
    autopilot streaming at its own phase) are not expected; with none expected,
    the tick waits for all required inputs at or after the boundary and forces
    after `ControlTicker.SETTLE_S`, as before. What came on the previous
    boundary is known for certain before the next one's burst (the simulator
    sent it before it could advance, and UDP between two sockets on one host
    keeps order), so the choice is the same in every run.
    """

    EXPECTED_WAIT_S = 0.05

    def __init__(self, required: tuple[str, ...], period_ms: int):
        self.required = tuple(required)
        self.period_ms = period_ms
        self.latest_ms: dict[str, int | None] = {k: None for k in self.required}
        self.on_boundary_ms: dict[str, int | None] = {k: None for k in self.required}

    def reset(self) -> None:
        self.__init__(self.required, self.period_ms)

    def observe(self, kind: str, stamp_ms: int) -> None:
        if kind not in self.latest_ms:
            return
        latest = self.latest_ms[kind]
        if latest is None or stamp_ms >= latest:
            self.latest_ms[kind] = stamp_ms
        if stamp_ms % self.period_ms == 0:
            known = self.on_boundary_ms[kind]
            if known is None or stamp_ms > known:
                self.on_boundary_ms[kind] = stamp_ms

    def expected(self, boundary_ms: int | None) -> tuple[str, ...]:
        """Required inputs seen on the boundary before boundary_ms (or on it)."""
        if boundary_ms is None:
            return ()
        previous = boundary_ms - self.period_ms
        return tuple(k for k in self.required
                     if self.on_boundary_ms[k] is not None and self.on_boundary_ms[k] >= previous)

    def fresh_ms(self, boundary_ms: int | None) -> int | None:
        """ControlTicker.poll's fresh_ms for the tick at boundary_ms: the oldest latest
        stamp among the expected inputs, or among all required ones if none is expected."""
        kinds = self.expected(boundary_ms) or self.required
        return oldest_stamp_ms(self.latest_ms[k] for k in kinds)

    def settle_s(self, boundary_ms: int | None) -> float:
        """How long (wall) to wait once time crossed boundary_ms without the inputs."""
        return self.EXPECTED_WAIT_S if self.expected(boundary_ms) else ControlTicker.SETTLE_S
