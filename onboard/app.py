"""`scarab boat --config FILE`: the onboard process of one boat (asyncio).

Wiring only; the decisions live in the modules it connects:
  link (MavlinkConnection: one non-blocking reader on the UDP socket)
    -> clock (autopilot time -> boat time, control ticks)
    -> telemetry (own state) -> mission (ILOS waypoints) -> output (controllers / velocity)
    -> autopilot client (one command per tick, heartbeat, mode, arming)
or, for mission.type formation,
  perception stream (TCP, drained at the start of every tick) -> neighbour table
    + ATTITUDE only (heading, yaw rate; never a position) -> formation mission
    -> heading loop + open-loop throttle -> RC override
or, for mission.type dock,
  perception stream `frame` packets (drained at the start of every tick, then every
    frame processed in the tick, synchronously) -> localiser (onboard/localisation.py:
    vision pipeline -> cube fixes -> EKF, with ATTITUDE and GPS, when there is one)
    -> dock mission -> heading loop + open-loop throttle -> RC override
and writes a JSON-lines log: one line per control tick plus events (schema in
docs/boat-process.md). Exit codes: 0 clean stop (SIGINT/SIGTERM), 1 failure
that is not the configuration's fault, 2 bad configuration.
"""
from __future__ import annotations

import argparse
import asyncio
import json
import math
import signal
import sys
import time
import traceback
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.clock import AutopilotClock, BoundaryInputs, ControlTicker
from onboard.config import BoatConfig, ConfigError, load_config
from onboard.control.output import RcOverrideCommand, VelocityCommand, make_output
from onboard.control.own_state import AttitudeState
from onboard.link.autopilot_client import AutopilotClient
from onboard.link.mavlink_connection import LinkOpenError, MavlinkConnection
from onboard.link.telemetry import TelemetryState, message_time_ms
from onboard.mission.waypoints import WaypointMission

COMPANION_COMPONENT_ID = 191   # MAV_COMP_ID_ONBOARD_COMPUTER
LOG_SCHEMA = 3
# Frames waiting for the tick: if a tick ever finds more than this (a stalled process),
# the oldest are dropped (counted) rather than processed late.
_MAX_QUEUED_FRAMES = 64
_SUPERVISE_PERIOD_S = 0.2
_ERROR_PRINT_EVERY_S = 5.0
_BAD_RECORD_EVENTS_MAX = 50    # log at most this many bad-record events (then only count them)
# Heading history kept for the rotation compensation of neighbour records: well past
# any perception.max_age_s that makes sense (records older than that are dropped).
_HEADING_HISTORY_MIN_MS = 2000


def _r(value, digits: int = 4):
    """Round for the log; NaN/inf become null (JSON has no NaN)."""
    if value is None:
        return None
    if isinstance(value, float):
        return round(value, digits) if math.isfinite(value) else None
    return value


class JsonLinesLog:
    """Structured run log. Buffered writes, flushed by the app at least every
    log.flush_interval_s (<= 1 s) and after every event, so a crash loses at most
    the last second of ticks."""

    def __init__(self, path: Path):
        path.parent.mkdir(parents=True, exist_ok=True)
        self.path = path
        self.file = open(path, "a", encoding="utf-8", buffering=1 << 16)

    def write(self, record: dict) -> None:
        self.file.write(json.dumps(record, separators=(",", ":"), allow_nan=False) + "\n")

    def flush(self) -> None:
        self.file.flush()

    def close(self) -> None:
        self.file.flush()
        self.file.close()


class MissionClient(AutopilotClient):
    """The autopilot client, told which telemetry the mission needs: a formation boat
    has no GPS, so it must not keep asking for the LOCAL_POSITION_NED that never
    comes (those requests, sent off the tick, would also count as early lockstep
    answers in the simulator)."""

    def __init__(self, cfg: BoatConfig, conn: MavlinkConnection, emit, required_telemetry: tuple[str, ...],
                 extra_streams_hz: dict[int, float] | None = None):
        super().__init__(cfg, conn, emit)
        self.required_telemetry = required_telemetry
        self.extra_streams_hz = dict(extra_streams_hz or {})

    def steering_telemetry(self) -> tuple[str, ...]:
        return self.required_telemetry

    def request_streams(self) -> None:
        super().request_streams()
        for msg_id, rate_hz in self.extra_streams_hz.items():
            self._command_long(mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, msg_id, int(round(1e6 / rate_hz)))


def load_formation_design(cfg: BoatConfig):
    """The gains file of a formation mission (checked once already by load_config;
    read again here because the process uses it). ConfigError if it went bad since."""
    from onboard.formation.gain_design import GainDesignError, load_gains
    try:
        return load_gains(cfg.mission.gains_file)
    except GainDesignError as exc:
        raise ConfigError(f"{cfg.source_file}: mission.formation.gains_file: {exc}") from None


class BoatProcess:
    def __init__(self, cfg: BoatConfig, log: JsonLinesLog, loop: asyncio.AbstractEventLoop,
                 formation_design=None):
        self.cfg = cfg
        self.log = log
        self.loop = loop
        self.period_ms = int(round(cfg.control.period_s * 1000))
        self.clock = AutopilotClock(self.period_ms)
        self.ticker = ControlTicker(self.period_ms)
        self._settle_timer: asyncio.TimerHandle | None = None
        self.telemetry = TelemetryState()
        self.stream = None
        self.neighbours = None
        self.headings = None
        self._bad_records = 0
        self._bad_record_events = 0
        self.localiser = None           # dock: frames + IMU (+ GPS) -> EKF
        self.front_end = None           # formation with camera frames: neighbours from pixels
        self._frames: list = []         # frame packets waiting for the tick
        self.dropped_frames = 0
        self._tick_frames = 0
        self._tick_fixes: list = []
        self._tick_detect_ms = 0.0
        self._gps = None
        if cfg.is_dock:
            from onboard.localisation import GpsFixReader, Localiser, VisionFrontEnd
            from onboard.mission.dock import DockMission
            from onboard.perception.stream_client import PerceptionStreamClient
            self.mission = DockMission(cfg.mission.dock)
            est = cfg.estimation
            self.localiser = Localiser(VisionFrontEnd(cfg.vision, cfg.boat_id), est.ekf, est.ewma,
                                       gps_only_baseline=est.gps_only_baseline)
            self._gps = GpsFixReader()
            self.stream = PerceptionStreamClient(cfg.perception.url, self.emit, self.error)
            self.stream.subscribe("frame", self._on_frame)
        elif cfg.is_formation:
            from onboard.mission.formation import FormationMission
            from onboard.perception.attitude_history import AttitudeHistory
            from onboard.perception.neighbours import NeighbourTable
            from onboard.perception.record import records_from_packet
            from onboard.perception.stream_client import PerceptionStreamClient
            design = formation_design if formation_design is not None else load_formation_design(cfg)
            speed = cfg.control.speed
            self.mission = FormationMission(design, cfg.boat_id, dict(cfg.mission.control_overrides),
                                            reverse_thrust=speed.throttle_min < 0.0 and speed.feedforward[0][1] < 0.0)
            self.neighbours = NeighbourTable(own_id=cfg.boat_id)
            self._records_from_packet = records_from_packet
            keep_ms = max(_HEADING_HISTORY_MIN_MS, int(round(4000 * cfg.perception.max_age_s)))
            self.headings = AttitudeHistory(keep_ms)
            self.stream = PerceptionStreamClient(cfg.perception.url, self.emit, self.error)
            self.stream.subscribe("observations", self._on_observations)
            self.stream.subscribe("frame", self._on_frame)    # `camera` fidelity / a camera service
        else:
            self.mission = WaypointMission(cfg.mission)
        self.required_telemetry = self.mission.REQUIRED_TELEMETRY
        self.inputs = BoundaryInputs(self.required_telemetry, self.period_ms)
        self.output = make_output(cfg.output_mode, cfg.control)
        self.conn = MavlinkConnection(cfg.autopilot.url, cfg.boat_id, COMPANION_COMPONENT_ID,
                                      on_message=self._on_message, on_batch=self._on_batch)
        # The dock's localiser takes every GNSS fix (GPS_RAW_INT) once; 5 Hz is a u-blox
        # M8's default navigation rate and the emulator's SIM_GPS_HZ.
        extra = {mavlink2.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0} if cfg.is_dock else None
        self.client = MissionClient(cfg, self.conn, self.emit, self.required_telemetry, extra)
        self.latest_ap_ms: int | None = None
        self.last_tick_ms: int | None = None
        self.ticks = 0
        self.mission_complete_logged = False
        self._last_error_print = float("-inf")
        self.stopping = asyncio.Event()

    # ------------------------------------------------------------------ events and status
    def emit(self, event: str, message: str | None = None, **fields) -> None:
        record = {"type": "event", "event": event, "wall_s": round(time.time(), 3),
                  "t_s": None if self.clock.latest_ms is None else self.clock.latest_ms / 1000.0}
        if message:
            record["message"] = message
        record.update({k: _r(v) for k, v in fields.items()})
        self.log.write(record)
        self.log.flush()
        if message:
            self.status(message)

    def status(self, message: str) -> None:
        print(f"[{self.cfg.name}] {message}", flush=True)

    def error(self, where: str, exc: BaseException) -> None:
        self.log.write({"type": "event", "event": "error", "wall_s": round(time.time(), 3),
                        "where": where, "error": f"{type(exc).__name__}: {exc}",
                        "traceback": traceback.format_exc()})
        self.log.flush()
        now = time.monotonic()
        if now - self._last_error_print >= _ERROR_PRINT_EVERY_S:
            self._last_error_print = now
            self.status(f"error in {where}: {type(exc).__name__}: {exc} (details in {self.log.path})")

    # ------------------------------------------------------------------ receiving
    def _on_message(self, msg) -> None:
        try:
            if not self.client.is_from_autopilot(msg):
                if msg.get_type() == "STATUSTEXT" and msg.get_srcSystem() == self.cfg.autopilot.system_id:
                    self.client.handle_statustext_any_component(msg)
                return
            ap_ms = message_time_ms(msg)
            boat_ms = None
            if ap_ms is not None:
                boat_ms, rebooted = self.clock.observe(ap_ms)
                self.latest_ap_ms = ap_ms
                if rebooted:
                    self.telemetry.reset()
                    self.inputs.reset()
                    if self.neighbours is not None:
                        self.neighbours.clear()
                        self.headings.clear()
                    if self.localiser is not None:
                        self.localiser.reset()
                        self._gps.reset()
                    if self.front_end is not None:
                        self.front_end.reset()
                    self._frames.clear()
                    self.client.on_reboot()
            self.telemetry.update(msg, boat_ms)
            if boat_ms is not None:
                self.inputs.observe(msg.get_type(), boat_ms)
            kind = msg.get_type()
            if boat_ms is not None and kind == "ATTITUDE":
                if self.headings is not None:
                    self.headings.add(boat_ms, float(msg.roll), float(msg.pitch), float(msg.yaw))
                if self.localiser is not None:
                    self.localiser.add_attitude(boat_ms, float(msg.roll), float(msg.pitch), float(msg.yaw),
                                                float(msg.yawspeed))
                elif self.front_end is not None:
                    self.front_end.add_attitude(boat_ms, float(msg.roll), float(msg.pitch), float(msg.yaw))
            if self._gps is not None:
                self._on_gps_message(msg, kind, boat_ms)
            self.client.handle_message(msg)
        except Exception as exc:  # one bad message must not stop the reader
            self.error(f"handling {msg.get_type()}", exc)

    def _on_observations(self, packet) -> None:
        """An `observations` packet from the perception stream -> the neighbour table.
        Its capture time is on the autopilot clock; the boat clock adds the reboot offset."""
        records, problems = self._records_from_packet(packet.header, self.clock.offset_ms)
        self.neighbours.update(records)
        if problems:
            self._bad_records += len(problems)
            if self._bad_record_events < _BAD_RECORD_EVENTS_MAX:
                self._bad_record_events += 1
                first = self._bad_record_events == 1
                self.emit("perception_bad_records",
                          f"ignoring bad neighbour records from the perception stream: {problems[0]}"
                          if first else None, problems=problems[:5], count=len(problems))

    def _on_frame(self, packet) -> None:
        """A `frame` packet: queued for the next tick, which processes every queued frame
        before it computes (deterministic under lockstep: the simulator sends the frames
        of an instant before that instant's telemetry)."""
        self._frames.append(packet)
        if len(self._frames) > _MAX_QUEUED_FRAMES:
            del self._frames[0]
            self.dropped_frames += 1

    def _on_gps_message(self, msg, kind: str, boat_ms: int | None) -> None:
        """GNSS for the dock's localiser: the local-frame origin from a GLOBAL_POSITION_INT /
        LOCAL_POSITION_NED pair of one instant, then each new GPS_RAW_INT fix once."""
        gps = self._gps
        if kind == "GLOBAL_POSITION_INT":
            gps.global_position(int(msg.time_boot_ms), int(msg.lat), int(msg.lon))
        elif kind == "LOCAL_POSITION_NED":
            gps.local_position(int(msg.time_boot_ms), float(msg.x), float(msg.y))
        elif kind == "GPS_RAW_INT" and self.clock.latest_ms is not None:
            fix = gps.raw_fix(int(msg.fix_type), int(msg.lat), int(msg.lon), int(msg.time_usec),
                              int(msg.vel), int(msg.cog), self.latest_ap_ms, self.clock.offset_ms)
            if fix is not None:
                self.localiser.add_gps(fix.time_s, fix.north_m, fix.east_m,
                                       vel_north_mps=fix.vel_north_mps, vel_east_mps=fix.vel_east_mps)

    def _process_frames(self) -> None:
        """Every frame received since the last tick, in arrival order, synchronously."""
        frames, self._frames = self._frames, []
        self._tick_frames = len(frames)
        self._tick_fixes = []
        self._tick_detect_ms = 0.0
        if not frames:
            return
        if self.localiser is None and self.front_end is None:
            from onboard.localisation import VisionFrontEnd
            from onboard.perception.vision import VisionConfig
            self.front_end = VisionFrontEnd(self.cfg.vision or VisionConfig(), self.cfg.boat_id)
            if self.telemetry.attitude is not None:    # so the first frames find an attitude
                heading, _ = self.telemetry.attitude
                self.front_end.add_attitude(self.telemetry.attitude_ms, 0.0, 0.0, heading)
        for packet in frames:
            try:
                if self.localiser is not None:
                    out = self.localiser.process_packet(packet, self.clock.offset_ms)
                else:
                    out = self.front_end.process_packet(packet, self.clock.offset_ms)
            except Exception as exc:          # a frame must never stop the tick
                self.error("camera frame", exc)
                continue
            if out.result is None:
                continue
            self._tick_detect_ms += out.result.detect_ms
            fix = out.cube_fix
            if fix is not None:
                self._tick_fixes.append(fix)
            if out.neighbours and self.neighbours is not None:
                self.neighbours.update(out.neighbours)

    def _fresh_ms(self) -> int | None:
        """Oldest stamp of the telemetry the next tick waits for (onboard/clock.py tick rule)."""
        return self.inputs.fresh_ms(self.ticker.next_ms)

    def _on_batch(self) -> None:
        """After the reader drained the socket: run the control tick if one is due."""
        try:
            tick_ms = self.ticker.poll(self._fresh_ms(), self.clock.latest_ms)
            if tick_ms is None:
                if self._settle_timer is None and self.ticker.crossed(self.clock.latest_ms):
                    self._settle_timer = self.loop.call_later(self.inputs.settle_s(self.ticker.next_ms),
                                                              self._settled)
                return
        except Exception as exc:
            self.error("control clock", exc)
            return
        self._cancel_settle()
        self.control_tick(tick_ms)

    def _cancel_settle(self) -> None:
        if self._settle_timer is not None:
            self._settle_timer.cancel()
            self._settle_timer = None

    def _settled(self) -> None:
        """Time crossed a boundary without the mission's telemetry of that instant: tick
        with what we have."""
        self._settle_timer = None
        try:
            tick_ms = (self.ticker.poll(self._fresh_ms(), self.clock.latest_ms)
                       or self.ticker.force(self.clock.latest_ms))
        except Exception as exc:
            self.error("control clock", exc)
            return
        if tick_ms is not None:
            with self.conn.bundle():
                self.control_tick(tick_ms)

    # ------------------------------------------------------------------ the control tick
    def control_tick(self, tick_ms: int) -> None:
        if self.stream is not None:
            # The determinism contract (onboard/perception/stream_client.py): everything
            # the simulator sent before this instant's telemetry is read before we compute.
            try:
                self.stream.drain()
            except Exception as exc:
                self.error("perception stream", exc)
            self._process_frames()
        now_s = tick_ms / 1000.0
        period_s = self.cfg.control.period_s
        if self.last_tick_ms is None:
            dt_s = period_s
        else:
            # After a gap, integrate at most two periods: the controllers must not
            # take one giant step for time they did not watch.
            dt_s = min(max((tick_ms - self.last_tick_ms) / 1000.0, 0.0), 2.0 * period_s)
        self.last_tick_ms = tick_ms
        self.ticks += 1
        if self.cfg.is_dock:
            self._dock_tick(tick_ms, now_s, dt_s)
        elif self.cfg.is_formation:
            self._formation_tick(tick_ms, now_s, dt_s)
        else:
            self._waypoint_tick(tick_ms, now_s, dt_s)

    def _send(self, cmd, now_s: float) -> None:
        try:
            # One datagram per tick (the reader's bundle, or the settle timer's).
            self.client.send_command(cmd, self.latest_ap_ms or 0)
            self.client.after_tick(now_s)
            # Out now, not when the reader's bundle closes: the tick's log line is
            # then written while the simulator (or the autopilot) already has it.
            self.conn.flush_bundle()
        except Exception as exc:
            self.error("sending command", exc)

    def _waypoint_tick(self, tick_ms: int, now_s: float, dt_s: float) -> None:
        cfg = self.cfg
        state = self.telemetry.own_state()
        status = None
        try:
            ready = (self.client.in_control and state is not None
                     and state.age_s(now_s) <= cfg.control.stale_after_s)
            if ready:
                status = self.mission.step(state, dt_s)
                if status.active:
                    cmd = self.output.command(status.heading_cmd_rad, status.speed_cmd_mps, state, dt_s)
                else:
                    cmd = self.output.neutral()
            elif self.client.released:
                cmd = self.output.release()
            else:
                cmd = self.output.neutral()
        except Exception as exc:
            self.error("control tick", exc)
            ready = False
            cmd = self.output.neutral()
        self._send(cmd, now_s)
        self._log_tick(tick_ms, state, status, cmd, ready)
        if status is not None and status.complete and not self.mission_complete_logged:
            self.mission_complete_logged = True
            self.emit("mission_complete", f"mission complete at t={now_s:.1f} s; "
                      + ("holding at the last waypoint" if cfg.mission.at_end == "hold" else "stopped"),
                      at_end=cfg.mission.at_end)

    def _attitude(self) -> AttitudeState | None:
        """Heading and yaw rate of the latest ATTITUDE: everything a formation tick may
        know about its own boat (it never reads a position: there is none without GPS)."""
        if self.telemetry.attitude is None:
            return None
        heading, rate = self.telemetry.attitude
        return AttitudeState(heading_rad=heading, yaw_rate_radps=rate,
                             time_s=self.telemetry.attitude_ms / 1000.0)

    def _formation_tick(self, tick_ms: int, now_s: float, dt_s: float) -> None:
        cfg = self.cfg
        attitude = self._attitude()
        status = None
        neighbours: dict = {}
        try:
            records = self.neighbours.fresh(now_s, cfg.perception.max_age_s,
                                            None if attitude is None else attitude.heading_rad,
                                            self.headings)
            # the formation mission takes body-frame positions (x, y) only
            neighbours = {j: (r.x_fwd_m, r.y_stbd_m) for j, r in records.items()}
            ready = self._steering_ready(attitude, now_s)
            if ready:
                status = self.mission.step(attitude, neighbours, now_s)
            cmd = self._open_loop_command(ready, status, attitude, dt_s)
        except Exception as exc:
            self.error("control tick", exc)
            ready = False
            status = None
            cmd = self.output.neutral()
        self._send(cmd, now_s)
        self._log_formation_tick(tick_ms, attitude, neighbours, status, cmd, ready)

    def _steering_ready(self, attitude: AttitudeState | None, now_s: float) -> bool:
        """In control, with an attitude fresh enough to steer on (formation, dock)."""
        return (self.client.in_control and attitude is not None
                and attitude.age_s(now_s) <= self.cfg.control.stale_after_s)

    def _open_loop_command(self, ready: bool, status, attitude, dt_s: float):
        """The command of a mission that steers to a heading at an open-loop speed
        (formation, dock): neutral when it has nothing to do, released when a
        person has taken the boat over."""
        if ready:
            if status is not None and status.active and status.heading_cmd_rad is not None:
                return self.output.command_open_loop_speed(status.heading_cmd_rad, status.speed_cmd_mps,
                                                           attitude, dt_s)
            return self.output.neutral()
        if self.client.released:
            return self.output.release()
        return self.output.neutral()

    def _dock_tick(self, tick_ms: int, now_s: float, dt_s: float) -> None:
        cfg = self.cfg
        attitude = self._attitude()
        status = None
        est = None
        try:
            est = self.localiser.estimate(now_s)
            ready = self._steering_ready(attitude, now_s)
            if ready:
                ekf = est.ekf
                current = None if ekf is None or ekf.current_north_mps is None else (
                    ekf.current_north_mps, ekf.current_east_mps)
                status = self.mission.step(now_s, attitude, est.own_state, est.position_sigma_m, current, dt_s)
            cmd = self._open_loop_command(ready, status, attitude, dt_s)
        except Exception as exc:
            self.error("control tick", exc)
            ready = False
            status = None
            cmd = self.output.neutral()
        self._send(cmd, now_s)
        self._log_dock_tick(tick_ms, attitude, est, status, cmd, ready)
        if status is not None and status.complete and not self.mission_complete_logged:
            self.mission_complete_logged = True
            self.emit("mission_complete", f"dock mission complete at t={now_s:.1f} s: held the stand-off "
                      f"point for {cfg.mission.dock.hold_s:g} s; still holding", at_end="hold")

    def _log_dock_tick(self, tick_ms, attitude, est, status, cmd, ready) -> None:
        now_s = tick_ms / 1000.0
        rec = self._tick_header(tick_ms, ready)
        loc = self.localiser
        ekf = None if est is None else est.ekf
        rec.update(
            mission_type="dock",
            heading_rad=None if attitude is None else _r(attitude.heading_rad, 5),
            yaw_rate_radps=None if attitude is None else _r(attitude.yaw_rate_radps, 5),
            state_age_s=None if attitude is None else _r(attitude.age_s(now_s), 3),
            perception="connected" if self.stream.connected else "down",
            frames=self._tick_frames,
            detect_ms=_r(self._tick_detect_ms, 2),
            cube_fixes=[[_r(f.capture_time_boot_ms / 1000.0 + self.clock.offset_ms / 1000.0, 3), f.method,
                         f.camera, _r(f.range_m, 2)] for f in self._tick_fixes],
            cube_fix_total=loc.counters.pose_fixes + loc.counters.bearing_fixes,
            cube_outcomes=dict(loc.counters.cube_outcomes),
            last_cube_fix_s=loc.counters.last_cube_fix_s,
            gps_fixes=loc.counters.gps_fixes,
        )
        if ekf is not None:
            cov = ekf.position_cov_m2
            rec.update(est_north_m=_r(ekf.north_m), est_east_m=_r(ekf.east_m),
                       est_heading_rad=_r(ekf.heading_rad, 5), est_sigma_m=_r(ekf.position_sigma_m),
                       est_cov_m2=[_r(float(cov[0, 0]), 6), _r(float(cov[0, 1]), 6), _r(float(cov[1, 1]), 6)],
                       est_heading_sigma_rad=_r(ekf.heading_sigma_rad, 5),
                       est_vel_north_mps=_r(ekf.vel_north_mps), est_vel_east_mps=_r(ekf.vel_east_mps),
                       est_current_ne_mps=None if ekf.current_north_mps is None else
                       [_r(ekf.current_north_mps), _r(ekf.current_east_mps)])
        else:
            rec.update(est_north_m=None, est_east_m=None, est_heading_rad=None, est_sigma_m=None)
        ewma = None if est is None else est.ewma
        rec.update(ewma_north_m=None if ewma is None else _r(ewma.north_m),
                   ewma_east_m=None if ewma is None else _r(ewma.east_m),
                   ewma_samples=0 if ewma is None else ewma.samples)
        gps_only = None if est is None else est.gps_only
        rec.update(gps_only_north_m=None if gps_only is None else _r(gps_only.north_m),
                   gps_only_east_m=None if gps_only is None else _r(gps_only.east_m),
                   gps_only_sigma_m=None if gps_only is None else _r(gps_only.position_sigma_m))
        last = self._gps.last_fix
        rec.update(gps_north_m=None if last is None else _r(last.north_m),
                   gps_east_m=None if last is None else _r(last.east_m),
                   gps_time_s=None if last is None else _r(last.time_s, 3))
        if status is not None:
            rec.update(phase=status.phase, mission_complete=status.complete,
                       dist_to_standoff_m=_r(status.distance_m), hold_time_s=_r(status.hold_time_s, 2),
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0,
                       vel_cmd_ne_mps=None if status.velocity_cmd_ne_mps is None else
                       [_r(v) for v in status.velocity_cmd_ne_mps],
                       hold_integral_ne_mps=[_r(v) for v in status.integral_ne_mps])
        else:
            rec.update(phase="waiting", mission_complete=self.mission.complete, dist_to_standoff_m=None,
                       hold_time_s=None, heading_cmd_rad=None, speed_cmd_mps=None, vel_cmd_ne_mps=None,
                       hold_integral_ne_mps=None)
        self._command_fields(rec, cmd)
        self.log.write(rec)

    def _tick_header(self, tick_ms: int, ready: bool) -> dict:
        return {
            "type": "tick", "t_s": tick_ms / 1000.0, "ap_time_ms": self.latest_ap_ms, "tick": self.ticks,
            "wall_s": round(time.time(), 3), "link": self.client.link, "mode": self.client.mode_name,
            "armed": self.client.armed, "in_control": self.client.in_control, "ready": ready,
            "output_mode": self.cfg.output_mode,
        }

    @staticmethod
    def _command_fields(rec: dict, cmd) -> None:
        if isinstance(cmd, RcOverrideCommand):
            rec.update(steering=_r(cmd.steering), throttle=_r(cmd.throttle),
                       steering_pwm_us=0 if cmd.released else cmd.steering_pwm_us,
                       throttle_pwm_us=0 if cmd.released else cmd.throttle_pwm_us,
                       rc_released=cmd.released)
        elif isinstance(cmd, VelocityCommand):
            rec.update(vel_cmd_north_mps=_r(cmd.vel_north_mps), vel_cmd_east_mps=_r(cmd.vel_east_mps))

    def _log_formation_tick(self, tick_ms, attitude, neighbours, status, cmd, ready) -> None:
        now_s = tick_ms / 1000.0
        rec = self._tick_header(tick_ms, ready)
        newest = self.neighbours.newest_capture_ms()
        rec.update(
            mission_type="formation",
            heading_rad=None if attitude is None else _r(attitude.heading_rad, 5),
            yaw_rate_radps=None if attitude is None else _r(attitude.yaw_rate_radps, 5),
            state_age_s=None if attitude is None else _r(attitude.age_s(now_s), 3),
            perception="connected" if self.stream.connected else "down",
            obs_age_s=None if newest is None else _r(now_s - newest / 1000.0, 3),
            neighbours=sorted(neighbours),
            neighbour_body_m=[[_r(neighbours[j][0], 3), _r(neighbours[j][1], 3)] for j in sorted(neighbours)],
        )
        if self.front_end is not None:
            rec.update(frames=self._tick_frames, detect_ms=_r(self._tick_detect_ms, 2))
        if status is not None:
            rec.update(phase="formation", formation_mode=status.mode,
                       heading_rel_rad=_r(status.heading_rel_rad, 5),
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0,
                       vel_body_cmd_mps=[_r(v) for v in status.velocity_body_mps])
        else:
            rec.update(phase="waiting", formation_mode=None, heading_rel_rad=None, heading_cmd_rad=None,
                       speed_cmd_mps=None, vel_body_cmd_mps=None)
        self._command_fields(rec, cmd)
        self.log.write(rec)

    def _log_tick(self, tick_ms, state, status, cmd, ready) -> None:
        now_s = tick_ms / 1000.0
        rec = self._tick_header(tick_ms, ready)
        if state is not None:
            rec.update(north_m=_r(state.north_m), east_m=_r(state.east_m),
                       heading_rad=_r(state.heading_rad, 5), yaw_rate_radps=_r(state.yaw_rate_radps, 5),
                       vel_north_mps=_r(state.vel_north_mps), vel_east_mps=_r(state.vel_east_mps),
                       speed_mps=_r(state.surge_over_ground_mps), state_age_s=_r(state.age_s(now_s), 3))
        else:
            rec.update(north_m=None, east_m=None, heading_rad=None, yaw_rate_radps=None,
                       vel_north_mps=None, vel_east_mps=None, speed_mps=None, state_age_s=None)
        if status is not None:
            rec.update(phase=status.phase, leg=status.leg_index, legs=status.leg_count,
                       along_track_m=_r(status.along_track_m), cross_track_m=_r(status.cross_track_m),
                       dist_to_wp_m=_r(status.distance_to_waypoint_m),
                       los_correction_m=_r(status.los_correction_m),
                       mission_complete=status.complete,
                       heading_cmd_rad=_r(status.heading_cmd_rad, 5) if status.active else None,
                       speed_cmd_mps=_r(status.speed_cmd_mps) if status.active else 0.0)
        else:
            rec.update(phase="waiting", leg=None, legs=None, along_track_m=None, cross_track_m=None,
                       dist_to_wp_m=None, los_correction_m=None,
                       mission_complete=self.mission.complete, heading_cmd_rad=None, speed_cmd_mps=None)
        self._command_fields(rec, cmd)
        self.log.write(rec)

    # ------------------------------------------------------------------ lifecycle
    async def run(self) -> int:
        cfg = self.cfg
        self.conn.open(self.loop)
        start = {"type": "start", "wall_s": round(time.time(), 3), "boat_id": cfg.boat_id,
                 "name": cfg.name, "config": cfg.source_file, "output_mode": cfg.output_mode,
                 "autopilot_url": cfg.autopilot.url, "period_s": cfg.control.period_s,
                 "mission_type": cfg.mission.type, "log_schema": LOG_SCHEMA}
        if cfg.is_dock:
            d = cfg.mission.dock
            start.update(waypoints_ned_m=None, speed_mps=None, standoff_cube_m=list(d.standoff_cube_m),
                         standoff_ned_m=[round(v, 4) for v in d.standoff_ned],
                         cube={"north_m": d.cube.north_m, "east_m": d.cube.east_m,
                               "heading_rad": round(d.cube.heading_rad, 6)},
                         hold_s=d.hold_s, perception_url=cfg.perception.url,
                         detector=cfg.vision.detector.kind)
            what = (f"dock at {d.standoff_cube_m[0]:g}, {d.standoff_cube_m[1]:g} m in the cube's frame "
                    f"(NED {d.standoff_ned[0]:.1f}, {d.standoff_ned[1]:.1f}), perception {cfg.perception.url}")
        elif cfg.is_formation:
            m = cfg.mission
            start.update(waypoints_ned_m=None, speed_mps=None, shape=m.shape_name, gains_file=m.gains_file,
                         neighbour_ids=list(m.neighbour_ids), control_overrides=dict(m.control_overrides),
                         perception_url=cfg.perception.url, max_age_s=cfg.perception.max_age_s)
            what = (f"formation {m.shape_name} (senses {', '.join(map(str, m.neighbour_ids))}), "
                    f"perception {cfg.perception.url}")
        else:
            start.update(waypoints_ned_m=[list(p) for p in cfg.mission.waypoints_ned_m],
                         speed_mps=cfg.mission.speed_mps)
            what = f"{len(cfg.mission.waypoints_ned_m)} waypoint(s) at {cfg.mission.speed_mps:g} m/s"
        self.log.write(start)
        self.log.flush()
        self.status(f"boat {cfg.boat_id} starting: output {cfg.output_mode}, autopilot {cfg.autopilot.url}, "
                    f"{what}, log {self.log.path}")
        try:
            if self.stream is not None:
                self.stream.start(self.loop)
                await self._wait_for_stream()
            if not self.stopping.is_set():
                self.client.send_heartbeat()   # udpout: our first packet makes the autopilot answer us
            supervisor = asyncio.create_task(self._supervise())
            flusher = asyncio.create_task(self._flush_periodically())
            try:
                await self.stopping.wait()
            finally:
                supervisor.cancel()
                flusher.cancel()
                self._cancel_settle()
                await asyncio.gather(supervisor, flusher, return_exceptions=True)
        finally:
            if self.stream is not None:
                await self.stream.close()
            self._shutdown()
        return 0

    async def _wait_for_stream(self) -> None:
        """Before announcing ourselves to the autopilot, give the perception stream up to
        perception.startup_wait_s (wall) to connect. The simulator holds time at zero
        until every boat has sent its first packet, so a boat that connected first never
        misses an observation the simulator sends; on a boat it costs a few seconds at
        most when the camera service is late, and the process goes on without it."""
        wait_s = self.cfg.perception.startup_wait_s
        if wait_s <= 0:
            return
        connected = asyncio.ensure_future(self.stream.wait_connected(wait_s))
        stopping = asyncio.ensure_future(self.stopping.wait())
        try:
            await asyncio.wait({connected, stopping}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in (connected, stopping):
                task.cancel()
            await asyncio.gather(connected, stopping, return_exceptions=True)
        if not self.stream.connected and not self.stopping.is_set():
            self.emit("perception_startup_timeout",
                      f"no perception stream at {self.cfg.perception.url} after {wait_s:g} s; "
                      "starting without it (no neighbours: the boat holds still) and still trying",
                      url=self.cfg.perception.url, waited_s=wait_s)

    async def _supervise(self) -> None:
        while True:
            await asyncio.sleep(_SUPERVISE_PERIOD_S)
            try:
                with self.conn.bundle():
                    self.client.supervise()
            except Exception as exc:
                self.error("link supervision", exc)

    async def _flush_periodically(self) -> None:
        while True:
            await asyncio.sleep(self.cfg.log.flush_interval_s)
            self.log.flush()

    def _shutdown(self) -> None:
        try:
            with self.conn.bundle():
                self.client.send_command(self.output.neutral(), self.latest_ap_ms or 0)
                if self.cfg.on_exit == "hold_mode" and self.client.link == "up":
                    self.client.send_hold()
        except Exception as exc:
            self.error("shutdown", exc)
        extra = {}
        if self.stream is not None:
            extra = dict(perception_packets=self.stream.packets, perception_connects=self.stream.connects,
                         perception_resets=self.stream.resets, bad_neighbour_records=self._bad_records,
                         dropped_frames=self.dropped_frames)
        front = self.localiser.front_end if self.localiser is not None else self.front_end
        if front is not None:
            c = front.counters
            extra.update(frames=c.frames, bad_frames=c.bad_frames, frames_without_attitude=c.no_attitude,
                         cube_fixes=c.cube_fixes, neighbour_records_from_frames=c.neighbour_records,
                         detect_ms_mean=round(c.detect_ms_total / max(1, c.frames - c.bad_frames), 2))
        if self.localiser is not None:
            extra.update(ekf_stats={k: {"accepted": v.accepted, "rejected": v.rejected, "resets": v.resets,
                                        "too_old": v.too_old}
                                    for k, v in self.localiser.ekf.stats.items()})
        self.emit("shutdown", f"stopped after {self.ticks} control ticks"
                  + ("; asked the autopilot for HOLD" if self.cfg.on_exit == "hold_mode" else ""),
                  ticks=self.ticks, rx_messages=self.conn.rx_messages, tx_messages=self.conn.tx_messages,
                  skipped_ticks=self.ticker.skipped, **extra)
        if front is not None:
            try:
                front.close()
            except Exception as exc:
                self.error("closing the vision pipeline", exc)
        self.conn.close()


def resolve_log_path(pattern: str, boat_id: int, now: float | None = None) -> Path:
    """Log path with its placeholders filled: {boat_id}, and {start} = local start
    time as YYYYmmdd-HHMMSS (one file per run, e.g. under systemd restarts)."""
    start = time.strftime("%Y%m%d-%H%M%S", time.localtime(now))
    try:
        return Path(pattern.format(boat_id=boat_id, start=start))
    except (KeyError, IndexError, ValueError) as exc:
        raise ValueError(f"expected only the placeholders {{boat_id}} and {{start}}, got {pattern!r}") from exc


async def _amain(cfg: BoatConfig, log: JsonLinesLog, formation_design=None) -> int:
    loop = asyncio.get_running_loop()
    boat = BoatProcess(cfg, log, loop, formation_design)
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, boat.stopping.set)
    return await boat.run()


def main(config_path: str, log_path: str | None = None) -> int:
    """Run the boat process until SIGINT/SIGTERM. Returns the exit code."""
    try:
        cfg = load_config(config_path)
        design = load_formation_design(cfg) if cfg.is_formation else None
    except ConfigError as exc:
        print(f"scarab boat: config error: {exc}", file=sys.stderr)
        return 2
    try:
        path = resolve_log_path(log_path if log_path is not None else cfg.log.path, cfg.boat_id)
    except ValueError as exc:
        print(f"scarab boat: config error: {cfg.source_file}: log.path: {exc}", file=sys.stderr)
        return 2
    try:
        log = JsonLinesLog(path)
    except OSError as exc:
        print(f"scarab boat: cannot open log {path}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    try:
        return asyncio.run(_amain(cfg, log, design))
    except LinkOpenError as exc:
        print(f"scarab boat: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        # Unexpected: one line for the operator, the traceback into the log.
        print(f"scarab boat: failed: {type(exc).__name__}: {exc} (traceback in {path})", file=sys.stderr)
        try:
            log.write({"type": "event", "event": "crash", "wall_s": round(time.time(), 3),
                       "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()})
        except Exception:
            pass
        return 1
    finally:
        try:
            log.close()
        except Exception:
            pass


def _cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m onboard.app",
                                     description="The SCARAB onboard process (same as `scarab boat`).")
    parser.add_argument("--config", required=True, help="boat configuration YAML")
    parser.add_argument("--log", default=None, help="structured log (JSON lines); overrides log.path")
    args = parser.parse_args(argv)
    return main(args.config, args.log)


if __name__ == "__main__":
    sys.exit(_cli())
