"""The boat computer as a companion of its autopilot: when to send the heartbeat,
ask for telemetry streams, mode and arming, and link supervision. How each of
these and the per-tick command is written in MAVLink is
onboard/link/autopilot_commands.py (`self.commands`).

Two clocks, each for its own job (DESIGN.md "Time"):
- autopilot time (boat clock, onboard/clock.py) for everything on the control
  tick: the command, the heartbeat while ticking, mode/arm retries. Under the
  simulator's lockstep these then happen at the same simulated instants every run.
- wall time only to supervise the link: "nothing heard from the autopilot for
  heartbeat_timeout_s seconds" is about the radio/cable, which lives in wall
  time, and when the link is down there is no autopilot time at all. The
  silence counts from the later of the last message and the end of our last
  control tick: time the boat spent computing is not time it was listening, and
  under the simulator's lockstep the autopilot answers only once the boat has.

Control policy. The boat process claims the autopilot (wanted mode, armed) at
start, after the link comes back, and after any silence of more than
`_HICCUP_S` (a failsafe may have changed the mode meanwhile), in wall time or
in the autopilot's own time stamps (under the simulator's lockstep a dropped
link can last seconds of autopilot time and a fraction of a wall second). If the
mode changes or the boat is disarmed while the link is healthy (said by two
heartbeats in a row, as the autopilot says a real change), that was a person (RC
mode switch, ground station) or a failsafe the operator must see: the process
logs it, hands the RC channels back and does not fight for control until the
link is lost and regained or the process restarts; if the autopilot returns to
the wanted mode, armed, by itself (a person's switch back), control resumes.
One exception: a change the autopilot's failsafe made (its "GCS/Radio Failsafe"
text, or MAV_STATE_CRITICAL) on a link whose round trip, measured with TIMESYNC,
was over the failsafe time is the link's doing, not a person's: the process says
so, waits until the round trip is back under `reclaim_round_trip_s` and claims
again. What is known of the link's delay (TIMESYNC, the round trip, the failsafe's
own word and its HOLD) is kept in onboard/link/link_delay.py; this module only asks
it whether a mode change was the link's doing and claims again when it says so.

A client that does not take control (the idle mission) never claims: it never
asks for a mode or arming and always hands the RC channels back. When the
mission is over the client stands down (`stand_down`): it asks for HOLD, and
disarms if told to, and never claims again, whatever the link does.

It runs past 400 lines because the control policy is one state machine: claiming,
a loss confirmed by two heartbeats, a hiccup in wall or autopilot time, a hand-over
and a reclaim all read and write the same few fields; split, each half would reach
into the other's state. The encoders it acts through are their own module.
"""
from __future__ import annotations

import time
from collections import deque
from dataclasses import dataclass
from typing import Callable

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.link.config import AutopilotConfig
from onboard.link.autopilot_commands import AutopilotCommands
from onboard.link.link_delay import LinkDelay
from onboard.link.mavlink_connection import MavlinkConnection
from onboard.link.round_trip import RoundTrip

# ArduPilot Rover custom_mode numbers (ArduPilot Rover mode.h / MAVLink ROVER_MODE enum).
ROVER_MODES = {
    0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
    8: "DOCK", 9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED", 16: "INITIALISING",
}
WANTED_MODE = {"steer_throttle": mavlink2.ROVER_MODE_MANUAL, "guided": mavlink2.ROVER_MODE_GUIDED}

MAV_RESULT_NAMES = {
    0: "ACCEPTED", 1: "TEMPORARILY_REJECTED", 2: "DENIED", 3: "UNSUPPORTED", 4: "FAILED",
    5: "IN_PROGRESS", 6: "CANCELLED",
}
COMMAND_NAMES = {
    mavlink2.MAV_CMD_DO_SET_MODE: "set mode",
    mavlink2.MAV_CMD_COMPONENT_ARM_DISARM: "arm",
    mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL: "set message interval",
}

_HICCUP_S = 1.0              # a silence this long (wall or autopilot time) re-enables claiming on its own
_STREAM_CHECK_S = 3.0        # wall seconds to wait for telemetry after asking for it
_WAITING_REPEAT_S = 5.0      # repeat "no heartbeat yet" this often
_LOST_REPEAT_S = 10.0        # repeat "still lost" this often
_WALL_HEARTBEAT_S = 1.0      # heartbeat period when the tick is not running
_STATUSTEXT_KEEP_S = 10.0    # autopilot texts quoted with a refusal


@dataclass
class _Backoff:
    initial_s: float
    max_s: float
    delay_s: float = 0.0
    next_s: float = float("-inf")
    attempts: int = 0

    def due(self, now_s: float) -> bool:
        return now_s >= self.next_s

    def fired(self, now_s: float) -> None:
        self.attempts += 1
        self.delay_s = self.initial_s if self.delay_s == 0.0 else min(self.delay_s * 2.0, self.max_s)
        self.next_s = now_s + self.delay_s

    def reset(self) -> None:
        self.delay_s = 0.0
        self.next_s = float("-inf")
        self.attempts = 0


class AutopilotClient:
    """`emit(event, message, **fields)` receives every event worth logging; `message`
    (or None) is a sentence for the person watching the status lines.

    `steering_telemetry` are the messages the mission's control tick reads (asked
    for at autopilot.stream_rate_hz; a formation boat has no GPS, so it must not keep
    asking for the LOCAL_POSITION_NED that never comes); `extra_streams_hz` are
    more messages at set rates (MAVLink message id -> Hz)."""

    def __init__(self, autopilot: AutopilotConfig, output_mode: str, conn: MavlinkConnection,
                 emit: Callable[..., None], wall_clock: Callable[[], float] = time.monotonic, *,
                 steering_telemetry: tuple[str, ...] = ("ATTITUDE", "LOCAL_POSITION_NED"),
                 extra_streams_hz: dict[int, float] | None = None, takes_control: bool = True):
        self.ap = autopilot
        self.output_mode = output_mode
        self.conn = conn
        self.emit = emit
        self.wall = wall_clock
        self.wanted_mode = WANTED_MODE[output_mode]
        self._steering_telemetry = tuple(steering_telemetry)
        self.extra_streams_hz = dict(extra_streams_hz or {})

        self.link = "waiting"            # waiting | up | lost
        self.started_wall = wall_clock()
        self.last_heartbeat_wall: float | None = None
        self.last_message_wall: float | None = None
        self.lost_since_wall: float | None = None
        self._last_notice_wall = wall_clock()
        self._waiting_notices = 0
        self.mode: int | None = None
        self.armed: bool | None = None
        self.autopilot_type: tuple[int, int] | None = None   # (MAV_TYPE, MAV_AUTOPILOT)

        self.takes_control = takes_control
        self.claiming = takes_control    # trying to get the wanted mode and arming
        self.in_control = False          # wanted mode + armed, and we got it
        self.released = not takes_control   # channels handed back (operator took over, or idle)
        self.standing_down = False       # mission over: HOLD (and disarm), never claim again
        self._disarm_at_end = False
        self._stood_down = False
        self._handing_over: int | None = None   # the mode we asked the autopilot to take over in
        self._unconfirmed_state: tuple[int, bool] | None = None   # (mode, armed) said once, not yet twice
        self._mode_backoff = _Backoff(self.ap.retry_initial_s, self.ap.retry_max_s)
        self._arm_backoff = _Backoff(self.ap.retry_initial_s, self.ap.retry_max_s)

        self._streams_requested_wall: float | None = None
        self._stream_attempts = 0
        self._legacy_streams = False
        self.seen_types: set[str] = set()

        self.last_tick_wall: float | None = None
        # a silence longer than _HICCUP_S since the last heartbeat, for the next one
        self._unheard_since_heartbeat = False
        self._last_boot_ms: int | None = None
        self._last_heartbeat_boat_s: float | None = None
        self._statustexts: deque[tuple[float, int, str]] = deque(maxlen=20)
        self._other_autopilots: set[int] = set()
        self.delay = LinkDelay(self.ap, emit, _STATUSTEXT_KEEP_S)
        self.commands = AutopilotCommands(self.ap, conn, wall_clock)

    # ------------------------------------------------------------------ state
    @property
    def mode_name(self) -> str:
        if self.mode is None:
            return "unknown"
        return ROVER_MODES.get(self.mode, f"mode{self.mode}")

    @property
    def wanted_mode_name(self) -> str:
        return ROVER_MODES[self.wanted_mode]

    @property
    def round_trip(self) -> RoundTrip:
        """The link's round trip as measured so far (onboard/link/round_trip.py)."""
        return self.delay.round_trip

    def is_from_autopilot(self, msg) -> bool:
        return msg.get_srcSystem() == self.ap.system_id and msg.get_srcComponent() == self.ap.component_id

    # ------------------------------------------------------------------ receiving
    def silence_s(self, now: float) -> float | None:
        """How long we have been waiting for the autopilot (None: never heard it)."""
        if self.last_message_wall is None:
            return None
        since = self.last_message_wall if self.last_tick_wall is None else max(self.last_message_wall,
                                                                               self.last_tick_wall)
        return now - since

    def handle_message(self, msg, boat_ms: int | None = None) -> None:
        """Every message from the autopilot (already filtered by system/component id);
        boat_ms is the boat's time as it stands (onboard/clock.py)."""
        now = self.wall()
        if boat_ms is not None:
            self.delay.now_ms = boat_ms
        silence = self.silence_s(now)
        self.last_message_wall = now
        if silence is not None and silence > _HICCUP_S:
            self._unheard_since_heartbeat = True
        boot_ms = getattr(msg, "time_boot_ms", None)
        if isinstance(boot_ms, int):
            if self._last_boot_ms is not None and boot_ms - self._last_boot_ms > _HICCUP_S * 1000:
                self._unheard_since_heartbeat = True
            self._last_boot_ms = boot_ms
        kind = msg.get_type()
        self.seen_types.add(kind)
        if kind == "HEARTBEAT":
            hiccup, self._unheard_since_heartbeat = self._unheard_since_heartbeat, False
            self._on_heartbeat(msg, now, hiccup=hiccup)
        elif kind == "COMMAND_ACK":
            self._on_ack(msg)
        elif kind == "STATUSTEXT":
            self._on_statustext(msg, now)
        elif kind == "TIMESYNC":
            self.delay.on_timesync(msg)

    def handle_other_heartbeat(self, msg, source: str) -> None:
        """A HEARTBEAT from another system: another vehicle's autopilot on this link
        (a wrong SYSID_THISMAV or autopilot.system_id) is said once per system."""
        system = msg.get_srcSystem()
        if (system == self.ap.system_id or system in self._other_autopilots
                or msg.autopilot == mavlink2.MAV_AUTOPILOT_INVALID):
            return
        self._other_autopilots.add(system)
        self.emit("other_autopilot", f"heard system {system} at {source}; this boat's autopilot is "
                  f"system {self.ap.system_id} (autopilot.system_id; SYSID_THISMAV on the autopilot)",
                  system_id=system, source=source, expected_system_id=self.ap.system_id)

    def handle_statustext_any_component(self, msg) -> None:
        """STATUSTEXT from other components of the autopilot's system (e.g. a GPS)."""
        self._on_statustext(msg, self.wall())

    def _on_heartbeat(self, msg, now: float, hiccup: bool) -> None:
        self.last_heartbeat_wall = now
        kind = (msg.type, msg.autopilot)
        if kind != self.autopilot_type:
            self.autopilot_type = kind
            if msg.autopilot != mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA:
                self.emit("autopilot_not_ardupilot", f"warning: autopilot reports MAV_AUTOPILOT {msg.autopilot}, "
                          "not ArduPilot; mode numbers are ArduPilot Rover's", autopilot=msg.autopilot)
        came_up = self.link != "up"
        if came_up:
            was = self.link
            self.link = "up"
            lost_for = (now - self.lost_since_wall) if self.lost_since_wall is not None else None
            self.lost_since_wall = None
            if was == "waiting":
                self.emit("link_up", f"autopilot found at {self.ap.url} (system {self.ap.system_id})",
                          url=self.ap.url)
            else:
                self.emit("link_regained", f"autopilot link regained after {lost_for:.1f} s; "
                          "re-requesting streams, re-checking mode and arming", lost_s=round(lost_for, 3))
            self.request_streams()
        # The mode and arming this heartbeat reports come first: every decision below
        # must see the autopilot as it is now (a failsafe may have changed it while
        # we could not hear it), not as it was before the silence.
        mode = int(msg.custom_mode)
        armed = bool(msg.base_mode & mavlink2.MAV_MODE_FLAG_SAFETY_ARMED)
        self.delay.heard_heartbeat(msg.system_status == mavlink2.MAV_STATE_CRITICAL)
        if self._unconfirmed_loss(mode, armed, came_up or hiccup):
            return
        changed = mode != self.mode or armed != self.armed
        if changed:
            old_mode, old_armed = self.mode_name, self.armed
            self.mode, self.armed = mode, armed
            self.emit("autopilot_state", f"autopilot: {self.mode_name}, {'armed' if armed else 'disarmed'}",
                      mode=self.mode_name, armed=armed, previous_mode=old_mode, previous_armed=old_armed)
        if came_up or hiccup:
            self._claim_again()
        elif changed:
            self._check_control()

    def _unconfirmed_loss(self, mode: int, armed: bool, reclaiming: bool) -> bool:
        """True if this heartbeat would take control from us and is the first to say so.

        ArduPilot sends a heartbeat at once when its mode changes and then one a
        second, so a real change away from the wanted mode or arming is said twice
        in a row within a second; a single heartbeat that says it between two that
        do not (a forged or replayed packet) must not make the boat let go and
        then take control again."""
        state = (mode, armed)
        losing = (self.in_control and not reclaiming and not self.standing_down
                  and state != (self.wanted_mode, True) and mode != self._handing_over)
        if losing and self._unconfirmed_state != state:
            self._unconfirmed_state = state
            return True
        self._unconfirmed_state = None
        return False

    def _on_ack(self, msg) -> None:
        command, result = int(msg.command), int(msg.result)
        name = COMMAND_NAMES.get(command, f"command {command}")
        if command == mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL:
            if result != mavlink2.MAV_RESULT_ACCEPTED and not self._legacy_streams:
                self._legacy_streams = True
                self.emit("streams_fallback", "autopilot refused SET_MESSAGE_INTERVAL "
                          f"({MAV_RESULT_NAMES.get(result, result)}); using REQUEST_DATA_STREAM",
                          result=MAV_RESULT_NAMES.get(result, result))
                self.commands.send_legacy_stream_requests()
            return
        if result in (mavlink2.MAV_RESULT_ACCEPTED, mavlink2.MAV_RESULT_IN_PROGRESS):
            self.emit("command_accepted", None, command=name)
            return
        if command == mavlink2.MAV_CMD_DO_SET_MODE and result == mavlink2.MAV_RESULT_UNSUPPORTED:
            self.commands.set_mode_legacy = True   # DO_SET_MODE unsupported -> SET_MODE message
        texts = self.recent_statustexts()
        why = f"; autopilot says: {' | '.join(texts)}" if texts else ""
        self.emit("command_refused", f"autopilot refused {name}: {MAV_RESULT_NAMES.get(result, result)}{why}",
                  command=name, result=MAV_RESULT_NAMES.get(result, result), statustext=texts)

    def _on_statustext(self, msg, now: float) -> None:
        text = msg.text if isinstance(msg.text, str) else msg.text.decode("utf-8", "replace")
        text = text.rstrip("\x00").strip()
        self._statustexts.append((now, int(msg.severity), text))
        self.delay.heard_text(text, now)
        # Severity <= WARNING (4) goes to the screen; everything goes to the log.
        self.emit("autopilot_text", f"autopilot: {text}" if msg.severity <= 4 else None,
                  severity=int(msg.severity), text=text)

    def recent_statustexts(self) -> list[str]:
        now = self.wall()
        return [t for (w, _, t) in self._statustexts if now - w <= _STATUSTEXT_KEEP_S]

    # ------------------------------------------------------------------ control claim
    def _claim_again(self) -> None:
        if not self.takes_control or self.standing_down:
            return
        self.delay.hold = None
        self._handing_over = None
        self.claiming = True
        self.released = False
        self._mode_backoff.reset()
        self._arm_backoff.reset()
        self._check_control()

    def _check_control(self) -> None:
        if not self.takes_control or self.standing_down:
            return
        ok_mode = self.mode == self.wanted_mode
        ok = self.link == "up" and ok_mode and bool(self.armed)
        if ok:
            self.claiming = False         # nothing to claim: we have it
        if ok and not self.in_control:
            self.in_control = True
            self.released = False
            self._mode_backoff.reset()
            self._arm_backoff.reset()
            self.emit("in_control", f"in control: {self.mode_name}, armed; sending "
                      f"{self.output_mode} commands", mode=self.mode_name)
        elif not ok and self.in_control:
            self.in_control = False
            if self.link == "up" and not self.claiming and self.mode == self._handing_over:
                self.released = True
                self.emit("handed_over", f"autopilot now {self.mode_name}, as asked: RC channels handed "
                          "back until control is claimed again", mode=self.mode_name)
            elif self.link == "up" and not self.claiming:
                # The link is fine, so a person or a failsafe did this: step back.
                self.released = True
                if not self.delay.hold_failsafe(self.wall(), self.mode_name, self.armed):
                    self._emit_taken_over()

    def _emit_taken_over(self) -> None:
        self.emit("control_taken_over",
                  f"autopilot now {self.mode_name}, {'armed' if self.armed else 'disarmed'}: "
                  "not asking for control back (operator or failsafe); RC channels handed back "
                  f"until the autopilot is {self.wanted_mode_name} and armed again, the link is "
                  "lost and regained, or the boat process restarts",
                  mode=self.mode_name, armed=self.armed)

    def _service_failsafe_hold(self) -> None:
        """After a failsafe on a live link: claim again once the delay explains it."""
        verdict = self.delay.service_hold(self.mode_name, self.wanted_mode_name)
        if verdict == "reclaim":
            self._claim_again()
        elif verdict == "takeover":
            self._emit_taken_over()

    def stand_down(self, disarm: bool) -> None:
        """The mission is over: from now on ask for HOLD (then disarm, if `disarm`),
        hand the channels back and never claim again."""
        if self.standing_down:
            return
        self.standing_down = True
        self.delay.hold = None
        self._disarm_at_end = disarm
        self.claiming = False
        self.in_control = False
        self.released = True
        self._mode_backoff.reset()
        self._arm_backoff.reset()

    def end_of_mission(self, action: str) -> None:
        """The mission has announced its end; `action` is the config's `mission_end`."""
        if action == "continue" or self.standing_down:
            return
        disarm = action == "hold_disarm"
        self.stand_down(disarm)
        self.emit("standing_down", "mission over: asking the autopilot for HOLD"
                  + (" and disarming" if disarm else "") + f" (mission_end: {action})", mission_end=action)

    def _service_stand_down(self, now_s: float) -> None:
        hold = mavlink2.ROVER_MODE_HOLD
        if self.mode != hold:
            if self._mode_backoff.due(now_s):
                self._mode_backoff.fired(now_s)
                self.commands.send_set_mode(hold)
            return
        if self._disarm_at_end and self.armed:
            if self._arm_backoff.due(now_s):
                self._arm_backoff.fired(now_s)
                self.commands.send_arm(False)
            return
        if not self._stood_down:
            self._stood_down = True
            self.emit("stood_down", f"autopilot in HOLD, {'armed' if self.armed else 'disarmed'}: "
                      "the mission is over; restart the boat process to run it again",
                      mode=self.mode_name, armed=self.armed)

    def service(self, now_s: float) -> None:
        """Per tick (boat time): retry mode / arming while claiming (or standing down)."""
        if self.link == "up" and self.standing_down and self.mode is not None:
            self._service_stand_down(now_s)
            return
        if self.delay.hold is not None and self.link == "up" and self.delay.now_ms is not None:
            self._service_failsafe_hold()
        if self.link != "up" or not self.claiming or self.mode is None:
            return
        if self.mode != self.wanted_mode:
            if not self.ap.manage_mode:
                return
            if self._mode_backoff.due(now_s):
                self._mode_backoff.fired(now_s)
                self.commands.send_set_mode(self.wanted_mode)
                if self._mode_backoff.attempts in (1, 4) or self._mode_backoff.attempts % 10 == 0:
                    self.emit("set_mode", f"asking autopilot for {self.wanted_mode_name} "
                              f"(attempt {self._mode_backoff.attempts})", mode=self.wanted_mode_name,
                              attempt=self._mode_backoff.attempts)
            return
        if not self.armed and self.ap.auto_arm and self._arm_backoff.due(now_s):
            self._arm_backoff.fired(now_s)
            self.commands.send_arm(True)
            if self._arm_backoff.attempts in (1, 4) or self._arm_backoff.attempts % 10 == 0:
                self.emit("arm", f"arming (attempt {self._arm_backoff.attempts})",
                          attempt=self._arm_backoff.attempts)

    # ------------------------------------------------------------------ supervision (wall time)
    def supervise(self) -> None:
        """Called every ~0.2 s of wall time by the app."""
        now = self.wall()
        timeout = self.ap.heartbeat_timeout_s
        if self.link == "waiting":
            # First notice after one heartbeat timeout, then every few seconds.
            wait_s = _WAITING_REPEAT_S if self._waiting_notices else timeout
            if now - self._last_notice_wall >= wait_s:
                self._waiting_notices += 1
                self._last_notice_wall = now
                waited = now - self.started_wall
                hint = self.conn.silence_hint()
                self.emit("no_heartbeat", f"no heartbeat from autopilot at {self.ap.url} yet "
                          f"(waited {waited:.0f} s{'; ' + hint if hint else ''}); still trying",
                          waited_s=round(waited, 1), port_unreachable=bool(self.conn.refused))
        elif self.link == "up":
            silence = self.silence_s(now)
            if silence is not None and silence > timeout:
                self.link = "lost"
                self.lost_since_wall = self.last_message_wall
                self._last_notice_wall = now
                self.in_control = False
                if self.takes_control and not self.standing_down:
                    self.claiming = True
                    self.released = False
                self._streams_requested_wall = None
                self.emit("link_lost", f"autopilot link lost, retrying (nothing heard for "
                          f"{silence:.1f} s)", timeout_s=timeout)
            elif self._streams_requested_wall is not None and not self.has_required_telemetry():
                if now - self._streams_requested_wall > _STREAM_CHECK_S:
                    missing = [t for t in self.steering_telemetry() if t not in self.seen_types]
                    self._legacy_streams = self._legacy_streams or self._stream_attempts >= 1
                    self.emit("streams_missing", f"no {', '.join(missing)} from the autopilot yet; "
                              "asking again" + (" (also with REQUEST_DATA_STREAM)" if self._legacy_streams else ""),
                              missing=missing)
                    self.request_streams()
        elif self.link == "lost":
            if now - self._last_notice_wall >= _LOST_REPEAT_S:
                self._last_notice_wall = now
                self.emit("link_still_lost", f"still no heartbeat from autopilot at {self.ap.url} "
                          f"(lost {now - self.lost_since_wall:.0f} s ago); retrying",
                          lost_s=round(now - self.lost_since_wall, 1))
        # Heartbeat on wall time while the tick is not running (no telemetry, link down).
        ticking = self.last_tick_wall is not None and now - self.last_tick_wall < _WALL_HEARTBEAT_S
        if not ticking and now - self.commands.heartbeat_sent_wall >= _WALL_HEARTBEAT_S:
            self.commands.send_heartbeat()

    def steering_telemetry(self) -> tuple[str, ...]:
        """The messages the control tick reads (asked for at stream_rate_hz)."""
        return self._steering_telemetry

    def has_required_telemetry(self) -> bool:
        return all(kind in self.seen_types for kind in self.steering_telemetry())

    # ------------------------------------------------------------------ asking (encoded by autopilot_commands.py)
    def request_streams(self) -> None:
        self._streams_requested_wall = self.wall()
        self._stream_attempts += 1
        self.commands.request_streams(self.steering_telemetry(), self.extra_streams_hz,
                                      legacy=self._legacy_streams)

    def after_tick(self, now_s: float) -> None:
        """Extras of a tick, sent after its command so the command is the step's first answer."""
        self.last_tick_wall = self.wall()
        self.delay.now_ms = round(now_s * 1000)
        if self._last_heartbeat_boat_s is None or now_s - self._last_heartbeat_boat_s >= 1.0 - 1e-9:
            self._last_heartbeat_boat_s = now_s
            self.commands.send_heartbeat()
        if self.delay.request_due(now_s):
            self.commands.send_timesync(self.delay.round_trip.request(self.delay.now_ms))
        self.delay.after_requests()
        self.service(now_s)

    def on_reboot(self) -> None:
        """The autopilot restarted: its streams and mode are back to defaults, and
        what it said of its mode and arming before does not hold any more."""
        self._last_heartbeat_boat_s = None
        self.delay.on_reboot()
        self.mode = self.armed = None
        self._unconfirmed_state = None
        self.emit("autopilot_reboot", "autopilot rebooted (its time went backwards); "
                  "re-requesting streams, re-checking mode and arming")
        self._claim_again()
        self.request_streams()

    def send_hold(self) -> None:
        self.commands.send_set_mode(mavlink2.ROVER_MODE_HOLD)

    def hand_over(self, custom_mode: int) -> None:
        """Ask the autopilot to take over in `custom_mode` (a swarm command's RTL):
        once it reports that mode, the RC channels are handed back, with no claim to
        control until `reclaim`."""
        self._handing_over = custom_mode
        self.commands.send_set_mode(custom_mode)

    def reclaim(self) -> None:
        """Claim the wanted mode and arming again (after a hand-over)."""
        self._claim_again()
