"""The lockstep exchange: at `--speed max` each control boundary waits for every
attached boat's answer before the boat's hull and autopilot run the step.

A boat answers a boundary with a control command from its companion (component
191), counted at its emulator after the boundary's telemetry. Boats that answer
step at once when nothing couples them inside the step; a boat that misses
DETACH_AFTER_MISSED_STEPS in a row is no longer waited for until it answers again;
before time starts, the runner holds at zero until every boat has announced
itself. The exchange is a part of the runner (SimRunner mixes it in): it reads the
runner's boats, time, log and step functions (`_advance_boat`, `_emit_boat`,
`_substep`) and keeps its counters (`lockstep_timeouts`, `step_latencies_ms`).
"""
from __future__ import annotations

import select
import time
from typing import TYPE_CHECKING, Callable

if TYPE_CHECKING:
    from hil_sim.runner import SimBoat


class LockstepExchange:
    # A boat that misses this many steps in a row is treated as gone (crashed, link
    # down) and no longer waited for, so one dead boat cannot slow the swarm to the
    # timeout rate; it is waited for again as soon as it answers.
    DETACH_AFTER_MISSED_STEPS = 3
    # How long, in wall seconds, a lockstep boundary waits for a boat. A timeout
    # makes the run depend on the machine's load, so the wait is what a slow
    # boat can never need: with cameras, a boat runs every frame of the step
    # through the detector, which on a loaded machine took more than the
    # sensor fidelity's 2 s. A boat whose perception stream closed (its process
    # is gone) is not waited for at all.
    LOCKSTEP_TIMEOUT_S = 2.0
    CAMERA_LOCKSTEP_TIMEOUT_S = 60.0

    @property
    def _boats_step_apart(self) -> bool:
        """Whether, in lockstep, each boat may run its substeps as soon as it has
        answered rather than after the slowest boat. Nothing couples boats inside
        a control step except what samples them all at one instant: camera frames
        (any substep) and neighbour records with no latency. Records sensed at a
        boundary with latency > 0 are due after it, so a boat that is already at
        the next boundary has everything it could have had."""
        if not self.lockstep or self._cameras_on:
            return False
        return self.relative_sensor is None or self.relative_sensor.config.latency_s > 0

    def _lockstep_control_step(self, substeps: int) -> None:
        """One control step in lockstep: wait until every attached boat answered
        this boundary (or the timeout), and run the step's substeps.

        When boats may step apart, each boat's substeps run the moment it answers
        and its next boundary's telemetry leaves at once, so the simulator's
        physics for one boat overlaps the other boats' control work: on two cores
        the step costs about the larger of the two, not their sum. Every boat
        still sees the same instants, commands and records as when all step
        together (the run logs are identical)."""
        apart = self._boats_step_apart
        first_step = self._physics_steps
        deadline = time.monotonic() + self.lockstep_timeout_s
        now_s = self.sim_time_s
        waiting: list[SimBoat] = []
        for boat in self.boats:
            if boat.attached and boat.faults.link_dropped:
                # its answers cannot reach the autopilot: waiting would only time out
                self._detach(boat, "its link is dropped (fault)")
            if self._take_answer(boat) or not boat.attached or not self._has_to_answer(boat, now_s):
                if apart:
                    self._advance_boat_through_step(boat, first_step, substeps, read_link=True)
            else:
                waiting.append(boat)
        while waiting:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                break
            readable, _, _ = select.select([b.autopilot.fileno() for b in waiting], [], [],
                                           min(remaining, self.PEER_CHECK_S))
            still_waiting = []
            for boat in waiting:
                if boat.autopilot.fileno() in readable:
                    boat.autopilot.handle_incoming(now_s)
                if not self._take_answer(boat):
                    if boat.perception is not None and not readable and boat.perception.peer_gone():
                        self._detach(boat, "its perception stream closed")
                        continue
                    still_waiting.append(boat)
                elif apart:
                    self._advance_boat_through_step(boat, first_step, substeps, read_link=False)
            waiting = still_waiting
        for boat in waiting:
            self.lockstep_timeouts += 1
            boat.missed_steps += 1
            if boat.missed_steps >= self.DETACH_AFTER_MISSED_STEPS:
                self._detach(boat, f"no answer for {boat.missed_steps} control steps")
            if apart:
                self._advance_boat_through_step(boat, first_step, substeps, read_link=True)
        if apart:
            self._physics_steps = first_step + substeps
            self.sim_time_s = self._physics_steps * self.scenario.physics_dt_s
        else:
            for _ in range(substeps):
                self._substep()

    @staticmethod
    def _has_to_answer(boat: SimBoat, now_s: float) -> bool:
        """Whether the boat has this boundary's telemetry to answer: on a delayed
        link, not while the first delayed boundary is still on its way (a boat
        answers the boundary it receives, the one a delay before)."""
        return not boat.autopilot.link_delay_s or boat.autopilot.delivered_s == now_s

    # While waiting for boats, look this often whether a waited-for boat's
    # perception stream has closed.
    PEER_CHECK_S = 0.5

    def _detach(self, boat: SimBoat, reason: str) -> None:
        if boat.attached and self.log:
            self.log.event("boat_detached", self.sim_time_s, boat=boat.boat_id, reason=reason)
        boat.attached = False

    def _take_answer(self, boat: SimBoat) -> bool:
        """True when the boat has sent a command since the last boundary; it is
        then (again) attached and its answer time is recorded."""
        count = boat.autopilot.companion_command_count
        if count <= boat.answers_seen:
            return False
        if boat.telemetry_sent_wall is not None and boat.attached:
            self.step_latencies_ms.append(1000.0 * (time.monotonic() - boat.telemetry_sent_wall))
        if not boat.attached and self.log:
            self.log.event("boat_attached", self.sim_time_s, boat=boat.boat_id)
        boat.answers_seen = count
        boat.attached = True
        boat.missed_steps = 0
        return True

    def _advance_boat_through_step(self, boat: SimBoat, first_step: int, substeps: int,
                                   *, read_link: bool) -> None:
        """One boat through a whole control step, sending what is due at each of
        its instants."""
        dt_s = self.scenario.physics_dt_s
        for j in range(substeps):
            self._advance_boat(boat, first_step + j, read_link=read_link and j == 0)
            self._emit_boat(boat, (first_step + j + 1) * dt_s)

    def _wait_for_all_boats(self, on_progress: Callable[[str], None] | None) -> bool:
        """Before the scenario starts, hold time at zero until every companion has
        sent its first packet (a boat process announces itself with a heartbeat
        before it has heard the autopilot). Nothing is simulated or sent while
        waiting, so the run that follows does not depend on how long this took.
        False on timeout or stop."""
        start = time.monotonic()
        last_note = 0.0
        while not self.stop_requested:
            for boat in self.boats:
                boat.autopilot.handle_incoming(0.0)
            missing = [b.boat_id for b in self.boats if b.autopilot.companion_message_count == 0]
            if not missing:
                # what arrived so far announced the boats; answers start with step 0
                for boat in self.boats:
                    boat.answers_seen = boat.autopilot.companion_command_count
                    boat.attached = True
                    if self.log:
                        self.log.event("boat_attached", 0.0, boat=boat.boat_id)
                return True
            waited = time.monotonic() - start
            if waited > self.startup_timeout_s:
                return False
            if on_progress and waited - last_note >= 2.0:
                last_note = waited
                on_progress(f"waiting for boats {', '.join(map(str, missing))} to connect "
                            f"({waited:.0f} s)")
            select.select([b.autopilot.fileno() for b in self.boats], [], [], 0.05)
        return False
