"""The boat's own-state estimator: a filterpy ExtendedKalmanFilter with
chi-square gating and replay of late measurements. Pure: no I/O, no asyncio, no
wall clock; every time comes from the caller (autopilot time, seconds).

State, motion model and frames: onboard/estimation/motion_model.py. The
measurements and their models: onboard/estimation/measurements.py. Reasons and
figures: docs/estimation.md.

Latency. Every input (measurement or motion command) is an event stamped with
the time it was taken. The filter keeps the events of the last `history_s`
seconds and the state after each. An event stamped before the newest one (a
camera fix that took 0.3 s through the detector, a GPS fix that arrives after
the IMU sample of the same instant) is inserted at its time: the state is
restored to the one just before it and every later event is applied again, so
the result is the same as if it had arrived on time. Older than the history:
dropped and counted (`too_old`).

Gating. Each measurement's normalised innovation squared y' S^-1 y is compared
with chi2.ppf(p, dof) for its own kind and dimension (EkfConfig.gates);
rejected ones are counted, and a run of rejections re-seeds the filter from the
measurement (GateConfig explains when).

Initialisation. Either `initialize(...)` with a known pose, or automatically at
the first position fix (GPS or cube) once a heading is known (from a heading
measurement no older than InitConfig.heading_max_age_s, or the cube fix's own).
After more than EkfConfig.max_gap_s without any input the filter starts again
the same way. Time stamps must be boat-clock times (onboard/clock.py: monotonic
across autopilot reboots); call `reset()` when the autopilot's origin moved.

One module of over 400 lines on purpose: the replay history, the gating and the
initialisation all act on the same filter state and its snapshots, so apart each
would reach into the others' internals.
"""
from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field, replace

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from .config import MEASUREMENT_KINDS, POSITION_KINDS, EkfConfig
from .measurements import (CubeFixMeasurement, CubeRelativeMeasurement, GpsPositionMeasurement,
                           GpsVelocityMeasurement, HeadingMeasurement, Measurement,
                           YawRateMeasurement)
from .motion_model import (E, N, NO_INPUT, PSI, R, U, V, MotionInput, StateLayout,
                           continuous_noise, discrete_transition, propagate,
                           velocity_over_ground, wrap_pi)

# Outcomes of feeding one measurement.
ACCEPTED = "accepted"
REJECTED = "rejected"            # failed the chi-square gate
RESET = "reset"                  # failed the gate once too often: the filter re-seeded from it
INITIALIZED = "initialized"      # the first position fix: the filter started from it
TOO_OLD = "too_old"              # stamped before the state history (or before initialisation)
NOT_INITIALIZED = "not_initialized"  # arrived before the filter could start (kept if useful)


class _BoatEKF(ExtendedKalmanFilter):
    """filterpy's EKF with the nonlinear state prediction of our motion model:
    filterpy's own predict_x is linear (x = F x + B u); predict() then does
    P = F P F' + Q with the F and Q we set per step."""

    def __init__(self, layout: StateLayout, cfg: EkfConfig):
        super().__init__(dim_x=layout.dim, dim_z=1)
        self.layout = layout
        self.cfg = cfg
        self.qc = continuous_noise(layout, cfg)
        self.step_s = 0.0
        self.command = NO_INPUT

    def predict_x(self, u=0):
        self.x = propagate(self.x, self.step_s, self.layout, self.cfg, self.command)

    def predict_over(self, dt_s: float, command: MotionInput, max_steps: int | None = None) -> None:
        """Predict dt_s ahead in equal sub-steps of at most cfg.max_step_s (fewer,
        longer ones if max_steps caps them). The sub-steps depend only on dt_s, so
        the same event sequence gives the same numbers whether it is processed
        live or replayed."""
        if dt_s <= 0.0:
            return
        steps = max(1, math.ceil(dt_s / self.cfg.max_step_s - 1e-9))
        if max_steps is not None:
            steps = min(steps, max_steps)
        h = dt_s / steps
        self.step_s = h
        self.command = command
        for _ in range(steps):
            self.F, self.Q = discrete_transition(self.x, h, self.layout, self.cfg, command, self.qc)
            self.predict()
            self.P = 0.5 * (self.P + self.P.T)


@dataclass
class KindStats:
    """What happened to the measurements of one kind (cumulative; a replay
    re-counts the events it re-applies, it does not count them twice)."""
    accepted: int = 0
    rejected: int = 0
    resets: int = 0
    too_old: int = 0
    not_initialized: int = 0
    last_nis: float | None = None

    def count(self, outcome: str, sign: int = 1) -> None:
        if outcome in (ACCEPTED, INITIALIZED):
            self.accepted += sign
        elif outcome == REJECTED:
            self.rejected += sign
        elif outcome == RESET:
            self.resets += sign
        elif outcome == TOO_OLD:
            self.too_old += sign
        elif outcome == NOT_INITIALIZED:
            self.not_initialized += sign


@dataclass
class _Book:
    """Filter bookkeeping that is part of the state (restored on replay)."""
    command: MotionInput = NO_INPUT
    consecutive_rejections: dict[str, int] = field(default_factory=lambda: dict.fromkeys(MEASUREMENT_KINDS, 0))
    last_position_fix_s: float | None = None
    last_heading_fix_s: float | None = None

    def copy(self) -> "_Book":
        return replace(self, consecutive_rejections=dict(self.consecutive_rejections))


@dataclass
class _Snapshot:
    time_s: float
    x: np.ndarray
    P: np.ndarray
    book: _Book


@dataclass
class _Event:
    time_s: float
    seq: int
    item: Measurement | MotionInput
    outcome: str | None = None      # for measurements: the last outcome it was counted as
    nis: float | None = None


@dataclass(frozen=True)
class EkfEstimate:
    """The filter's belief at `time_s`. Velocities over ground unless named
    `water_*`; frames as in motion_model.py. `x` and `P` are the full state and
    covariance (copies) in the layout of `layout`."""
    time_s: float
    north_m: float
    east_m: float
    heading_rad: float
    vel_north_mps: float           # over ground, NED
    vel_east_mps: float
    surge_mps: float               # over ground, body frame (as hil_sim's VehicleTruth)
    sway_mps: float
    yaw_rate_radps: float          # bias-free
    water_surge_mps: float | None  # through the water (None if no current state)
    water_sway_mps: float | None
    current_north_mps: float | None
    current_east_mps: float | None
    gyro_bias_radps: float | None
    gps_bias_north_m: float | None
    gps_bias_east_m: float | None
    position_cov_m2: np.ndarray    # 2x2, NED
    velocity_cov_m2ps2: np.ndarray  # 2x2, NED, over ground
    heading_sigma_rad: float
    last_position_fix_s: float | None   # newest accepted GPS/cube position (None: never)
    last_heading_fix_s: float | None    # newest accepted heading (IMU or cube)
    x: np.ndarray
    P: np.ndarray
    layout: StateLayout

    @property
    def position_sigma_m(self) -> float:
        """1-sigma along the position's worst axis."""
        return math.sqrt(max(float(np.max(np.linalg.eigvalsh(self.position_cov_m2))), 0.0))


class OwnStateEKF:
    """Own-state EKF of one boat. Feed it measurements in any order (each with
    its own time stamp); ask `estimate(now_s)` for the state at the control tick."""

    def __init__(self, cfg: EkfConfig | None = None):
        self.cfg = cfg or EkfConfig()
        self.layout = StateLayout.from_config(self.cfg)
        self._ekf = _BoatEKF(self.layout, self.cfg)
        self._scratch = _BoatEKF(self.layout, self.cfg)   # for extrapolating estimates
        self._thresholds: dict[tuple[str, int], float] = {}
        self.stats: dict[str, KindStats] = {k: KindStats() for k in MEASUREMENT_KINDS}
        self.replays = 0              # late events inserted into the history
        self.replayed_events = 0      # events applied again because of them
        self.gap_resets = 0           # restarts after more than cfg.max_gap_s without input
        self._seq = 0
        self._reset_history()

    # ------------------------------------------------------------------ state

    def _reset_history(self) -> None:
        self._initialized = False
        self._time_s: float | None = None
        self._book = _Book()
        self._events: list[_Event] = []
        self._after: list[_Snapshot] = []     # state after each event
        self._base: _Snapshot | None = None   # state before the first kept event
        self._pending_heading: tuple[float, float, float] | None = None   # t, heading, sigma
        self._pending_velocity: tuple[float, float, float] | None = None  # t, vn, ve
        self._pending_command: MotionInput = NO_INPUT

    @property
    def initialized(self) -> bool:
        return self._initialized

    @property
    def time_s(self) -> float | None:
        """Time of the newest event applied (None before initialisation)."""
        return self._time_s

    def reset(self) -> None:
        """Forget the state (e.g. the autopilot rebooted and its clock or origin moved).
        Counters are kept."""
        self._reset_history()

    def initialize(self, time_s: float, north_m: float, east_m: float, heading_rad: float, *,
                   position_sigma_m: float, heading_sigma_rad: float,
                   surge_mps: float = 0.0, sway_mps: float = 0.0, yaw_rate_radps: float = 0.0,
                   velocity_sigma_mps: float | None = None,
                   current_north_mps: float = 0.0, current_east_mps: float = 0.0) -> None:
        """Start from a known pose (e.g. the scenario's start, or a surveyed berth).
        Velocities are body frame; surge/sway through the water if the current is
        estimated, over ground otherwise."""
        values = dict(time_s=time_s, north_m=north_m, east_m=east_m, heading_rad=heading_rad,
                      position_sigma_m=position_sigma_m, heading_sigma_rad=heading_sigma_rad,
                      surge_mps=surge_mps, sway_mps=sway_mps, yaw_rate_radps=yaw_rate_radps,
                      current_north_mps=current_north_mps, current_east_mps=current_east_mps)
        if velocity_sigma_mps is not None:
            values["velocity_sigma_mps"] = velocity_sigma_mps
        for name, value in values.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value)):
                raise ValueError(f"OwnStateEKF.initialize: {name} must be a finite number (got {value!r})")
        for name in ("position_sigma_m", "heading_sigma_rad", "velocity_sigma_mps"):
            if name in values and values[name] <= 0.0:
                raise ValueError(f"OwnStateEKF.initialize: {name} must be > 0 (got {values[name]!r})")
        init = self.cfg.init
        lay = self.layout
        x = np.zeros((lay.dim, 1))
        x[N, 0], x[E, 0] = north_m, east_m
        x[PSI, 0] = wrap_pi(heading_rad)
        x[U, 0], x[V, 0], x[R, 0] = surge_mps, sway_mps, yaw_rate_radps
        var = np.zeros(lay.dim)
        var[N] = var[E] = position_sigma_m ** 2
        var[PSI] = heading_sigma_rad ** 2
        var[U] = var[V] = (velocity_sigma_mps or init.velocity_sigma_mps) ** 2
        var[R] = init.yaw_rate_sigma_radps ** 2
        if lay.bias is not None:
            var[lay.bias] = init.gyro_bias_sigma_radps ** 2
        if lay.current is not None:
            x[lay.current, 0], x[lay.current + 1, 0] = current_north_mps, current_east_mps
            var[lay.current] = var[lay.current + 1] = init.current_sigma_mps ** 2
        if lay.gps_bias is not None:
            var[lay.gps_bias] = var[lay.gps_bias + 1] = self.cfg.gps.bias_sigma_m ** 2
        command = self._pending_command
        self._reset_history()
        self._initialized = True
        self._time_s = float(time_s)
        self._book = _Book(command=command, last_position_fix_s=float(time_s),
                           last_heading_fix_s=float(time_s))
        self._ekf.x = x
        self._ekf.P = np.diag(var)
        self._base = self._snapshot()

    def _snapshot(self) -> _Snapshot:
        return _Snapshot(self._time_s, self._ekf.x.copy(), self._ekf.P.copy(), self._book.copy())

    def _restore(self, snap: _Snapshot) -> None:
        self._time_s = snap.time_s
        self._ekf.x = snap.x.copy()
        self._ekf.P = snap.P.copy()
        self._book = snap.book.copy()

    # ------------------------------------------------------------------ inputs

    def set_command(self, time_s: float, command: MotionInput) -> str:
        """The motion command in force from time_s on (MotionInput(None, None) = none)."""
        if not (isinstance(time_s, (int, float)) and math.isfinite(time_s)):
            raise ValueError(f"OwnStateEKF.set_command: time_s must be a finite number (got {time_s!r})")
        if not isinstance(command, MotionInput):
            raise ValueError(f"OwnStateEKF.set_command: command must be a MotionInput (got {command!r})")
        self._check_gap(float(time_s))
        if not self._initialized:
            self._pending_command = command
            return NOT_INITIALIZED
        return self._insert(float(time_s), command)

    def _check_gap(self, time_s: float) -> None:
        if self._initialized and time_s - self._time_s > self.cfg.max_gap_s:
            self.gap_resets += 1
            self._reset_history()

    def add(self, measurement: Measurement) -> str:
        """Feed one measurement; returns its outcome (ACCEPTED, REJECTED, ...)."""
        kind = getattr(measurement, "kind", None)
        if kind not in MEASUREMENT_KINDS:
            raise ValueError(f"OwnStateEKF.add: not a measurement: {measurement!r}")
        self._check_gap(float(measurement.time_s))
        if not self._initialized:
            outcome = self._try_initialize(measurement)
            self.stats[kind].count(outcome)
            return outcome
        return self._insert(float(measurement.time_s), measurement)

    # Convenience: the values straight from the boat process' conversions.
    def update_heading(self, time_s: float, heading_rad: float, sigma_rad: float | None = None) -> str:
        return self.add(HeadingMeasurement(time_s, heading_rad, sigma_rad))

    def update_yaw_rate(self, time_s: float, yaw_rate_radps: float, sigma_radps: float | None = None) -> str:
        return self.add(YawRateMeasurement(time_s, yaw_rate_radps, sigma_radps))

    def update_gps_position(self, time_s: float, north_m: float, east_m: float,
                            sigma_m: float | None = None) -> str:
        return self.add(GpsPositionMeasurement(time_s, north_m, east_m, sigma_m))

    def update_gps_velocity(self, time_s: float, vel_north_mps: float, vel_east_mps: float,
                            sigma_mps: float | None = None) -> str:
        return self.add(GpsVelocityMeasurement(time_s, vel_north_mps, vel_east_mps, sigma_mps))

    def update_cube_fix(self, time_s: float, north_m: float, east_m: float, range_m: float,
                        heading_rad: float | None = None, position_cov_m2=None,
                        heading_sigma_rad: float | None = None) -> str:
        return self.add(CubeFixMeasurement(time_s, north_m, east_m, range_m, heading_rad,
                                           position_cov_m2, heading_sigma_rad))

    def update_cube_relative(self, time_s: float, fwd_m: float, stbd_m: float,
                             cube_north_m: float, cube_east_m: float, cov_body_m2=None) -> str:
        return self.add(CubeRelativeMeasurement(time_s, fwd_m, stbd_m, cube_north_m, cube_east_m,
                                                cov_body_m2))

    # ------------------------------------------------------------------ initialisation

    def _try_initialize(self, m: Measurement) -> str:
        init = self.cfg.init
        if isinstance(m, HeadingMeasurement):
            self._pending_heading = (m.time_s, m.heading_rad, m.sigma_rad or self.cfg.imu.heading_sigma_rad)
            return NOT_INITIALIZED
        if isinstance(m, GpsVelocityMeasurement):
            self._pending_velocity = (m.time_s, m.vel_north_mps, m.vel_east_mps)
            return NOT_INITIALIZED
        heading = None
        if isinstance(m, CubeFixMeasurement) and m.uses_heading(self.cfg):
            heading = (m.heading_rad, float(np.sqrt(m._R(self.cfg, True)[2, 2])))
        elif (self._pending_heading is not None
              and abs(m.time_s - self._pending_heading[0]) <= init.heading_max_age_s):
            heading = self._pending_heading[1:]
        if heading is None or not isinstance(m, POSITION_TYPES):
            return NOT_INITIALIZED
        psi, sigma_psi = heading
        if isinstance(m, CubeRelativeMeasurement):
            c, s = math.cos(psi), math.sin(psi)
            north = m.cube_north_m - (c * m.fwd_m - s * m.stbd_m)
            east = m.cube_east_m - (s * m.fwd_m + c * m.stbd_m)
            # the heading error swings the position around the cube
            sigma_pos = math.sqrt(float(np.max(np.linalg.eigvalsh(m._R(self.cfg))))) + m.range_m * sigma_psi
        elif isinstance(m, CubeFixMeasurement):
            north, east = m.north_m, m.east_m
            sigma_pos = math.sqrt(float(np.max(np.linalg.eigvalsh(m._R(self.cfg, False)))))
        else:
            north, east = m.north_m, m.east_m
            sigma_pos = math.sqrt(m.white_variance(self.cfg) + self.cfg.gps.bias_sigma_m ** 2
                                  if self.layout.gps_bias is not None else m.white_variance(self.cfg))
        surge = sway = 0.0
        vel_sigma = None
        pv = self._pending_velocity
        if pv is not None and abs(m.time_s - pv[0]) <= init.heading_max_age_s and self.layout.current is None:
            # over-ground velocity into the body frame; with a current state the split
            # between water velocity and current is unknown, so start from rest in the water
            c, s = math.cos(psi), math.sin(psi)
            surge, sway = c * pv[1] + s * pv[2], -s * pv[1] + c * pv[2]
            vel_sigma = max(self.cfg.gps.velocity_sigma_mps, 0.2)
        self.initialize(m.time_s, north, east, psi, position_sigma_m=sigma_pos,
                        heading_sigma_rad=sigma_psi, surge_mps=surge, sway_mps=sway,
                        velocity_sigma_mps=vel_sigma)
        gb = self.layout.gps_bias
        if isinstance(m, GpsPositionMeasurement) and gb is not None:
            # position = fix - bias: the two start anti-correlated
            for k in range(2):
                self._ekf.P[k, gb + k] = self._ekf.P[gb + k, k] = -self.cfg.gps.bias_sigma_m ** 2
            self._base = self._snapshot()
        return INITIALIZED

    # ------------------------------------------------------------------ history and replay

    def _insert(self, time_s: float, item) -> str:
        base_time = self._base.time_s
        kind = getattr(item, "kind", None)
        if time_s < base_time:
            if kind is not None:
                self.stats[kind].count(TOO_OLD)
            return TOO_OLD
        self._seq += 1
        event = _Event(time_s, self._seq, item)
        times = [e.time_s for e in self._events]
        idx = bisect.bisect_right(times, time_s)
        if idx < len(self._events):
            self.replays += 1
            self._restore(self._after[idx - 1] if idx > 0 else self._base)
        self._events.insert(idx, event)
        self._after.insert(idx, None)
        for i in range(idx, len(self._events)):
            if i > idx:
                self.replayed_events += 1
            self._apply(self._events[i])
            self._after[i] = self._snapshot()
        self._trim()
        return event.outcome if kind is not None else ACCEPTED

    def _trim(self) -> None:
        horizon = self._events[-1].time_s - self.cfg.history_s
        drop = 0
        while drop < len(self._events) - 1 and self._events[drop].time_s < horizon:
            drop += 1
        if drop:
            self._base = self._after[drop - 1]
            del self._events[:drop]
            del self._after[:drop]

    def _apply(self, event: _Event) -> None:
        """Predict to the event's time and apply it (state in self._ekf/_book)."""
        self._ekf.predict_over(event.time_s - self._time_s, self._book.command)
        self._time_s = max(self._time_s, event.time_s)
        item = event.item
        if isinstance(item, MotionInput):
            self._book.command = item
            return
        outcome, nis = self._update(item)
        stats = self.stats[item.kind]
        if event.outcome is not None:
            stats.count(event.outcome, -1)     # a replay: un-count the earlier outcome
        stats.count(outcome)
        stats.last_nis = nis
        event.outcome, event.nis = outcome, nis

    def _threshold(self, kind: str, dof: int) -> float:
        key = (kind, dof)
        if key not in self._thresholds:
            self._thresholds[key] = self.cfg.gates.threshold(kind, dof)
        return self._thresholds[key]

    def _update(self, m: Measurement) -> tuple[str, float]:
        ekf, book, lay = self._ekf, self._book, self.layout
        lin = m.linearize(ekf.x, lay, self.cfg)
        y = lin.innovation()
        S = lin.H @ ekf.P @ lin.H.T + lin.R
        nis = (y.T @ np.linalg.solve(S, y)).item()
        kind = m.kind
        if nis <= self._threshold(kind, lin.z.shape[0]):
            ekf.update(lin.z, HJacobian=lambda _x: lin.H, Hx=lambda _x: lin.hx, R=lin.R,
                       residual=lin.residual)
            outcome = ACCEPTED
        else:
            limit = self.cfg.gates.max_consecutive_rejections[kind]
            if m.reseed is not None and limit > 0 and book.consecutive_rejections[kind] >= limit:
                ekf.x, ekf.P = m.reseed(ekf.x, ekf.P, lay, self.cfg)
                outcome = RESET
            else:
                book.consecutive_rejections[kind] += 1
                return REJECTED, nis
        ekf.x[PSI, 0] = wrap_pi(ekf.x[PSI, 0])
        ekf.P = 0.5 * (ekf.P + ekf.P.T)
        book.consecutive_rejections[kind] = 0
        if kind in POSITION_KINDS:
            for k in POSITION_KINDS:
                book.consecutive_rejections[k] = 0
            book.last_position_fix_s = max(book.last_position_fix_s or -math.inf, m.time_s)
        if kind == "heading" or (kind == "cube_pose" and lin.z.shape[0] == 3):
            book.last_heading_fix_s = max(book.last_heading_fix_s or -math.inf, m.time_s)
        return outcome, nis

    # ------------------------------------------------------------------ output

    def estimate(self, now_s: float | None = None) -> EkfEstimate | None:
        """The state at now_s (extrapolated with the motion model from the newest
        event, without changing the filter), or at the newest event if now_s is
        None or earlier. None before initialisation."""
        if not self._initialized:
            return None
        sc = self._scratch
        sc.x, sc.P = self._ekf.x.copy(), self._ekf.P.copy()
        t = self._time_s
        if now_s is not None and now_s > t:
            # A long silence (no IMU for seconds) must not make the query slow:
            # past 100 sub-steps they get longer; the answer is stale anyway.
            sc.predict_over(now_s - t, self._book.command, max_steps=100)
            t = float(now_s)
        return _make_estimate(t, sc.x, sc.P, self.layout, self._book)

    def rejections(self) -> dict[str, int]:
        return {k: s.rejected for k, s in self.stats.items()}


POSITION_TYPES = (GpsPositionMeasurement, CubeFixMeasurement, CubeRelativeMeasurement)


def _make_estimate(t: float, x: np.ndarray, P: np.ndarray, lay: StateLayout, book: _Book) -> EkfEstimate:
    vn, ve = velocity_over_ground(x, lay)
    psi = float(x[PSI, 0])
    c, s = math.cos(psi), math.sin(psi)
    # velocity over ground = R(psi) [u, v] (+ current): its Jacobian gives its covariance
    J = np.zeros((2, lay.dim))
    u, v = float(x[U, 0]), float(x[V, 0])
    J[0, PSI], J[0, U], J[0, V] = -u * s - v * c, c, -s
    J[1, PSI], J[1, U], J[1, V] = u * c - v * s, s, c
    if lay.current is not None:
        J[0, lay.current] = J[1, lay.current + 1] = 1.0
        cn, ce = float(x[lay.current, 0]), float(x[lay.current + 1, 0])
        water = (u, v)
        current = (cn, ce)
    else:
        water = (None, None)
        current = (None, None)
    return EkfEstimate(
        time_s=t, north_m=float(x[N, 0]), east_m=float(x[E, 0]), heading_rad=psi,
        vel_north_mps=vn, vel_east_mps=ve,
        surge_mps=c * vn + s * ve, sway_mps=-s * vn + c * ve,
        yaw_rate_radps=float(x[R, 0]),
        water_surge_mps=water[0], water_sway_mps=water[1],
        current_north_mps=current[0], current_east_mps=current[1],
        gyro_bias_radps=None if lay.bias is None else float(x[lay.bias, 0]),
        gps_bias_north_m=None if lay.gps_bias is None else float(x[lay.gps_bias, 0]),
        gps_bias_east_m=None if lay.gps_bias is None else float(x[lay.gps_bias + 1, 0]),
        position_cov_m2=P[:2, :2].copy(), velocity_cov_m2ps2=J @ P @ J.T,
        heading_sigma_rad=math.sqrt(max(float(P[PSI, PSI]), 0.0)),
        last_position_fix_s=book.last_position_fix_s, last_heading_fix_s=book.last_heading_fix_s,
        x=x.copy(), P=P.copy(), layout=lay)
