"""The simulator loop: water, boats and their emulated autopilots, and time.

The simulator owns time. Each control step (scenario.control_period_s, 0.1 s by
default) is a lockstep boundary: telemetry for that instant goes out, and at
`--speed max` each attached boat's autopilot and hull run the step's substeps
(>= 50 Hz) as soon as that boat's companion has answered (sent a control
command), or after a timeout; the exchange is hil_sim/lockstep.py. At a
real-time factor the loop never waits for boats; it sleeps to keep sim time =
factor * wall time. This module holds time and the order of a step: faults
(hil_sim/fault_effects.py), the autopilot loop, the hull's physics, then what
leaves the simulator at the new instant (perception first, then telemetry).

The emulated autopilots boot at scenario time 0: their time_boot_ms is the
scenario time, and the boat processes take their clock from it. Whether the
scenario's `end.when` is met is judged each control step by
hil_sim/end_conditions.py.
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
from hil_sim.end_conditions import (formation_within, mission_complete, on_stations, scoring_shape,
                                    station_hold_start)
from hil_sim.fault_effects import apply_faults
from hil_sim.faults import NO_FAULTS, Fault, FaultSchedule, FaultState, disabled_bays
from hil_sim.lockstep import LockstepExchange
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
from onboard.formation.shapes import load_shape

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


class SimRunner(LockstepExchange):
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
                                    on_event=self.log.event if self.log else None, serial_outages=serial_outages)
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
            boat.camera_rig.set_conditions(boat.faults.camera_conditions)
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
            apply_faults(boat, self.faults.at(boat.boat_id, now_s), now_s, self.scenario, self.log)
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
            seen = boat.faults.sees(records[boat.boat_id], boat.truth.heading_rad)
            near_hazards = boat.faults.sees(hazards.get(boat.boat_id), boat.truth.heading_rad)
            header = observations_header_json(round(self.sim_time_s * 1000), seen, near_hazards)
            boat.perception_queue.append((deliver_at, header, b""))
            if self.relative_sensor.config.latency_s <= 0:
                self._deliver_perception(boat, self.sim_time_s)

    def _deliver_perception(self, boat: SimBoat, now_s: float) -> None:
        while boat.perception_queue and boat.perception_queue[0][0] <= now_s:
            _, header, payload = boat.perception_queue.pop(0)
            boat.perception.send(header, payload)

    @property
    def _cameras_on(self) -> bool:
        return bool(self.boats) and self.boats[0].camera_rig is not None

    @property
    def rtf_so_far(self) -> float:
        if self.scenario_wall_start is None:
            return 0.0
        return self.sim_time_s / max(1e-9, time.monotonic() - self.scenario_wall_start)

    # ------------------------------------------------------------------ run

    def _end_reached(self) -> str | None:
        """The scenario's end.when, if it is met at this control step (what it
        has to have held for carries from step to step here)."""
        end = self.scenario.end
        truths = {b.boat_id: b.truth for b in self.boats}
        if end.when == "mission_complete":
            done = mission_complete(self.scenario.boats, truths, end.radius_m)
        elif end.when == "converged":
            done = self._formation_held(truths)
        elif end.when == "station_held":
            reached = on_stations(self.scenario.boats, truths, self.scenario.cube, end.radius_m)
            self._held_since_s = station_hold_start(self._held_since_s, reached, self.sim_time_s)
            done = self._held_since_s is not None and self.sim_time_s - self._held_since_s >= end.hold_s
        else:
            return None
        return end.when if done else None

    def _formation_held(self, truths: dict[int, VehicleTruth]) -> bool:
        """e_f (truth) below the scenario's tolerance for end.hold_s."""
        if self._shape is None:
            self._shape = load_shape(self.scenario.fleet.shape)
        shape = scoring_shape(self._shape, disabled_bays(self.faults.faults), self.sim_time_s)
        if shape is None:
            self._converged_steps = 0
            return False
        tolerance_m = float(self.scenario.metrics.get("tolerance_m", 0.1))
        self._converged_steps = self._converged_steps + 1 if formation_within(shape, truths, tolerance_m) else 0
        return self._converged_steps * self.scenario.control_period_s >= self.scenario.end.hold_s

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
            reached = self._end_reached()
            if reached:
                ended_by = reached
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
