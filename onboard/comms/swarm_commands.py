"""What a boat does with a swarm command (docs/rf.md, "Swarm commands"). The
decisions are here; the effects go through `CommandActions`, which the boat
process provides (onboard/comms/boat_comms.py).

    hold          the boat sends the neutral command (no thrust) on every tick and
                  does not step its mission, staying in control: a resume starts
                  at once, in either output mode, and manage_mode has no HOLD mode
                  to fight. A hold during a return takes control back first.
    resume        the mission goes on (after a hold; after a return, control is
                  claimed back from the autopilot).
    change_shape  the mission swaps its shape and gains file (a mission method;
                  a mission without a shape refuses). A held boat stays held.
    return        the autopilot's own RTL to its home (where it was armed): it
                  needs the autopilot's position, and is refused without one.

Every command is answered with an ack, `accepted` or `refused` with a reason; a
command seen again (same id) gets the same answer and is not applied twice. A
boat that stops hearing the shore carries on as it is: nothing the shore does
not say changes what a boat does, so a hold stays a hold until a resume.
"""
from __future__ import annotations

from collections import OrderedDict
from typing import Any, Protocol

_REMEMBERED_IDS = 256


class CommandRefused(Exception):
    """The boat cannot do it; str() is the reason sent back."""


class CommandActions(Protocol):
    def change_shape(self, shape: str, gains_file: str) -> str: ...   # what was done, or CommandRefused

    def start_return(self) -> str: ...

    def end_return(self) -> None: ...


class SwarmCommandState:
    def __init__(self, boat_id: int, actions: CommandActions):
        self.boat_id = boat_id
        self.actions = actions
        self.held = False
        self.returning = False
        self.last_id: str | None = None
        self._answers: OrderedDict[str, tuple[str, str | None]] = OrderedDict()

    def is_for_me(self, body: dict[str, Any]) -> bool:
        return body["to"] == "all" or self.boat_id in body["to"]

    def handle(self, body: dict[str, Any]) -> tuple[str, str | None, bool] | None:
        """A checked command body (onboard/comms/schema.py) -> (result, reason, new),
        or None when it is for other boats. `new` False: a repeat, not applied again."""
        if not self.is_for_me(body):
            return None
        command_id = body["id"]
        if command_id in self._answers:
            result, reason = self._answers[command_id]
            return result, reason, False
        try:
            reason = self._apply(body)
            result = "accepted"
        except CommandRefused as exc:
            result, reason = "refused", str(exc)
        self._answers[command_id] = (result, reason)
        while len(self._answers) > _REMEMBERED_IDS:
            self._answers.popitem(last=False)
        self.last_id = command_id
        return result, reason, True

    def _apply(self, body: dict[str, Any]) -> str | None:
        command = body["command"]
        if command == "hold":
            if self.returning:
                self.actions.end_return()
                self.returning = False
            self.held = True
            return "holding: neutral command, mission paused"
        if command == "resume":
            if self.returning:
                self.actions.end_return()
                self.returning = False
            was_held, self.held = self.held, False
            return "mission resumed" if was_held else "mission running (was not held)"
        if command == "change_shape":
            return self.actions.change_shape(body["shape"], body["gains_file"])
        if command == "return":
            done = self.actions.start_return()
            self.returning = True
            self.held = False
            return done
        raise CommandRefused(f"unknown command {command!r}")
