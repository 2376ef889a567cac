"""The simulator loop: water, boats and their emulated autopilots, and time.

The simulator owns time. Each control step (scenario.control_period_s, 0.1 s by
default) is a lockstep boundary: telemetry for that instant goes out, and at
`--speed max` each attached boat's autopilot and hull run the step's substeps
(>= 50 Hz) as soon as that boat's companion has answered (sent a control
command), or after a timeout; see _lockstep_control_step. At a real-time factor
the loop never waits for boats; it sleeps to keep sim time = factor * wall time.

The emulated autopilots boot at scenario time 0: their time_boot_ms is the
scenario time, and the boat processes take their clock from it.
"""
from __future__ import annotations

import math
import select
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Callable

import numpy as np

from hil_sim.autopilot import AutopilotEmulator
from hil_sim.autopilot.link_delay import stepped_link_delay
from hil_sim.faults import NO_FAULTS, Fault, FaultSchedule, FaultState, disabled_bays
from hil_sim.physics.environment import Environment, environment_config_from_mapping
from hil_sim.physics.thrusters import pwm_to_command
from hil_sim.physics.vessel import Vessel
from hil_sim.physics.hull import load_boat_model
from hil_sim.run_log import RunLog, boat_step_record
from hil_sim.perception_server import PerceptionServer
from hil_sim.scenario import BoatSpec, Scenario, autopilot_port
from hil_sim.sensing.relative_sensor import (RelativeSensor, observations_header_json,
                                             relative_sensor_config_from_mapping)
from onboard.perception.wire import perception_port
from hil_sim.truth import VehicleTruth

if TYPE_CHECKING:
    from hil_sim.camera.stream import CameraRig


def serial_link_name(boat_id: int) -> str:
    """The symlink of boat i's autopilot serial port in the --serial folder."""
    return f"boat{boat_id}"


@dataclass
class SimBoat:
    """One simulated boat: its hull in the water and its autopilot."""

    spec: BoatSpec
    vessel: Vessel
    autopilot: AutopilotEmulator
    servo_channels: tuple[int, ...]            # 1-based servo output per thruster
    servo_ranges: tuple[tuple[float, float, float], ...]  # (min, trim, max) us per thruster
    truth: VehicleTruth
    answers_seen: int = 0
    attached: bool = False
    missed_steps: int = 0
    thruster_commands: list[float] = field(default_factory=list)
    perception: PerceptionServer | None = None
    # (deliver_at_s, header, payload) of packets still "in flight" (latency)
    perception_queue: list[tuple[float, dict | bytes, bytes]] = field(default_factory=list)
    camera_rig: "CameraRig | None" = None
    telemetry_sent_wall: float | None = None   # wall time its latest telemetry left
    faults: FaultState = NO_FAULTS   # what its faults do at the latest substep

    @property
    def boat_id(self) -> int:
        return self.spec.boat_id


@dataclass
class RunSummary:
    sim_time_s: float
    wall_time_s: float
    rtf: float
    startup_wall_s: float
    lockstep_timeouts: int
    ended_by: str            # "duration", "mission_complete", "converged", "station_held", "stopped", "startup_timeout"
    step_latency_p50_ms: float | None = None
    step_latency_p99_ms: float | None = None
    sim_cpu_pct: float | None = None      # the simulator process's CPU over the scenario's wall time
    # perception sends whose bytes a boat had not taken within the wait: like a
    # lockstep timeout, a sign that the run depended on the machine's load
    unconfirmed_sends: int = 0


class SimRunner:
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

    def __init__(self, scenario: Scenario, *, speed_factor: float | None, port_base: int = 14550,
                 log: RunLog | None = None, lockstep_timeout_s: float | None = None,
                 wait_for_boats: bool = False, startup_timeout_s: float = 60.0,
                 link_outages: dict[int, list[tuple[float, float]]] | None = None,
                 signing_key: bytes | None = None,
                 serial_dir: str | Path | None = None,
                 serial_outages: dict[int, list[tuple[float, float]]] | None = None,
                 faults: tuple[Fault, ...] = ()):
        self.scenario = scenario
        self.signing_key = signing_key      # every autopilot's MAVLink 2 key (None: no signing)
        self.speed_factor = speed_factor
        self.lockstep = speed_factor is None
        self.log = log
        cameras = scenario.sensing.get("fidelity") == "camera"
        self.lockstep_timeout_s = (lockstep_timeout_s if lockstep_timeout_s is not None
                                   else self.CAMERA_LOCKSTEP_TIMEOUT_S if cameras else self.LOCKSTEP_TIMEOUT_S)
        self.wait_for_boats = wait_for_boats
        self.startup_timeout_s = startup_timeout_s
        # --link-outage windows are link_drop faults, with the scenario's and the command line's
        outage_faults = tuple(Fault("link_drop", boat, start, end)
                              for boat, windows in sorted((link_outages or {}).items())
                              for start, end in windows)
        # each boat's autopilot also on a pty at serial_dir/boat<id> (hil_sim/autopilot/pty_port.py)
        self.serial_dir = None if serial_dir is None else Path(serial_dir)
        if serial_outages and self.serial_dir is None:
            raise ValueError("a serial outage needs the boats' serial ports (--serial DIR)")
        self.faults = FaultSchedule(scenario.faults + tuple(faults) + outage_faults,
                                    on_event=self._fault_event, serial_outages=serial_outages)
        self.environment = Environment(environment_config_from_mapping(scenario.environment),
                                       seed=scenario.seed)
        self.sim_time_s = 0.0
        self._physics_steps = 0
        self.lockstep_timeouts = 0
        self.stop_requested = False
        self.scenario_wall_start: float | None = None
        self.boats: list[SimBoat] = []
        self._autopilot_fds: list[int] = []
        self.relative_sensor: RelativeSensor | None = None
        self._shape = None
        self._converged_steps = 0
        self._cube = None
        self._held_since_s: float | None = None
        self._cpu_start_s: float | None = None
        # how long each boat took to answer its boundary's telemetry (decode,
        # estimate, control, send), as the simulator saw it
        self.step_latencies_ms: list[float] = []
        try:
            for index, spec in enumerate(scenario.boats):
                self.boats.append(self._make_boat(spec, port_base, index))
            self._autopilot_fds = [b.autopilot.fileno() for b in self.boats]
            fidelity = scenario.sensing.get("fidelity", "none")
            if fidelity == "sensor":
                self._start_sensing(port_base)
            elif fidelity == "camera":
                self._start_cameras(port_base)
        except Exception:
            self.close()
            raise

    def _start_perception_servers(self, port_base: int) -> None:
        for boat in self.boats:
            port = perception_port(autopilot_port(port_base, boat.boat_id))
            # in lockstep a frame's bytes are waited for as long as a boat's answer
            wait_s = self.lockstep_timeout_s if self.lockstep else self.LOCKSTEP_TIMEOUT_S
            boat.perception = PerceptionServer("127.0.0.1", port, wait_s=wait_s)

    def _start_cameras(self, port_base: int) -> None:
        """`camera` fidelity: every boat's rig renders the cube and the other boats."""
        from hil_sim.camera.rig_config import camera_rig_spec, cube_placement, make_rig
        spec = camera_rig_spec(self.scenario.sensing)
        self._frame_latency_s = spec.frame_latency_s
        self._cube = cube_placement(self.scenario.cube)
        from hil_sim.camera.scene import obstacle_patches
        self._obstacle_patches = obstacle_patches(self.scenario.obstacles)
        for index, boat in enumerate(self.boats):
            boat.camera_rig = make_rig(spec, boat.boat_id, seed=self.scenario.seed * 1000 + 500 + index)
        self._start_perception_servers(port_base)

    def _capture_frames(self) -> None:
        """Frames due now, queued for delivery after the camera latency."""
        from hil_sim.camera.stream import scene_objects
        truths = {b.boat_id: b.truth for b in self.boats}
        objects = None
        for boat in self.boats:
            if not boat.camera_rig.due(self.sim_time_s) or boat.faults.blacked_out:
                continue
            boat.camera_rig.set_fog(boat.faults.fog_visibility_m)
            if objects is None:            # one scene per instant, shared by every rig
                objects = scene_objects(truths, self._cube, patches=self._obstacle_patches)
            for header, payload in boat.camera_rig.capture_due(self.sim_time_s, truths, self._cube, objects):
                boat.perception_queue.append((self.sim_time_s + self._frame_latency_s - 1e-9, header, payload))

    def _start_sensing(self, port_base: int) -> None:
        config = relative_sensor_config_from_mapping(self.scenario.sensing)
        # its own random stream, so changing sensing does not change the sea
        self.relative_sensor = RelativeSensor(config, seed=self.scenario.seed * 1000 + 999)
        self._sensing_every_steps = max(1, round(1.0 / (config.rate_hz * self.scenario.control_period_s)))
        self._start_perception_servers(port_base)

    def _make_boat(self, spec: BoatSpec, port_base: int, index: int) -> SimBoat:
        model = load_boat_model(spec.model)
        vessel = Vessel(model, north_m=spec.start.north_m, east_m=spec.start.east_m,
                        heading_rad=spec.start.heading_rad)
        autopilot = AutopilotEmulator(
            boat_id=spec.boat_id, listen_host="127.0.0.1",
            listen_port=autopilot_port(port_base, spec.boat_id),
            params_file=spec.params_file,
            home_lat_deg=self.scenario.home_lat_deg, home_lon_deg=self.scenario.home_lon_deg,
            home_alt_m=self.scenario.home_alt_m, gps_enabled=spec.gps_enabled,
            # each boat's sensor noise is its own stream, reproducible from the run seed
            seed=self.scenario.seed * 1000 + index, signing_key=self.signing_key,
            serial_link=None if self.serial_dir is None else self.serial_dir / serial_link_name(spec.boat_id))
        channels = tuple(int(t.servo_channel) for t in model.thrusters)
        ranges = tuple(self._servo_range(autopilot, ch) for ch in channels)
        return SimBoat(spec=spec, vessel=vessel, autopilot=autopilot, servo_channels=channels,
                       servo_ranges=ranges, truth=vessel.truth(0.0),
                       thruster_commands=[0.0] * len(channels))

    @staticmethod
    def _servo_range(autopilot: AutopilotEmulator, channel: int) -> tuple[float, float, float]:
        params = autopilot.params
        return (params.get(f"SERVO{channel}_MIN"), params.get(f"SERVO{channel}_TRIM"),
                params.get(f"SERVO{channel}_MAX"))

    # ------------------------------------------------------------------ step

    def _substep(self) -> None:
        """Every boat one substep together, then what leaves the simulator at the
        new instant: the path for cameras (one scene needs every boat at the same
        instant) and for a run that is not lockstepped."""
        dt_s = self.scenario.physics_dt_s
        # One poll for every boat's link: most substeps nobody has sent anything,
        # and a failed read per boat per substep cost more than the autopilot loop.
        readable = set(select.select(self._autopilot_fds, [], [], 0.0)[0]) if self._autopilot_fds else ()
        for boat, fd in zip(self.boats, self._autopilot_fds):
            self._advance_boat(boat, self._physics_steps, read_link=fd in readable)
        self._physics_steps += 1
        self.sim_time_s = self._physics_steps * dt_s
        self._emit_instant()

    def _advance_boat(self, boat: SimBoat, step: int, *, read_link: bool) -> None:
        """One boat's autopilot loop at physics step `step` and its hull's physics
        step to the next. Instants come from the step count (not by adding dt), so
        control-step boundaries stay exact and are the same floats whichever way
        the boats are stepped. Nothing here reads another boat: the water is a
        function of time and place, so boats can be stepped in any order."""
        dt_s = self.scenario.physics_dt_s
        now_s = step * dt_s
        if self.faults:
            self._apply_faults(boat, now_s)
        if read_link:
            boat.autopilot.handle_incoming(now_s)
        pwm_us = boat.autopilot.update(now_s, dt_s, self._autopilot_view(boat))
        boat.thruster_commands = [
            pwm_to_command(pwm_us[ch - 1], *rng) if pwm_us[ch - 1] > 0 else 0.0
            for ch, rng in zip(boat.servo_channels, boat.servo_ranges)]
        gust_ned_mps = None
        if boat.faults.faults:
            boat.thruster_commands = boat.faults.pod_commands(boat.thruster_commands)
            gust_ned_mps = self.environment.gust_ned(boat.faults.gusts)
        boat.vessel.step(dt_s, boat.thruster_commands, self.environment, now_s, gust_ned_mps=gust_ned_mps)
        boat.truth = boat.vessel.truth((step + 1) * dt_s)

    def _emit_instant(self) -> None:
        """What leaves the simulator at the current instant, perception first so a
        boat that ticks on this instant's telemetry already has it."""
        if self._cameras_on:
            self._capture_frames()
        for boat in self.boats:
            self._emit_boat(boat, self.sim_time_s)

    def _emit_boat(self, boat: SimBoat, now_s: float) -> None:
        if boat.perception_queue:
            self._deliver_perception(boat, now_s)
        boat.autopilot.send_due_telemetry(now_s, self._autopilot_view(boat))
        boat.telemetry_sent_wall = time.monotonic()

    @staticmethod
    def _autopilot_view(boat: SimBoat) -> VehicleTruth:
        """The truth as the boat's own sensors frame it: a compass mounted off the
        bow rotates the heading the autopilot (and so the boat process) sees."""
        offset = boat.spec.compass_offset_rad
        if offset == 0.0:
            return boat.truth
        t = boat.truth
        heading = math.atan2(math.sin(t.heading_rad + offset), math.cos(t.heading_rad + offset))
        return replace(t, heading_rad=heading)

    def _sense(self, step_index: int) -> None:
        """Capture what every boat's cameras see now; it is delivered after the latency."""
        if self.relative_sensor is None or step_index % self._sensing_every_steps:
            return
        ids = [b.boat_id for b in self.boats]
        north = np.array([b.truth.north_m for b in self.boats])
        east = np.array([b.truth.east_m for b in self.boats])
        heading = np.array([b.truth.heading_rad for b in self.boats])
        records = self.relative_sensor.observe(self.sim_time_s, ids, north, east, heading)
        hazards = {}
        if self.scenario.obstacles:
            hazards = self.relative_sensor.observe_obstacles(self.sim_time_s, ids, north, east, heading,
                                                             self.scenario.obstacles)
        deliver_at = self.sim_time_s + self.relative_sensor.config.latency_s - 1e-9
        for boat in self.boats:
            if boat.faults.disabled:
                continue             # its process has stopped: nothing would read them
            seen = boat.faults.sees(records[boat.boat_id])
            near_hazards = boat.faults.sees(hazards.get(boat.boat_id))
            header = observations_header_json(round(self.sim_time_s * 1000), seen, near_hazards)
            boat.perception_queue.append((deliver_at, header, b""))
            if self.relative_sensor.config.latency_s <= 0:
                self._deliver_perception(boat, self.sim_time_s)

    def _deliver_perception(self, boat: SimBoat, now_s: float) -> None:
        while boat.perception_queue and boat.perception_queue[0][0] <= now_s:
            _, header, payload = boat.perception_queue.pop(0)
            boat.perception.send(header, payload)

    def _apply_faults(self, boat: SimBoat, now_s: float) -> None:
        """What the boat's faults do at now_s, applied to its link, its autopilot's GPS
        and serial port (the thruster and camera faults act where their commands and
        frames pass)."""
        was, now = boat.faults, self.faults.at(boat.boat_id, now_s)
        if was.link_dropped and not now.link_dropped and not boat.attached:
            # the link is back and its process is alive: wait for it again, so
            # the steps after the drop do not depend on how fast it reconnects
            boat.attached, boat.missed_steps = True, 0
            if self.log:
                self.log.event("boat_attached", now_s, boat=boat.boat_id, reason="its link is back")
        boat.autopilot.set_link_down(now.link_dropped)
        step = round(now_s / self.scenario.physics_dt_s)
        boat.autopilot.set_link_delay(*stepped_link_delay(
            boat.autopilot.link_delay_s, now.link_delay_s, step, self.scenario.physics_dt_s,
            self.scenario.substeps_per_control_step, self.scenario.control_period_s))
        if was.gps_lost or now.gps_lost:
            boat.autopilot.set_gps_lost(now.gps_lost)
        port = boat.autopilot.serial
        if port is not None and port.present == now.serial_gone:
            device = port.device_name
            boat.autopilot.set_serial_present(not now.serial_gone)
            if self.log:
                self.log.event("serial_gone" if now.serial_gone else "serial_back", now_s, boat=boat.boat_id,
                               device=device if now.serial_gone else port.device_name)
        boat.faults = now

    def _fault_event(self, name: str, now_s: float, **fields) -> None:
        if self.log:
            self.log.event(name, now_s, **fields)

    @property
    def _cameras_on(self) -> bool:
        return bool(self.boats) and self.boats[0].camera_rig is not None

    @property
    def rtf_so_far(self) -> float:
        if self.scenario_wall_start is None:
            return 0.0
        return self.sim_time_s / max(1e-9, time.monotonic() - self.scenario_wall_start)

    # -------------------------------------------------------------- lockstep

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

    # ------------------------------------------------------------------ run

    def _formation_held(self) -> bool:
        """e_f (truth) below the scenario's tolerance for end.hold_s."""
        from onboard.formation.metrics import formation_error
        from onboard.formation.spares import scored_shape
        if self._shape is None:
            from onboard.formation.shapes import load_shape
            self._shape = load_shape(self.scenario.fleet.shape)
            self._by_id = {b.boat_id: b for b in self.boats}
        shape = self._shape
        if shape.spares:
            # e_f on the places filled, once every bay to be disabled is
            out = disabled_bays(self.faults.faults)
            if any(at_s > self.sim_time_s for at_s in out.values()):
                self._converged_steps = 0
                return False
            shape = scored_shape(shape, out)
        positions = [(self._by_id[i].truth.north_m, self._by_id[i].truth.east_m) for i in shape.ids]
        tolerance = float(self.scenario.metrics.get("tolerance_m", 0.1))
        if formation_error(positions, shape).e_f_m < tolerance:
            self._converged_steps += 1
        else:
            self._converged_steps = 0
        return self._converged_steps * self.scenario.control_period_s >= self.scenario.end.hold_s

    def _station_held(self) -> bool:
        """Every boat within end.radius_m of its dock stand-off point for end.hold_s."""
        from hil_sim.scenario import standoff_point_ned
        radius = self.scenario.end.radius_m
        all_in = True
        for boat in self.boats:
            standoff = boat.spec.boat_config.get("mission", {}).get("standoff_cube_m")
            if standoff is None:
                return False
            north, east = standoff_point_ned(self.scenario.cube, standoff)
            all_in &= math.hypot(boat.truth.north_m - north, boat.truth.east_m - east) <= radius
        if not all_in:
            self._held_since_s = None          # the hold must be unbroken
        elif self._held_since_s is None:
            self._held_since_s = self.sim_time_s
        return self._held_since_s is not None and self.sim_time_s - self._held_since_s >= self.scenario.end.hold_s

    def mission_complete(self) -> bool:
        """Every boat within the end radius of the last waypoint of its mission."""
        radius = self.scenario.end.radius_m
        for boat in self.boats:
            waypoints = boat.spec.boat_config.get("mission", {}).get("waypoints_ned_m")
            if not waypoints:
                return False
            north, east = waypoints[-1]
            if math.hypot(boat.truth.north_m - north, boat.truth.east_m - east) > radius:
                return False
        return True

    def run(self, duration_s: float | None = None,
            on_progress: Callable[[str], None] | None = None,
            on_step: Callable[["SimRunner"], None] | None = None) -> RunSummary:
        duration_s = self.scenario.duration_s if duration_s is None else duration_s
        control_period_s = self.scenario.control_period_s
        substeps = self.scenario.substeps_per_control_step
        startup_begin = time.monotonic()
        if self.wait_for_boats and not self._wait_for_all_boats(on_progress):
            return self._summary(0.0, time.monotonic() - startup_begin,
                                 "stopped" if self.stop_requested else "startup_timeout")
        startup_wall_s = time.monotonic() - startup_begin
        if self.log:
            self.log.event("scenario_start", 0.0, startup_wall_s=round(startup_wall_s, 3))
        wall_start = self.scenario_wall_start = time.monotonic()
        self._cpu_start_s = time.process_time()
        self._emit_instant()
        step_index = 0
        total_steps = math.ceil(duration_s / control_period_s - 1e-9)
        ended_by = "duration"
        while step_index < total_steps:
            if self.stop_requested:
                ended_by = "stopped"
                break
            if self.log:
                self._log_boat_steps()
            if on_step:
                on_step(self)
            if self.scenario.end.when == "mission_complete" and self.mission_complete():
                ended_by = "mission_complete"
                break
            if self.scenario.end.when == "converged" and self._formation_held():
                ended_by = "converged"
                break
            if self.scenario.end.when == "station_held" and self._station_held():
                ended_by = "station_held"
                break
            self._sense(step_index)
            if self.lockstep:
                self._lockstep_control_step(substeps)
            else:
                for _ in range(substeps):
                    self._substep()
            step_index += 1
            if not self.lockstep:
                ahead_s = self.sim_time_s / self.speed_factor - (time.monotonic() - wall_start)
                if ahead_s > 0:
                    time.sleep(ahead_s)
            if on_progress and step_index % 10 == 0:
                on_progress(None)
        return self._summary(self.sim_time_s, time.monotonic() - wall_start, ended_by, startup_wall_s)

    def _log_boat_steps(self) -> None:
        """One run-log record per boat for the current control step."""
        for boat in self.boats:
            truth = boat.truth
            self.log.write(boat_step_record(
                self.sim_time_s, boat.boat_id, truth, boat.thruster_commands,
                boat.autopilot.mode_name, boat.autopilot.armed, boat.attached,
                current_ned_mps=self.environment.current_ned(truth.north_m, truth.east_m),
                wind_ned_mps=self.environment.wind_ned(self.sim_time_s,
                                                       self.environment.gust_ned(boat.faults.gusts))))

    def _summary(self, sim_time_s: float, wall_time_s: float, ended_by: str,
                 startup_wall_s: float = 0.0) -> RunSummary:
        latencies = self.step_latencies_ms
        cpu_s = None if self._cpu_start_s is None else time.process_time() - self._cpu_start_s
        return RunSummary(sim_time_s=sim_time_s, wall_time_s=wall_time_s,
                          rtf=sim_time_s / wall_time_s if wall_time_s > 0 else 0.0,
                          startup_wall_s=startup_wall_s, lockstep_timeouts=self.lockstep_timeouts,
                          ended_by=ended_by,
                          step_latency_p50_ms=float(np.percentile(latencies, 50)) if latencies else None,
                          step_latency_p99_ms=float(np.percentile(latencies, 99)) if latencies else None,
                          sim_cpu_pct=(100.0 * cpu_s / wall_time_s) if cpu_s is not None and wall_time_s > 0
                          else None,
                          unconfirmed_sends=sum(b.perception.unconfirmed_sends for b in self.boats
                                                if b.perception is not None))

    def close(self) -> None:
        for boat in self.boats:
            boat.autopilot.close()
            if boat.perception:
                boat.perception.close()
