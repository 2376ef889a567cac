"""The mission protocol: the one shape every mission of the boat process has.

A mission is a plug-in (in the spirit of ArduPilot's `Mode`, MOOS-IvP's
behaviours, MAVSDK's plugins). The boat process (onboard/app.py) wires the
link, the clock, the perception stream and the output, and knows no mission by
name: the registry (onboard/mission/registry.py) maps the config's
`mission.type` to a class, and the process talks to it only through this
protocol. docs/boat-process.md, "Writing a mission", has a small example.

What a mission declares (class attributes):

- `kind` and `Config`: the `mission.type` it answers to and the dataclass of its
  `mission:` section, read by `read_config` (the generic reader unless the
  mission needs cross-checks, e.g. loading a gains file once).
- `steering_telemetry`: the autopilot messages its tick reads. The tick waits
  for them (onboard/clock.py tick rule) and the client asks for them at
  `autopilot.stream_rate_hz`; `extra_streams_hz` adds messages at set rates.
- `perception_packets`: the perception-stream packet types it reads
  (`observations`, `frame`); none: no stream is opened.
- `speed_loop`: `closed` when its steering state has a speed over ground (the
  speed PI closes on it), `open` when it has none (no GPS: the feed-forward map
  alone).
- `output_modes`: the output modes it can run with (GUIDED needs the
  autopilot's position estimate).
- `needs_vision` / `needs_estimation`: the `vision:` / `estimation:` sections
  are read (with their defaults) even when absent from the file.
- `takes_control`: False for a mission that never drives (idle): the process
  then never asks for a mode or arming and leaves the RC channels to the radio.
- `has_own_pose`: `own_pose_estimate` gives the mission's own position (from
  its own estimator), which `autopilot.external_nav` sends to the autopilot.

What it is called with (each call on the event loop, never concurrently):

    on_message(msg, kind, boat_ms)  every autopilot message, after the clock
    on_neighbour_records(records)   the records of every `observations` packet
    on_hazard_records(hazards)      the obstacles' records of a packet that has any
    prepare(now_s, frames)          each control tick, first: what it sees now
                                    (frames: the `frame` packets since the last tick)
    steering_state()                the state the heading loop reads (or None)
    step(state, now_s, dt_s)        only while in control with a fresh state
    tick_fields(now_s, state)       the mission's part of the tick's log record
    after_tick(now_s)               after the command went out (events)
    own_pose_estimate(now_s)        optional: its own position estimate now, with
                                    covariance, in local NED (for the autopilot's
                                    ExternalNav source); None when it has none
    start_fields(), describe()      the start record and the status line
    stats()                         counters for the shutdown record
    reset()                         the autopilot rebooted (its clock restarted)
    close()                         the process stops
    formation_shape()               the shape it holds (None: no formation), for
                                    the formation error a boat reports on the bus
    change_shape(shape, gains_file) the swarm command (onboard/comms/): swap to
                                    another shape and gains file, or raise
                                    MissionCommandError with the reason

Everything a mission computes is pure; it touches the world only through the
host's `emit` and `error`.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, ClassVar, Mapping, Protocol

from onboard.boat_log import log_value as round_or_none
from onboard.config_reader import Section, read_dataclass

if TYPE_CHECKING:
    from onboard.clock import AutopilotClock
    from onboard.config import BoatConfig
    from onboard.control.own_state import AttitudeState, OwnState
    from onboard.link.telemetry import TelemetryState


def attitude_log_fields(attitude: "AttitudeState | None", now_s: float) -> dict[str, Any]:
    """The ATTITUDE a tick steered on, for the log of a mission without a position."""
    if attitude is None:
        return dict(heading_rad=None, yaw_rate_radps=None, state_age_s=None)
    return dict(heading_rad=round_or_none(attitude.heading_rad, 5),
                yaw_rate_radps=round_or_none(attitude.yaw_rate_radps, 5),
                state_age_s=round_or_none(attitude.age_s(now_s), 3))


@dataclass(frozen=True, slots=True)
class Guidance:
    """What a mission wants this tick. `active` False: send the neutral command."""
    active: bool
    heading_cmd_rad: float | None = None   # the autopilot's heading frame, (-pi, pi]
    speed_cmd_mps: float = 0.0             # along the bow; < 0: astern


@dataclass(frozen=True, slots=True)
class PoseEstimate:
    """A mission's own position in the autopilot's local NED frame (the EKF origin
    the mission's coordinates are given in), at `time_s` on the boat clock. A boat
    floats: its height is the water surface, so the pose is horizontal."""
    time_s: float
    north_m: float
    east_m: float
    cov_ne_m2: tuple[float, float, float]   # (nn, ne, ee) of the position covariance
    reset_counter: int = 0                  # changes whenever the estimate jumped (a filter reset)


class MissionHost(Protocol):
    """What the boat process gives a mission."""
    cfg: "BoatConfig"
    clock: "AutopilotClock"
    telemetry: "TelemetryState"
    latest_ap_ms: int | None          # autopilot time of the newest time-stamped message
    perception_connected: bool

    def emit(self, event: str, message: str | None = None, **fields: Any) -> None: ...

    def error(self, where: str, exc: BaseException) -> None: ...


class MissionCommandError(Exception):
    """A mission cannot do what a swarm command asks; str() is the reason."""


class Mission:
    kind: ClassVar[str]
    Config: ClassVar[type]
    steering_telemetry: ClassVar[tuple[str, ...]] = ("ATTITUDE",)
    extra_streams_hz: ClassVar[Mapping[int, float]] = {}
    perception_packets: ClassVar[tuple[str, ...]] = ()
    speed_loop: ClassVar[str] = "closed"
    output_modes: ClassVar[tuple[str, ...]] = ("steer_throttle", "guided")
    needs_vision: ClassVar[bool] = False
    needs_estimation: ClassVar[bool] = False
    takes_control: ClassVar[bool] = True
    has_own_pose: ClassVar[bool] = False      # own_pose_estimate() can give a pose

    @classmethod
    def read_config(cls, section: Section, boat_id: int) -> Any:
        """The `mission:` section (its `type` already taken) -> cls.Config."""
        return read_dataclass(section, cls.Config, skip=("type",))

    @classmethod
    def adjust_vision(cls, vision: Any, mission_cfg: Any, section: Section) -> Any:
        """The vision config as this mission needs it (the dock's cube pose is its own)."""
        return vision

    def __init__(self, host: MissionHost):
        self.host = host
        self.cfg = host.cfg.mission
        self._announced_complete = False

    @property
    def completed(self) -> bool:
        """Whether the mission has announced its end (the process may then stand down)."""
        return self._announced_complete

    def announce_complete(self, message: str, **fields: Any) -> None:
        """The `mission_complete` event, once per run."""
        if not self._announced_complete:
            self._announced_complete = True
            self.host.emit("mission_complete", message, **fields)

    # ------------------------------------------------------------------ inputs
    def on_message(self, msg: Any, kind: str, boat_ms: int | None) -> None:
        pass

    def on_neighbour_records(self, records: list) -> None:
        pass

    def on_hazard_records(self, hazards: list) -> None:
        pass

    # ------------------------------------------------------------------ the tick
    def prepare(self, now_s: float, frames: list) -> None:
        pass

    def steering_state(self) -> "OwnState | AttitudeState | None":
        raise NotImplementedError

    def step(self, state: Any, now_s: float, dt_s: float) -> Guidance:
        raise NotImplementedError

    def tick_fields(self, now_s: float, state: Any) -> dict[str, Any]:
        return {}

    def after_tick(self, now_s: float) -> None:
        pass

    def own_pose_estimate(self, now_s: float) -> PoseEstimate | None:
        """The mission's own position estimate at the tick (None: it has none)."""
        return None

    # ------------------------------------------------------------------ lifecycle
    def start_fields(self) -> dict[str, Any]:
        return {}

    def describe(self) -> str:
        return self.kind

    def stats(self) -> dict[str, Any]:
        return {}

    def reset(self) -> None:
        pass

    def close(self) -> None:
        pass

    # ------------------------------------------------------------------ swarm commands
    def formation_shape(self) -> Any:
        return None

    def change_shape(self, shape: str, gains_file: str) -> str:
        raise MissionCommandError(f"mission {self.kind} has no shape to change")
