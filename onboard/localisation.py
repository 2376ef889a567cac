"""Own-boat localisation: camera frames -> VisionPipeline -> cube fixes -> EKF,
with the IMU (and GPS, when there is one) feeding the same filter, and the
paper's EWMA baseline beside it. Pure: no sockets, no asyncio, no wall clock;
every time comes from the caller, on the boat clock (onboard/clock.py:
autopilot time plus the reboot offset).

    front = VisionFrontEnd(vision_config, own_boat_id)
    loc = Localiser(front, EkfConfig(), EwmaConfig())
    loc.add_attitude(t_ms, roll, pitch, heading, yaw_rate)   # every ATTITUDE
    loc.add_gps(t_s, north_m, east_m, sigma_m)               # every new GNSS fix
    out = loc.process_frame(frame, offset_ms)                # every frame, in the tick
    est = loc.estimate(now_s)                                # at the control tick
    est.own_state, est.ekf, est.ewma, est.gps_only

How a cube fix becomes a measurement (docs/estimation.md "Which camera
measurement to send", docs/docking.md):

- a `pose` fix (the cube's full pose from its tags, inverted against the cube's
  known world pose) is a `cube_pose`: position, and the tags' heading, which the
  EKF uses only within `cube.pose_heading_max_range_m`. Its position does not
  depend on the compass.
- a `bearing` fix (the tags' range and bearing) is sent as what the camera
  measured, a `cube_relative`: its level body frame vector from the body origin
  to the seen tags' centre (CubeFix.body_vector), with its covariance without
  the compass, so the filter combines the vector with its own heading and the
  compass is not counted twice. Its world position (with the compass) goes to
  the EWMA baseline only.

The attitude handed to the vision pipeline is the IMU's at the frame's capture
time (perception/attitude_history.py), as VisionPipeline.process requires;
frames arrive `frame_latency_s` after capture and the EKF replays them into its
history at their capture time.

`VisionFrontEnd` is usable alone (the formation mission with `camera`
fidelity needs the neighbour records of each FrameResult, not the EKF).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from onboard.control.own_state import OwnState
from onboard.estimation import (EkfConfig, EkfEstimate, EwmaBaseline, EwmaConfig, EwmaEstimate,
                                MotionInput, OwnStateEKF, own_state_from_ekf)
from onboard.perception.attitude_history import AttitudeHistory
from onboard.perception.cube import CubeFix
from onboard.perception.frame import Frame, FrameError, frame_from_packet
from onboard.perception.pose import Attitude
from onboard.perception.record import NeighbourRecord
from onboard.perception.vision import DetectedFrame, VisionConfig, VisionPipeline, VisionResult
from onboard.perception.wire import Packet

@dataclass
class FrontEndCounters:
    frames: int = 0                 # frames processed (good or bad)
    bad_frames: int = 0             # could not be used (decode, size, maths): no fix, no crash
    no_attitude: int = 0            # good frames dropped: no IMU attitude near their capture time
    cube_fixes: int = 0
    neighbour_records: int = 0
    detect_ms_total: float = 0.0
    per_camera: dict[str, int] = field(default_factory=dict)

    def summary(self) -> dict:
        """The counters as the boat log's shutdown record gives them."""
        return dict(frames=self.frames, bad_frames=self.bad_frames, frames_without_attitude=self.no_attitude,
                    cube_fixes=self.cube_fixes, neighbour_records_from_frames=self.neighbour_records,
                    detect_ms_mean=round(self.detect_ms_total / max(1, self.frames - self.bad_frames), 2))


@dataclass(frozen=True)
class FrameResult:
    """One frame through the front end. `capture_ms` and the neighbour records'
    capture times are on the boat clock; `result` is None only when the frame
    could not be decoded at all."""
    capture_ms: int | None
    result: VisionResult | None
    attitude: Attitude | None
    error: str | None = None
    neighbours: tuple[NeighbourRecord, ...] = ()

    @property
    def cube_fix(self) -> CubeFix | None:
        return None if self.result is None else self.result.cube_fix


class VisionFrontEnd:
    """Frames -> VisionPipeline with the IMU attitude at each frame's capture time."""

    def __init__(self, config: VisionConfig, own_boat_id: int | None, attitude_keep_ms: int = 3000,
                 attitudes: AttitudeHistory | None = None):
        """`attitudes`: a history the caller feeds (and shares); by default one of its own,
        fed through add_attitude."""
        self.config = config
        self.pipeline = VisionPipeline(config, own_boat_id)
        self.attitudes = attitudes if attitudes is not None else AttitudeHistory(attitude_keep_ms)
        self.counters = FrontEndCounters()

    def close(self) -> None:
        self.pipeline.close()

    def add_attitude(self, time_ms: int, roll_rad: float, pitch_rad: float, heading_rad: float) -> None:
        self.attitudes.add(time_ms, roll_rad, pitch_rad, heading_rad)

    def reset(self) -> None:
        """Autopilot reboot: the attitude history is of another clock."""
        self.attitudes.clear()

    def process_packet(self, packet: Packet, offset_ms: int) -> FrameResult:
        """A wire `frame` packet (its time_boot_ms on the autopilot clock; offset_ms
        = the boat clock's reboot offset). A packet that is no usable frame gives
        a FrameResult with `error` and nothing else."""
        try:
            frame = frame_from_packet(packet)
        except FrameError as exc:
            self.counters.frames += 1
            self.counters.bad_frames += 1
            return FrameResult(None, None, None, str(exc))
        return self.process(frame, offset_ms)

    def process(self, frame: Frame, offset_ms: int) -> FrameResult:
        return self._process(frame, offset_ms, None)

    def process_detected(self, detected: DetectedFrame, offset_ms: int) -> FrameResult:
        """A frame whose tags a camera's detector thread already found
        (onboard/perception/camera_feed.py): the geometry, here and now."""
        if detected.frame is None:
            self.counters.frames += 1
            self.counters.bad_frames += 1
            return FrameResult(None, None, None, detected.error)
        return self._process(detected.frame, offset_ms, detected)

    def process_input(self, item: Packet | DetectedFrame, offset_ms: int) -> FrameResult:
        """What a mission's tick is handed: a `frame` packet of the perception
        stream, or a detected frame of the boat's own cameras."""
        if isinstance(item, DetectedFrame):
            return self.process_detected(item, offset_ms)
        return self.process_packet(item, offset_ms)

    def _process(self, frame: Frame, offset_ms: int, detected: DetectedFrame | None) -> FrameResult:
        c = self.counters
        c.frames += 1
        if not isinstance(frame, Frame):
            c.bad_frames += 1
            return FrameResult(None, None, None, f"not a frame: {type(frame).__name__}")
        capture_ms = int(frame.capture_time_boot_ms) + int(offset_ms)
        attitude = self.attitudes.at(capture_ms)
        if attitude is None:
            c.no_attitude += 1
            return FrameResult(capture_ms, None, None, "no IMU attitude at the frame's capture time")
        if detected is None:
            result = self.pipeline.process(frame, attitude)
        else:
            result = self.pipeline.locate(detected, attitude)
        if result.error is not None:
            c.bad_frames += 1
            return FrameResult(capture_ms, result, attitude, result.error)
        c.per_camera[frame.camera.name] = c.per_camera.get(frame.camera.name, 0) + 1
        c.detect_ms_total += result.detect_ms
        c.neighbour_records += len(result.neighbours)
        if result.cube_fix is not None:
            c.cube_fixes += 1
        neighbours = tuple(r if r.capture_ms == capture_ms else replace(r, capture_ms=capture_ms)
                           for r in result.neighbours)
        return FrameResult(capture_ms, result, attitude, None, neighbours)


@dataclass(frozen=True)
class LocalisationEstimate:
    """Everything the localiser believes at `time_s`."""
    time_s: float
    ekf: EkfEstimate | None              # None: not localised yet (no cube fix or GPS fix)
    own_state: OwnState | None           # the controllers' view of `ekf`
    ewma: EwmaEstimate | None            # the paper's baseline (None: no fix within its window)
    gps_only: EkfEstimate | None         # the same EKF fed IMU + GPS only (None: no GPS)

    @property
    def position_sigma_m(self) -> float | None:
        return None if self.ekf is None else self.ekf.position_sigma_m


@dataclass
class LocaliserCounters:
    pose_fixes: int = 0
    bearing_fixes: int = 0
    gps_fixes: int = 0
    last_cube_fix_s: float | None = None
    # outcome of each cube measurement fed to the EKF (accepted, rejected, reset, ...)
    cube_outcomes: dict[str, int] = field(default_factory=dict)


class Localiser:
    """The boat's own pose from the cube (and GPS), fused in the EKF."""

    def __init__(self, front_end: VisionFrontEnd, ekf_config: EkfConfig | None = None,
                 ewma_config: EwmaConfig | None = None, gps_only_baseline: bool = True):
        self.front_end = front_end
        self.ekf_config = ekf_config or EkfConfig()
        self.ekf = OwnStateEKF(self.ekf_config)
        self.ewma = EwmaBaseline(ewma_config or EwmaConfig())
        self.gps_only_baseline = gps_only_baseline
        self.gps_only: OwnStateEKF | None = None       # made at the first GPS fix
        self._last_attitude: tuple[float, float, float] | None = None   # t_s, heading, yaw rate
        self.counters = LocaliserCounters()

    # ------------------------------------------------------------------ inputs
    def add_attitude(self, time_ms: int, roll_rad: float, pitch_rad: float, heading_rad: float,
                     yaw_rate_radps: float) -> None:
        """One IMU/AHRS sample (ATTITUDE): into the attitude history for the
        frames, and heading + yaw rate into the EKF(s)."""
        if not all(math.isfinite(v) for v in (roll_rad, pitch_rad, heading_rad, yaw_rate_radps)):
            return
        self.front_end.add_attitude(time_ms, roll_rad, pitch_rad, heading_rad)
        t_s = time_ms / 1000.0
        self._last_attitude = (t_s, heading_rad, yaw_rate_radps)
        for ekf in (self.ekf, self.gps_only):
            if ekf is not None:
                ekf.update_heading(t_s, heading_rad)
                ekf.update_yaw_rate(t_s, yaw_rate_radps)

    def add_gps(self, time_s: float, north_m: float, east_m: float, sigma_m: float | None = None,
                vel_north_mps: float | None = None, vel_east_mps: float | None = None) -> str:
        """One new GNSS fix in local NED (each fix once: see docs/estimation.md)."""
        self.counters.gps_fixes += 1
        self.ewma.add_gps(time_s, north_m, east_m)
        if self.gps_only_baseline and self.gps_only is None:
            self.gps_only = OwnStateEKF(self.ekf_config)
            if self._last_attitude is not None:
                t, h, r = self._last_attitude
                self.gps_only.update_heading(t, h)
                self.gps_only.update_yaw_rate(t, r)
        outcome = None
        for ekf in (self.ekf, self.gps_only):
            if ekf is None:
                continue
            result = ekf.update_gps_position(time_s, north_m, east_m, sigma_m)
            if vel_north_mps is not None and vel_east_mps is not None:
                ekf.update_gps_velocity(time_s, vel_north_mps, vel_east_mps)
            if ekf is self.ekf:
                outcome = result
        return outcome

    def set_surge_command(self, time_s: float, speed_mps: float | None) -> None:
        """The speed through the water the boat is told to make from time_s on, for
        the EKF's prediction (None: constant velocity, the default)."""
        self.ekf.set_command(time_s, MotionInput(surge_cmd_mps=speed_mps))

    def process_packet(self, packet: Packet, offset_ms: int) -> FrameResult:
        return self._use(self.front_end.process_packet(packet, offset_ms))

    def process_input(self, item: Packet | DetectedFrame, offset_ms: int) -> FrameResult:
        return self._use(self.front_end.process_input(item, offset_ms))

    def process_frame(self, frame: Frame, offset_ms: int) -> FrameResult:
        return self._use(self.front_end.process(frame, offset_ms))

    def _use(self, out: FrameResult) -> FrameResult:
        fix = out.cube_fix
        if fix is not None:
            self.add_cube_fix(fix, out.capture_ms / 1000.0)
        return out

    def add_cube_fix(self, fix: CubeFix, capture_s: float) -> str:
        """A cube fix (captured at capture_s, boat clock) into the EKF and the EWMA:
        a bearing fix as the level body frame vector it measured, turned into the
        world only by the EKF's model with the filter's own heading."""
        c = self.counters
        c.last_cube_fix_s = capture_s if c.last_cube_fix_s is None else max(c.last_cube_fix_s, capture_s)
        self.ewma.add_cube(capture_s, fix.north_m, fix.east_m)
        body = fix.body_vector
        if body is None:
            c.pose_fixes += 1
            outcome = self.ekf.update_cube_fix(capture_s, fix.north_m, fix.east_m, fix.range_m,
                                               heading_rad=fix.heading_rad,
                                               position_cov_m2=fix.cov_ne_m2,
                                               heading_sigma_rad=fix.heading_sd_rad)
        else:
            c.bearing_fixes += 1
            outcome = self.ekf.update_cube_relative(capture_s, body.fwd_m, body.stbd_m, body.target_north_m,
                                                    body.target_east_m, body.cov_m2)
        c.cube_outcomes[outcome] = c.cube_outcomes.get(outcome, 0) + 1
        return outcome

    def reset(self) -> None:
        """Autopilot reboot: its origin and clock may have moved."""
        self.ekf.reset()
        if self.gps_only is not None:
            self.gps_only.reset()
        self.ewma = EwmaBaseline(self.ewma.cfg)
        self.front_end.reset()
        self._last_attitude = None

    # ------------------------------------------------------------------ output
    def estimate(self, now_s: float) -> LocalisationEstimate:
        ekf = self.ekf.estimate(now_s)
        own = None if ekf is None else own_state_from_ekf(ekf, self.ekf_config.fresh_position_sigma_m)
        gps_only = None if self.gps_only is None else self.gps_only.estimate(now_s)
        return LocalisationEstimate(now_s, ekf, own, self.ewma.estimate(now_s), gps_only)


# ----------------------------------------------------------------------------- GNSS

# ArduPilot's flat-earth conversion (libraries/AP_Common/Location.cpp, Location::offset
# and get_distance_NE): 1e-7 degree of latitude is LOCATION_SCALING_FACTOR metres, a
# longitude step is that times cos(latitude). Good to centimetres over a harbour.
LOCATION_SCALING_FACTOR_M = 0.011131884502145034
# A GPS_RAW_INT time_usec within this of the autopilot's boot clock is boot time;
# ArduPilot itself sends the fix's UNIX epoch time there, which the boat replaces
# with the arrival time on the autopilot clock.
_BOOT_TIME_TOLERANCE_MS = 10_000


@dataclass(frozen=True)
class GpsFix:
    time_s: float            # boat clock
    north_m: float           # local NED (the autopilot's EKF origin)
    east_m: float
    vel_north_mps: float | None
    vel_east_mps: float | None


class GpsFixReader:
    """GNSS fixes (GPS_RAW_INT lat/lon) in the autopilot's local NED frame, each new
    fix once. The frame's origin is not in GPS_RAW_INT: it is recovered from a
    GLOBAL_POSITION_INT and a LOCAL_POSITION_NED of the same instant (the
    autopilot's one estimate in both frames), which works the same with ArduPilot
    and with the emulator, whatever the origin. No origin yet: no fix."""

    def __init__(self):
        self._global: tuple[int, int, int] | None = None     # time_boot_ms, lat_e7, lon_e7
        self._local: tuple[int, float, float] | None = None  # time_boot_ms, x, y
        self.origin_e7: tuple[float, float] | None = None
        self._last_key: tuple[int, int, int] | None = None
        self.last_fix: GpsFix | None = None

    def reset(self) -> None:
        self.__init__()

    def global_position(self, time_boot_ms: int, lat_e7: int, lon_e7: int) -> None:
        if lat_e7 == 0 and lon_e7 == 0:
            return                          # ArduPilot's "no position"
        self._global = (time_boot_ms, lat_e7, lon_e7)
        self._pair()

    def local_position(self, time_boot_ms: int, north_m: float, east_m: float) -> None:
        self._local = (time_boot_ms, north_m, east_m)
        self._pair()

    def _pair(self) -> None:
        if self._global is None or self._local is None or self._global[0] != self._local[0]:
            return
        _, lat, lon = self._global
        _, x, y = self._local
        lat0 = lat - x / LOCATION_SCALING_FACTOR_M
        scale = max(math.cos(math.radians(lat0 * 1e-7)), 0.01)
        self.origin_e7 = (lat0, lon - y / (LOCATION_SCALING_FACTOR_M * scale))

    def to_ned(self, lat_e7: int, lon_e7: int) -> tuple[float, float]:
        lat0, lon0 = self.origin_e7
        scale = max(math.cos(math.radians(lat0 * 1e-7)), 0.01)
        return ((lat_e7 - lat0) * LOCATION_SCALING_FACTOR_M,
                (lon_e7 - lon0) * LOCATION_SCALING_FACTOR_M * scale)

    def raw_fix(self, fix_type: int, lat_e7: int, lon_e7: int, time_usec: int, vel_cmps: int,
                cog_cdeg: int, latest_ap_ms: int | None, offset_ms: int) -> GpsFix | None:
        """A GPS_RAW_INT -> a new fix in local NED, or None (no 3-D fix, the same fix
        again, or no origin yet). Velocity from ground speed and course (65535 =
        unknown)."""
        if fix_type < 3 or self.origin_e7 is None or latest_ap_ms is None:
            return None
        key = (time_usec, lat_e7, lon_e7)
        if key == self._last_key:
            return None
        self._last_key = key
        stamp_ms = time_usec // 1000
        if abs(stamp_ms - latest_ap_ms) > _BOOT_TIME_TOLERANCE_MS:
            stamp_ms = latest_ap_ms
        north, east = self.to_ned(lat_e7, lon_e7)
        vn = ve = None
        if vel_cmps != 65535 and cog_cdeg != 65535:
            speed = vel_cmps / 100.0
            course = math.radians(cog_cdeg / 100.0)
            vn, ve = speed * math.cos(course), speed * math.sin(course)
        self.last_fix = GpsFix((stamp_ms + offset_ms) / 1000.0, north, east, vn, ve)
        return self.last_fix
