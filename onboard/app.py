"""`scarab boat --config FILE`: the onboard process of one boat (asyncio).

Wiring only; the decisions live in the rooms it connects (docs/architecture.md
has the picture):

  link (MavlinkConnection: one non-blocking reader on the autopilot socket)
    -> clock (autopilot time -> boat time, control ticks)
    -> telemetry (the latest attitude and position) -> the mission's inputs
  perception stream (TCP, drained at the start of every tick, if the mission reads it)
    -> neighbour records and camera frames -> the mission's inputs
  or the boat's own cameras (`cameras:`; read and detected on threads, the tick
    takes the finished detections) -> the mission's inputs
  each control tick: the mission (a plug-in, onboard/mission/) says where to go
    -> output (heading and speed controllers, or GUIDED velocity)
    -> autopilot client (one command per tick, heartbeat, mode, arming)
  the RF bus (onboard/comms/), only when rf.allowed: swarm commands in (a hold
    makes the tick neutral), the boat's state out; never needed by a mission

and writes a JSON-lines log (one line per control tick plus events, schema in
docs/boat-process.md) and the raw MAVLink log of the link beside it; under
systemd it reports READY, the watchdog and its status (onboard/service_notify.py).
The process knows no mission by name. Exit codes: 0 clean stop (SIGINT/SIGTERM),
1 failure that is not the configuration's fault, 2 bad configuration.

It runs past 400 lines because it is the one module that wires every room,
the optional ones (the RF bus, link signing, the service manager) included;
each hook is a line or two, and the rooms' own logic lives in their modules.
`main` (configuration and log errors to exit codes) stays beside the wiring it
starts because `python -m onboard.app` is the documented way to run it without
the console script.
"""
from __future__ import annotations

import argparse
import asyncio
import signal
import sys
import time
import traceback

from onboard.boat_log import LOG_SCHEMA, JsonLinesLog, log_value as _r, resolve_log_path
from onboard.boat_status import control_policy, status_summary
from onboard.clock import AutopilotClock, BoundaryInputs, ControlTicker
from onboard.comms.policy import rf_start_fields
from onboard.config import BoatConfig, ConfigError, load_config
from onboard.control.output import make_output, tick_command
from onboard.link.autopilot_client import AutopilotClient
from onboard.link.external_nav import ExternalNavSender
from onboard.link.mavlink_connection import LinkOpenError, MavlinkConnection
from onboard.link.message_checks import telemetry_fault
from onboard.link.telemetry import TelemetryState, message_time_ms
from onboard.log_records import RecordClock, start_record
from onboard.mission.registry import mission_class
from onboard.run_logs import LogOpenError, RunLogs, open_run_logs
from onboard.service_notify import Notifier, ServiceReporter

COMPANION_COMPONENT_ID = 191   # MAV_COMP_ID_ONBOARD_COMPUTER
_SUPERVISE_PERIOD_S = 0.2
_ERROR_PRINT_EVERY_S = 5.0


class BoatProcess:
    def __init__(self, cfg: BoatConfig, log: JsonLinesLog, loop: asyncio.AbstractEventLoop,
                 tlog=None, notifier: Notifier | None = None):
        self.cfg = cfg
        self.log = log
        self.tlog = tlog
        self.loop = loop
        self.stamps = RecordClock()
        self.period_ms = cfg.control.period_ms
        self.clock = AutopilotClock(self.period_ms)
        self.ticker = ControlTicker(self.period_ms)
        self._settle_timer: asyncio.TimerHandle | None = None
        self.telemetry = TelemetryState()
        self.latest_ap_ms: int | None = None
        self.mission = mission_class(cfg.mission_type)(self)
        self.perception = None
        self.cameras = None
        if self.mission.perception_packets and cfg.cameras:
            from onboard.perception.camera_feed import CameraFeed
            self.cameras = CameraFeed(cfg.cameras, cfg.vision, self.emit, self.error)
        elif self.mission.perception_packets:
            from onboard.perception.input import PerceptionInput
            self.perception = PerceptionInput(cfg.perception.url, self.mission.perception_packets, self.emit,
                                              self.error, lambda: self.clock.offset_ms,
                                              self.mission.on_neighbour_records,
                                              self.mission.on_hazard_records)
        self.inputs = BoundaryInputs(self.mission.steering_telemetry, self.period_ms)
        self.output = make_output(cfg.output_mode, cfg.control)
        self.conn = MavlinkConnection(cfg.autopilot.url, cfg.boat_id, COMPANION_COMPONENT_ID,
                                      on_message=self._on_message, on_batch=self._on_batch,
                                      autopilot=(cfg.autopilot.system_id, cfg.autopilot.component_id),
                                      emit=self.emit)
        self.conn.tap = tlog
        self.signing = None
        if cfg.autopilot.signing_key:
            from onboard.link.signing import LinkSigning
            self.signing = LinkSigning(cfg.autopilot.signing_key, self.conn.mav)
        self.client = AutopilotClient(cfg.autopilot, cfg.output_mode, self.conn, self.emit,
                                      steering_telemetry=self.mission.steering_telemetry,
                                      extra_streams_hz=dict(self.mission.extra_streams_hz),
                                      takes_control=self.mission.takes_control)
        self.service = ServiceReporter(notifier or Notifier(None),
                                       lambda: status_summary(self.client, self.mission, self.log))
        self.comms = None
        if cfg.rf.allowed:
            from onboard.comms.boat_comms import BoatComms
            self.comms = BoatComms(self)
        self.external_nav = None
        if cfg.autopilot.external_nav:
            self.external_nav = ExternalNavSender(self.conn.send, cfg.autopilot.system_id,
                                                  cfg.autopilot.ekf_origin_deg)
        self.last_tick_ms: int | None = None
        self.ticks = 0
        self.error_count = 0
        self._last_error_print = float("-inf")
        self._rejected: dict[str, int] = {}
        self._last_reject_log: dict[str, float] = {}
        self.stopping = asyncio.Event()

    @property
    def perception_connected(self) -> bool:
        source = self.cameras if self.cameras is not None else self.perception
        return source is not None and source.connected

    # ------------------------------------------------------------------ events and status
    def emit(self, event: str, message: str | None = None, **fields) -> None:
        record = {"type": "event", "event": event, "wall_s": round(time.time(), 3),
                  "t_s": None if self.clock.latest_ms is None else self.clock.latest_ms / 1000.0,
                  "ap_time_ms": self.latest_ap_ms, **self.stamps.fields(self.latest_ap_ms)}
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
        self.error_count += 1
        self.log.write({"type": "event", "event": "error", "wall_s": round(time.time(), 3),
                        "ap_time_ms": self.latest_ap_ms, **self.stamps.fields(self.latest_ap_ms),
                        "where": where, "error": f"{type(exc).__name__}: {exc}",
                        "traceback": traceback.format_exc()})
        self.log.flush()
        now = time.monotonic()
        if now - self._last_error_print >= _ERROR_PRINT_EVERY_S:
            self._last_error_print = now
            self.status(f"error in {where}: {type(exc).__name__}: {exc} (details in {self.log.path})")

    def log_failed(self, path, reason: str) -> None:
        """A log file stopped mid-run (disk full): one loud line; control goes on."""
        self.status(f"WARNING: writing {path} failed ({reason}): that log is stopped for the rest of "
                    "this run; control continues")
        if path != self.log.path:
            self.emit("log_stopped", None, path=str(path), reason=reason)

    # ------------------------------------------------------------------ receiving
    def _on_message(self, msg) -> None:
        try:
            if not self.client.is_from_autopilot(msg):
                if msg.get_type() == "STATUSTEXT" and msg.get_srcSystem() == self.cfg.autopilot.system_id:
                    self.client.handle_statustext_any_component(msg)
                elif msg.get_type() == "HEARTBEAT":
                    self.client.handle_other_heartbeat(msg, self.conn.source_text())
                return
            fault = telemetry_fault(msg)
            if fault is not None:
                self._reject("telemetry_rejected", fault, msg)
                return
            ap_ms = message_time_ms(msg)
            boat_ms = None
            if ap_ms is not None:
                boat_ms, rebooted = self.clock.observe(ap_ms)
                if boat_ms is None:
                    self._reject("stamp_rejected", f"{msg.get_type()} stamped {ap_ms} ms, off the "
                                 f"autopilot's current time ({self.latest_ap_ms} ms)", msg)
                    return
                self.latest_ap_ms = ap_ms
                if rebooted:
                    self._on_reboot()
                if self.cameras is not None:
                    self.cameras.observe_autopilot_time(ap_ms)
            self.telemetry.update(msg, boat_ms)
            kind = msg.get_type()
            if kind == "SYSTEM_TIME":
                self.stamps.observe_system_time(msg.time_unix_usec, msg.time_boot_ms)
            if boat_ms is not None:
                self.inputs.observe(kind, boat_ms)
            self.mission.on_message(msg, kind, boat_ms)
            self.client.handle_message(msg, self.clock.latest_ms)
            if self.comms is not None:
                self.comms.observe(msg, kind)
        except Exception as exc:  # one bad message must not stop the reader
            self.error(f"handling {msg.get_type()}", exc)

    def _reject(self, event: str, why: str, msg) -> None:
        """An autopilot message whose values or stamp are not used: it still says the
        link is alive; counted, and logged at most every few seconds."""
        self.client.handle_message(msg)
        count = self._rejected[event] = self._rejected.get(event, 0) + 1
        now = time.monotonic()
        if now - self._last_reject_log.get(event, float("-inf")) >= _ERROR_PRINT_EVERY_S:
            self._last_reject_log[event] = now
            self.emit(event, f"autopilot message not used: {why} ({count} so far)", why=why, count=count)

    def _on_reboot(self) -> None:
        """The autopilot's time went back: everything stamped on its old clock goes."""
        self.telemetry.reset()
        self.stamps.reset()
        self.inputs.reset()
        self.mission.reset()
        if self.perception is not None:
            self.perception.frames.clear()
        if self.cameras is not None:
            self.cameras.reset()
        self.client.on_reboot()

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
        frames: list = []
        if self.perception is not None:
            # The determinism contract (onboard/perception/stream_client.py): everything
            # the simulator sent before this instant's telemetry is read before we compute.
            try:
                self.perception.drain()
            except Exception as exc:
                self.error("perception stream", exc)
            frames = self.perception.frames.take()
        elif self.cameras is not None:
            frames = self.cameras.take()        # what the detector finished; never waits for it
        held = False
        if self.comms is not None:
            try:
                self.comms.poll()       # a swarm command applies from this tick on
            except Exception as exc:
                self.error("rf bus", exc)
            held = self.comms.holding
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
        mission = self.mission
        state = None
        try:
            mission.prepare(now_s, frames)
            state = mission.steering_state()
            ready = (self.client.in_control and state is not None and not held
                     and state.age_s(now_s) <= self.cfg.control.stale_after_s)
            guidance = mission.step(state, now_s, dt_s) if ready else None
            cmd = tick_command(self.output, ready, guidance, state, dt_s, self.client.released,
                               open_loop_speed=mission.speed_loop == "open")
        except Exception as exc:
            self.error("control tick", exc)
            ready = False
            cmd = self.output.neutral()
        self._send(cmd, now_s)
        for event, message, fields in self.output.take_events():
            self.emit(event, message, **fields)
        record = {
            "type": "tick", "t_s": now_s, "ap_time_ms": self.latest_ap_ms, "tick": self.ticks,
            "wall_s": round(time.time(), 3), **self.stamps.fields(self.latest_ap_ms),
            "link": self.client.link, "mode": self.client.mode_name,
            "armed": self.client.armed, "in_control": self.client.in_control, "ready": ready,
            "output_mode": self.cfg.output_mode,
        }
        try:
            record.update(mission.tick_fields(now_s, state))
        except Exception as exc:
            self.error("logging the tick", exc)
        record.update(cmd.log_fields())
        if self.comms is not None:
            record.update(self.comms.tick_fields())
        self.log.write(record)
        try:
            mission.after_tick(now_s)
        except Exception as exc:
            self.error("after the tick", exc)
        if mission.completed:
            self.client.end_of_mission(self.cfg.mission_end)
        if self.comms is not None:
            try:
                self.comms.after_tick(now_s, record)
            except Exception as exc:
                self.error("rf bus", exc)

    def _send(self, cmd, now_s: float) -> None:
        try:
            # One datagram per tick (the reader's bundle, or the settle timer's).
            self.client.commands.send_command(cmd, self.latest_ap_ms or 0)
            self.client.after_tick(now_s)
        except Exception as exc:
            self.error("sending command", exc)
        if self.external_nav is not None:
            try:
                self.external_nav.tick(now_s, self.mission.own_pose_estimate(now_s), self.clock.offset_ms)
            except Exception as exc:
                self.error("sending the pose (external_nav)", exc)
        try:
            # Out now, not when the reader's bundle closes: the tick's log line is
            # then written while the simulator (or the autopilot) already has it.
            self.conn.flush_bundle()
        except Exception as exc:
            self.error("sending command", exc)

    # ------------------------------------------------------------------ lifecycle
    async def run(self) -> int:
        cfg = self.cfg
        self.conn.open(self.loop)
        bus_state = "off" if self.comms is None else self.comms.open()
        start = start_record(cfg, self.mission, self.stamps, LOG_SCHEMA,
                             None if self.tlog is None else self.tlog.path)
        start["rf"] = rf_start_fields(cfg.rf, bus_state)
        if self.signing is not None:
            start["autopilot_signing"] = True
        if self.external_nav is not None:
            start["external_nav"] = True
        self.log.write(start)
        self.log.flush()
        self.status(f"boat {cfg.boat_id} starting: output {cfg.output_mode}, autopilot {cfg.autopilot.url}, "
                    f"{self.mission.describe()}, log {self.log.path}")
        self.status(control_policy(cfg, self.mission, self.client.wanted_mode_name))
        try:
            if self.cameras is not None:
                self.cameras.start(self.loop)
            if self.perception is not None:
                self.perception.start(self.loop)
                await self._wait_for_stream()
            if not self.stopping.is_set():
                self.client.commands.send_heartbeat()   # udpout: our first packet makes the autopilot answer us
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
            for source in (self.perception, self.cameras):
                if source is not None:
                    await source.close()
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
        stream = self.perception.stream
        connected = asyncio.ensure_future(stream.wait_connected(wait_s))
        stopping = asyncio.ensure_future(self.stopping.wait())
        try:
            await asyncio.wait({connected, stopping}, return_when=asyncio.FIRST_COMPLETED)
        finally:
            for task in (connected, stopping):
                task.cancel()
            await asyncio.gather(connected, stopping, return_exceptions=True)
        if not stream.connected and not self.stopping.is_set():
            self.emit("perception_startup_timeout",
                      f"no perception stream at {self.cfg.perception.url} after {wait_s:g} s; "
                      "starting without it (no neighbours: the boat holds still) and still trying",
                      url=self.cfg.perception.url, waited_s=wait_s)

    async def _supervise(self) -> None:
        while True:
            await asyncio.sleep(_SUPERVISE_PERIOD_S)
            try:
                with self.conn.bundle():
                    self.conn.supervise()
                    self.client.supervise()
                    if self.comms is not None:
                        self.comms.service()
                if self.signing is not None:
                    self.signing.supervise(self.emit)
            except Exception as exc:
                self.error("link supervision", exc)
            # From this task, not the control tick: the watchdog watches the event loop.
            self.service.tick(self.client.link == "up")

    async def _flush_periodically(self) -> None:
        while True:
            await asyncio.sleep(self.cfg.log.flush_interval_s)
            self.log.flush()
            if self.tlog is not None:
                self.tlog.flush()

    def _shutdown(self) -> None:
        try:
            with self.conn.bundle():
                self.client.commands.send_command(self.output.neutral(), self.latest_ap_ms or 0)
                if self.cfg.on_exit == "hold_mode" and self.client.link == "up":
                    self.client.send_hold()
        except Exception as exc:
            self.error("shutdown", exc)
        extra = {} if self.perception is None else self.perception.stats()
        if self.cameras is not None:
            extra.update(self.cameras.stats())
        if self.external_nav is not None:
            extra.update(self.external_nav.stats())
        try:
            extra.update(self.mission.stats())
        except Exception as exc:
            self.error("mission statistics", exc)
        if self.comms is not None:
            extra.update(self.comms.stats())
        if self.signing is not None:
            self.signing.save()
            extra["signing_rejected"] = self.signing.rejected
        extra.update(self._rejected)       # autopilot messages not used (only when there were any)
        self.emit("shutdown", f"stopped after {self.ticks} control ticks"
                  + ("; asked the autopilot for HOLD" if self.cfg.on_exit == "hold_mode" else ""),
                  ticks=self.ticks, rx_messages=self.conn.rx_messages, tx_messages=self.conn.tx_messages,
                  skipped_ticks=self.ticker.skipped, **extra)
        try:
            self.mission.close()
        except Exception as exc:
            self.error("closing the mission", exc)
        if self.comms is not None:
            self.comms.close()
        self.conn.close()
        self.service.stopping(f"stopped after {self.ticks} control ticks")


async def _amain(cfg: BoatConfig, logs: RunLogs) -> int:
    loop = asyncio.get_running_loop()
    boat = BoatProcess(cfg, logs.log, loop, tlog=logs.tlog, notifier=Notifier.from_environment())
    logs.watch(boat.log_failed)
    for note in logs.notes:
        boat.status(note)
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, boat.stopping.set)
    return await boat.run()


def main(config_path: str, log_path: str | None = None) -> int:
    """Run the boat process until SIGINT/SIGTERM. Returns the exit code."""
    try:
        cfg = load_config(config_path)
    except ConfigError as exc:
        print(f"scarab boat: config error: {exc}", file=sys.stderr)
        return 2
    pattern = log_path if log_path is not None else cfg.log.path
    try:
        path = resolve_log_path(pattern, cfg.boat_id)
    except ValueError as exc:
        print(f"scarab boat: config error: {cfg.source_file}: log.path: {exc}", file=sys.stderr)
        return 2
    try:
        logs = open_run_logs(cfg.log, path, cfg.boat_id, pattern)
    except LogOpenError as exc:
        print(f"scarab boat: {exc}", file=sys.stderr)
        return 1
    try:
        return asyncio.run(_amain(cfg, logs))
    except LinkOpenError as exc:
        print(f"scarab boat: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    except Exception as exc:
        # Unexpected: one line for the operator, the traceback into the log.
        print(f"scarab boat: failed: {type(exc).__name__}: {exc} (traceback in {path})", file=sys.stderr)
        logs.log.write({"type": "event", "event": "crash", "wall_s": round(time.time(), 3),
                        "error": f"{type(exc).__name__}: {exc}", "traceback": traceback.format_exc()})
        return 1
    finally:
        logs.close()


def _cli(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m onboard.app",
                                     description="The SCARAB onboard process (same as `scarab boat`).")
    parser.add_argument("--config", required=True, help="boat configuration YAML")
    parser.add_argument("--log", default=None, help="structured log (JSON lines); overrides log.path")
    args = parser.parse_args(argv)
    return main(args.config, args.log)


if __name__ == "__main__":
    sys.exit(_cli())
