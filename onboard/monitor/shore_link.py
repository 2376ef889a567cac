"""The shore on the bus: the newest state of every boat of the fleet, the acks of
every command sent, and the sending of swarm commands. Used by `scarab monitor`
live, and by anything else on shore that needs the fleet (the tests drive the
boats with it). Thread-safe: Zenoh delivers on its threads, the web server asks
on its own."""
from __future__ import annotations

import itertools
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any

from onboard.comms.bus import ZenohBus
from onboard.comms.config import RfConfig
from onboard.comms.keys import SHORE, command_key, parse_key
from onboard.comms.schema import COMMANDS, ForeignMessage, MessageError, decode


@dataclass
class SentCommand:
    id: str
    command: str
    to: Any
    sent_wall_s: float
    fields: dict[str, Any]
    acks: dict[int, dict[str, Any]] = field(default_factory=dict)   # boat -> ack body (+ received_wall_s)


class ShoreLink:
    def __init__(self, rf: RfConfig, wall_clock=time.time):
        self.rf = rf
        self.fleet = rf.fleet
        self.wall = wall_clock
        self.bus = ZenohBus(rf, sender=SHORE, wall_clock=wall_clock)
        self._lock = threading.Lock()
        self.states: dict[int, tuple[dict[str, Any], float]] = {}    # boat -> (state body, received wall s)
        self.notices: list[dict[str, Any]] = []
        self.commands: dict[str, SentCommand] = {}
        self.malformed = 0
        self.foreign = 0
        self._ids = itertools.count(1)
        self._prefix = f"{os.getpid():x}{int(wall_clock()) % 100000:05d}"
        self._pump: threading.Thread | None = None
        self._stop = threading.Event()

    def open(self) -> None:
        self.bus.open()
        self._pump = threading.Thread(target=self._run, name="shore-bus", daemon=True)
        self._pump.start()

    def close(self) -> None:
        self._stop.set()
        if self._pump is not None:
            self._pump.join(timeout=2)
        self.bus.close()

    def _run(self) -> None:
        while not self._stop.wait(0.02):
            self.receive_now()

    def receive_now(self) -> None:
        for key, payload, received_wall in self.bus.drain():
            where = parse_key(self.fleet, key)
            if where is None:
                self.foreign += 1
                continue
            if where.sender == SHORE:
                continue
            try:
                message = decode(payload, self.fleet)
            except ForeignMessage:
                self.foreign += 1
                continue
            except MessageError:
                self.malformed += 1
                continue
            if message.sender != where.sender or message.kind != where.topic:
                self.malformed += 1
                continue
            with self._lock:
                if message.kind == "state":
                    self.states[message.sender] = (message.body, received_wall)
                elif message.kind == "ack":
                    sent = self.commands.get(message.body["id"])
                    if sent is not None:
                        sent.acks[message.sender] = dict(message.body, received_wall_s=received_wall)
                elif message.kind == "notice":
                    self.notices.append(dict(message.body, received_wall_s=received_wall))
                    del self.notices[:-100]

    def send(self, command: str, to: Any = "all", shape: str | None = None,
             gains_file: str | None = None) -> SentCommand:
        """Publish a swarm command; its acks collect in the returned record."""
        if command not in COMMANDS:
            raise ValueError(f"unknown command {command!r} (one of {', '.join(COMMANDS)})")
        command_id = f"{self._prefix}-{next(self._ids)}"
        body = {"id": command_id, "to": to, "command": command, "shape": shape, "gains_file": gains_file}
        sent = SentCommand(command_id, command, to, self.wall(), body)
        with self._lock:
            self.commands[command_id] = sent
        self.bus.publish(command_key(self.fleet), "command", body)
        return sent

    def snapshot(self) -> tuple[dict[int, tuple[dict[str, Any], float]], list[SentCommand]]:
        """Copies of the boats' states and of the commands sent (newest last)."""
        with self._lock:
            states = dict(self.states)
            commands = [SentCommand(c.id, c.command, c.to, c.sent_wall_s, dict(c.fields), dict(c.acks))
                        for c in self.commands.values()]
        return states, commands
