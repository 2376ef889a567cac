"""The boat process's side of the bus (only when `rf.allowed`): what it hears
(swarm commands, peers' states, 'unit disabled' notices) and what it says (its
state at rf.state_rate_hz on the boat clock, an ack per command, its notices).

The boat process (onboard/app.py) calls, on its event loop:

    open()                       at start; the bus's state goes in the start record
    observe(msg, kind)           every autopilot message (the battery, from SYS_STATUS)
    poll()                       at each control tick's start and every supervision
                                 period: drains the inbox, applies commands
    holding                      the tick sends neutral and skips the mission while true
    tick_fields(), after_tick()  the tick record's rf part; the state, when due
    service()                    on wall time: a state even when no tick runs
    stats(), close()             the shutdown record; the end

Everything received is checked (onboard/comms/schema.py); malformed and foreign
messages are counted and dropped, and the first few are logged. The formation
needs none of this: the bus only adds.
"""
from __future__ import annotations

import time
from typing import Any

from onboard.comms.bus import BusUnavailable, ZenohBus
from onboard.comms.keys import boat_key, parse_key
from onboard.comms.notices import UnitNotice, UnitNotices, notice_body
from onboard.comms.schema import ForeignMessage, MessageError, decode
from onboard.comms.state_message import NO_BATTERY, state_body
from onboard.comms.swarm_commands import CommandRefused, SwarmCommandState
from onboard.mission.base import MissionCommandError

_LOGGED_DROPS = 50              # drop events written to the log, then only counted
_POSITION_FRESH_S = 3.0         # the autopilot's position must be this recent to return
_RTL_MODE = 11                  # ArduPilot Rover RTL
_STALE_TICK_WALL_S = 1.0        # no tick for this long: publish the state on wall time


class BoatComms:
    def __init__(self, host):
        self.host = host
        cfg = host.cfg
        self.rf = cfg.rf
        self.boat_id = cfg.boat_id
        self.fleet = cfg.rf.fleet
        self.bus = ZenohBus(cfg.rf, sender=cfg.boat_id)
        self.commands = SwarmCommandState(cfg.boat_id, self)
        self.notices = UnitNotices()
        self.peers: dict[int, tuple[dict[str, Any], float]] = {}   # id -> (state body, received wall s)
        self.battery: dict[str, Any] = dict(NO_BATTERY)
        self.state = "closed"
        self.malformed = 0
        self.foreign = 0
        self.commands_applied = 0
        self._logged_drops = 0
        self._period_s = 1.0 / cfg.rf.state_rate_hz
        self._next_state_s: float | None = None
        self._last_record: dict[str, Any] | None = None
        self._last_tick_wall = float("-inf")
        self._last_state_wall = float("-inf")

    # ------------------------------------------------------------------ lifecycle
    def open(self) -> str:
        """Open the session; the bus's state for the start record. A bus that cannot
        open is logged and left off: the boat runs its mission without it."""
        try:
            self.bus.open()
            self.state = "open"
        except BusUnavailable as exc:
            self.state = f"unavailable: {exc}"
            self.host.emit("rf_unavailable", f"RF bus not started: {exc}; running without it", error=str(exc))
        return self.state

    def close(self) -> None:
        self.bus.close()

    def stats(self) -> dict[str, Any]:
        return {"rf_received": self.bus.received, "rf_sent": self.bus.sent, "rf_malformed": self.malformed,
                "rf_foreign": self.foreign, "rf_overflowed": self.bus.overflowed,
                "rf_commands": self.commands_applied, "rf_peers_heard": sorted(self.peers)}

    @property
    def dropped(self) -> int:
        return self.malformed + self.foreign + self.bus.overflowed

    # ------------------------------------------------------------------ hearing
    def observe(self, msg: Any, kind: str) -> None:
        if kind == "SYS_STATUS":
            voltage_mv, remaining = int(msg.voltage_battery), int(msg.battery_remaining)
            self.battery = {"voltage_v": None if voltage_mv in (0, 65535) else voltage_mv / 1000.0,
                            "remaining_pct": remaining if 0 <= remaining <= 100 else None}

    def poll(self) -> None:
        for key, payload, received_wall in self.bus.drain():
            self._receive(key, payload, received_wall)

    def _drop(self, why: str, key: str, foreign: bool) -> None:
        if foreign:
            self.foreign += 1
        else:
            self.malformed += 1
        if self._logged_drops < _LOGGED_DROPS:
            self._logged_drops += 1
            self.host.emit("rf_dropped", None, key=key[:120], reason=why[:200], foreign=foreign)

    def _receive(self, key: str, payload: bytes, received_wall: float) -> None:
        where = parse_key(self.fleet, key)
        if where is None:
            self._drop("not a key of this fleet's key space", key, foreign=True)
            return
        if where.sender == self.boat_id or where.topic == "ack":
            return                           # our own words, and answers meant for the shore
        try:
            message = decode(payload, self.fleet)
        except ForeignMessage as exc:
            self._drop(str(exc), key, foreign=True)
            return
        except MessageError as exc:
            self._drop(str(exc), key, foreign=False)
            return
        if message.sender != where.sender or message.kind != where.topic:
            self._drop(f"a {message.kind} from {message.sender} under {key}", key, foreign=False)
            return
        if message.kind == "command":
            self._command(message.body)
        elif message.kind == "state":
            self.peers[message.sender] = (message.body, received_wall)
        elif message.kind == "notice":
            notice = self.notices.record(message.body, received_wall)
            self.host.emit("unit_notice", f"boat {notice.reported_by}: unit {notice.unit} "
                           f"{'disabled' if notice.disabled else 'back in service'} ({notice.reason})",
                           unit=notice.unit, disabled=notice.disabled, reason=notice.reason,
                           reported_by=notice.reported_by)

    def _command(self, body: dict[str, Any]) -> None:
        answer = self.commands.handle(body)
        if answer is None:
            return
        result, reason, new = answer
        t_s = self._boat_time_s()
        if new:
            self.commands_applied += 1
            self.host.emit("swarm_command", f"swarm command {body['command']} ({body['id']}): {result}"
                           + (f", {reason}" if reason else ""), command=body["command"], id=body["id"],
                           result=result, reason=reason)
        self.bus.publish(boat_key(self.fleet, self.boat_id, "ack"), "ack",
                         {"boat": self.boat_id, "id": body["id"], "command": body["command"],
                          "result": result, "reason": reason, "t_s": t_s})
        if new and result == "accepted" and self._last_record is not None:
            self._publish_state(self._last_record)    # the new swarm state at once, not at the next period

    # ------------------------------------------------------------------ the tick
    @property
    def holding(self) -> bool:
        return self.commands.held

    def swarm_state(self) -> str:
        return "held" if self.commands.held else "returning" if self.commands.returning else "running"

    def tick_fields(self) -> dict[str, Any]:
        now = time.time()
        return {"swarm": self.swarm_state(),
                "rf_peer_age_s": [[peer, round(now - wall, 3)] for peer, (_, wall) in sorted(self.peers.items())
                                  if now - wall <= self.rf.peer_timeout_s]}

    def after_tick(self, now_s: float, record: dict[str, Any]) -> None:
        self._last_record = record
        self._last_tick_wall = time.time()
        if self._next_state_s is None or now_s >= self._next_state_s - 1e-9:
            self._next_state_s = now_s + self._period_s
            self._publish_state(record)

    def service(self) -> None:
        """Wall time: drain, and keep saying how the boat is when no tick runs (link
        down, no telemetry): the shore sees the trouble instead of a silent boat."""
        self.poll()
        now = time.time()
        if (now - self._last_tick_wall > _STALE_TICK_WALL_S and now - self._last_state_wall >= self._period_s):
            record = dict(self._last_record or {"t_s": None, "phase": "waiting"})
            client = self.host.client
            record.update(link=client.link, mode=client.mode_name, armed=client.armed,
                          in_control=client.in_control)
            self._publish_state(record)

    def _publish_state(self, record: dict[str, Any]) -> None:
        host = self.host
        health = {"ticks": host.ticks, "skipped_ticks": host.ticker.skipped,
                  "perception": None if host.perception is None else
                  ("connected" if host.perception_connected else "down"),
                  "bus_dropped": self.dropped, "errors": host.error_count}
        body = state_body(record, boat_id=self.boat_id, name=host.cfg.name, shape=host.mission.formation_shape(),
                          held=self.commands.held, returning=self.commands.returning,
                          battery=self.battery, health=health)
        self.bus.publish(boat_key(self.fleet, self.boat_id, "state"), "state", body)
        self._last_state_wall = time.time()

    def _boat_time_s(self) -> float | None:
        latest = self.host.clock.latest_ms
        return None if latest is None else latest / 1000.0

    # ------------------------------------------------------------------ notices (the fault handling's API)
    def notify_unit_disabled(self, unit: int, disabled: bool, reason: str) -> None:
        """Tell the fleet that `unit` is out of service (or back)."""
        body = notice_body(self.boat_id, unit, disabled, reason, self._boat_time_s())
        self.notices.record(body, time.time())
        self.bus.publish(boat_key(self.fleet, self.boat_id, "notice"), "notice", body)

    def disabled_units(self) -> dict[int, UnitNotice]:
        """The units the fleet has said are disabled (newest notice per unit)."""
        return self.notices.disabled()

    # ------------------------------------------------------------------ CommandActions
    def change_shape(self, shape: str, gains_file: str) -> str:
        try:
            return self.host.mission.change_shape(shape, gains_file)
        except MissionCommandError as exc:
            raise CommandRefused(str(exc)) from None

    def start_return(self) -> str:
        host = self.host
        if not host.client.in_control:
            raise CommandRefused(f"not in control of the autopilot ({host.client.mode_name}); "
                                 "nothing to hand over")
        position_ms, latest_ms = host.telemetry.position_ms, host.clock.latest_ms
        if position_ms is None or latest_ms is None or latest_ms - position_ms > 1000 * _POSITION_FRESH_S:
            raise CommandRefused("the autopilot has no position estimate (no GPS): RTL needs one")
        host.client.hand_over(_RTL_MODE)
        return "asked the autopilot for RTL (its home)"

    def end_return(self) -> None:
        self.host.client.reclaim()

