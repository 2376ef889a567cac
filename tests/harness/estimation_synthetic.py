"""Synthetic truth and sensors for the estimator tests: a boat turning in a
current near the docking cube, with seeded noise. Independent of the EKF's own
model on purpose (different lag constants, sway from turning, a GPS error that
is time-correlated rather than white), so the tests measure the filter against
a world it does not know exactly.

Frames as the team's: NED world, body x forward / y starboard, heading from
north clockwise in (-pi, pi].
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from onboard.estimation import (CubeFixMeasurement, CubeRelativeMeasurement, EkfConfig,
                                EwmaBaseline, GpsPositionMeasurement, GpsVelocityMeasurement,
                                HeadingMeasurement, MotionInput, OwnStateEKF, YawRateMeasurement)
from onboard.estimation.measurements import cube_position_sigma_m, cube_heading_sigma_rad, \
    cube_relative_covariance_body

TRUTH_DT_S = 0.01
CUBE_NE = (0.0, 0.0)


def wrap(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


# Full loops (start s, end s, yaw rate command rad/s): 0.42 rad/s for 15 s is one
# turn, with the cube out of view for most of it.
DEFAULT_LOOPS = ((28.0, 43.0, 0.42), (62.0, 77.0, -0.42))


@dataclass
class Truth:
    t: np.ndarray
    north: np.ndarray
    east: np.ndarray
    heading: np.ndarray
    surge_g: np.ndarray      # over ground, body
    sway_g: np.ndarray
    yaw_rate: np.ndarray
    vel_n: np.ndarray
    vel_e: np.ndarray
    surge_cmd: np.ndarray    # through the water (what MotionInput would carry)
    yaw_rate_cmd: np.ndarray

    def index(self, t_s: float) -> int:
        return int(round(t_s / TRUTH_DT_S))


def make_truth(duration_s: float = 90.0, start_ne=(-28.0, -6.0), start_heading_rad=math.radians(-10),
               current_ne=(0.12, -0.15), loops=DEFAULT_LOOPS, standoff_m=10.0,
               weave_amplitude_rad=math.radians(50), weave_period_s=14.0,
               surge_tau_s=2.5, yaw_tau_s=0.7, drift_k_s=0.3, steer_gain=1.2) -> Truth:
    """Integrate a kinematic boat (through-water surge with first-order lag to its
    command, yaw rate likewise, sway from turning v = -k u r) in a constant
    current. It heads for the cube weaving +-weave_amplitude around the bearing
    (the cube leaves the 35 deg half field of view at the peaks), slows down
    towards `standoff_m`, and flies full loops in the `loops` windows. Its
    commands are recorded (the MotionInput a boat process would know)."""
    n_steps = int(round(duration_s / TRUTH_DT_S)) + 1
    t = np.arange(n_steps) * TRUTH_DT_S
    out = {k: np.zeros(n_steps) for k in ("north", "east", "heading", "surge_g", "sway_g",
                                           "yaw_rate", "vel_n", "vel_e", "surge_cmd", "yaw_rate_cmd")}
    n, e = start_ne
    psi = start_heading_rad
    u, r = 1.0, 0.0
    cn, ce = current_ne
    for i, ti in enumerate(t):
        rng = math.hypot(n - CUBE_NE[0], e - CUBE_NE[1])
        u_cmd = min(1.2, max(0.5, 0.5 + 0.1 * (rng - standoff_m)))
        loop = [lp for lp in loops if lp[0] <= ti < lp[1]]
        if loop:
            r_cmd = loop[0][2]
        else:
            aim = (math.atan2(CUBE_NE[1] - e, CUBE_NE[0] - n)
                   + weave_amplitude_rad * math.sin(2 * math.pi * ti / weave_period_s))
            r_cmd = max(-0.4, min(0.4, steer_gain * math.remainder(aim - psi, 2 * math.pi)))
        v = -drift_k_s * u * r
        c, s = math.cos(psi), math.sin(psi)
        vn, ve = u * c - v * s + cn, u * s + v * c + ce
        out["north"][i], out["east"][i], out["heading"][i] = n, e, wrap(psi)
        out["vel_n"][i], out["vel_e"][i] = vn, ve
        out["surge_g"][i], out["sway_g"][i] = c * vn + s * ve, -s * vn + c * ve
        out["yaw_rate"][i] = r
        out["surge_cmd"][i], out["yaw_rate_cmd"][i] = u_cmd, r_cmd
        n += vn * TRUTH_DT_S
        e += ve * TRUTH_DT_S
        psi += r * TRUTH_DT_S
        u += (u_cmd - u) * (1 - math.exp(-TRUTH_DT_S / surge_tau_s))
        r += (r_cmd - r) * (1 - math.exp(-TRUTH_DT_S / yaw_tau_s))
    return Truth(t=t, **out)


@dataclass
class SensorSpec:
    imu_rate_hz: float = 20.0
    heading_sigma_rad: float = math.radians(2.0)
    gyro_sigma_radps: float = math.radians(0.5)
    gyro_bias_radps: float = math.radians(0.3)
    gps: bool = True
    gps_rate_hz: float = 5.0
    gps_drift_sigma_m: float = 0.8        # Gauss-Markov (slow) part, per axis
    gps_drift_tau_s: float = 60.0
    gps_white_sigma_m: float = 0.5
    gps_vel_sigma_mps: float = 0.08
    gps_latency_s: float = 0.0
    cube: bool = True
    cube_mode: str = "pose"                # pose | relative
    cube_rate_hz: float = 10.0
    cube_latency_s: float = 0.15           # delivered this long after capture
    cube_half_fov_rad: float = math.radians(35.0)
    cube_max_range_m: float = 35.0
    cube_with_heading: bool = True
    commands: bool = False                 # feed MotionInput from the truth's commands
    gps_outliers: dict = field(default_factory=dict)   # sample time index -> (dn, de)
    cube_outliers: dict = field(default_factory=dict)
    # the filter's configuration gives the cube noise model the sensor draws from
    cfg: EkfConfig = field(default_factory=EkfConfig)


@dataclass(order=True)
class Delivery:
    delivery_s: float
    seq: int
    item: object = field(compare=False)


def cube_visible(truth: Truth, i: int, spec: SensorSpec) -> tuple[bool, float, float, float]:
    """(visible, range, fwd, stbd) of the cube centre seen from the body origin."""
    dn, de = CUBE_NE[0] - truth.north[i], CUBE_NE[1] - truth.east[i]
    psi = truth.heading[i]
    fwd = math.cos(psi) * dn + math.sin(psi) * de
    stbd = -math.sin(psi) * dn + math.cos(psi) * de
    rng = math.hypot(fwd, stbd)
    ok = fwd > 0 and abs(math.atan2(stbd, fwd)) <= spec.cube_half_fov_rad and rng <= spec.cube_max_range_m
    return ok, rng, fwd, stbd


def make_deliveries(truth: Truth, spec: SensorSpec, seed: int) -> list[Delivery]:
    rng = np.random.default_rng(seed)
    out: list[Delivery] = []
    seq = 0

    def put(delivery_s, item):
        nonlocal seq
        seq += 1
        out.append(Delivery(round(delivery_s, 9), seq, item))

    duration = truth.t[-1]
    imu_step = int(round(1.0 / spec.imu_rate_hz / TRUTH_DT_S))
    for i in range(0, len(truth.t), imu_step):
        ti = round(truth.t[i], 9)
        put(ti, HeadingMeasurement(ti, float(wrap(truth.heading[i] + spec.heading_sigma_rad * rng.standard_normal()))))
        put(ti, YawRateMeasurement(ti, float(truth.yaw_rate[i] + spec.gyro_bias_radps
                                             + spec.gyro_sigma_radps * rng.standard_normal())))
        if spec.commands and i % (imu_step * 2) == 0:
            put(ti, MotionInput(float(truth.surge_cmd[i]), float(truth.yaw_rate_cmd[i])))
    if spec.gps:
        gps_step = int(round(1.0 / spec.gps_rate_hz / TRUTH_DT_S))
        a = math.exp(-1.0 / spec.gps_rate_hz / spec.gps_drift_tau_s)
        q = spec.gps_drift_sigma_m * math.sqrt(1 - a * a)
        drift = rng.standard_normal(2) * spec.gps_drift_sigma_m
        for k, i in enumerate(range(0, len(truth.t), gps_step)):
            ti = round(truth.t[i], 9)
            drift = a * drift + q * rng.standard_normal(2)
            w = rng.standard_normal(4)
            dn, de = spec.gps_outliers.get(k, (0.0, 0.0))
            put(ti + spec.gps_latency_s, GpsPositionMeasurement(
                ti, float(truth.north[i] + drift[0] + spec.gps_white_sigma_m * w[0] + dn),
                float(truth.east[i] + drift[1] + spec.gps_white_sigma_m * w[1] + de)))
            put(ti + spec.gps_latency_s, GpsVelocityMeasurement(
                ti, float(truth.vel_n[i] + spec.gps_vel_sigma_mps * w[2]),
                float(truth.vel_e[i] + spec.gps_vel_sigma_mps * w[3])))
    if spec.cube:
        cube_step = int(round(1.0 / spec.cube_rate_hz / TRUTH_DT_S))
        cc = spec.cfg.cube
        for k, i in enumerate(range(0, len(truth.t), cube_step)):
            ok, d, fwd, stbd = cube_visible(truth, i, spec)
            if not ok:
                continue
            ti = round(truth.t[i], 9)
            if spec.cube_latency_s and ti + spec.cube_latency_s > duration:
                continue
            dn, de = spec.cube_outliers.get(k, (0.0, 0.0))
            if spec.cube_mode == "pose":
                sp = cube_position_sigma_m(d, cc)
                sh = cube_heading_sigma_rad(d, cc)
                w = rng.standard_normal(3)
                heading = float(wrap(truth.heading[i] + sh * w[2])) if spec.cube_with_heading else None
                put(ti + spec.cube_latency_s, CubeFixMeasurement(
                    ti, float(truth.north[i] + sp * w[0] + dn), float(truth.east[i] + sp * w[1] + de),
                    d, heading))
            else:
                cov = cube_relative_covariance_body(fwd, stbd, cc)
                z = rng.multivariate_normal([fwd, stbd], cov)
                put(ti + spec.cube_latency_s, CubeRelativeMeasurement(
                    ti, float(z[0] + dn), float(z[1] + de), CUBE_NE[0], CUBE_NE[1]))
    out.sort()
    return out


@dataclass
class RunResult:
    t: np.ndarray
    pos_err: np.ndarray       # m, at each control tick
    heading_err: np.ndarray   # rad
    vel_err: np.ndarray       # m/s, over ground
    yaw_rate_err: np.ndarray
    ewma_pos_err: np.ndarray  # NaN where the baseline had nothing
    filt: OwnStateEKF
    estimates: list

    def rmse(self, what="pos_err", after_s=5.0) -> float:
        v = getattr(self, what)[self.t >= after_s]
        v = v[np.isfinite(v)]
        return float(np.sqrt(np.mean(v ** 2)))

    def max_abs(self, what="pos_err", after_s=5.0) -> float:
        v = getattr(self, what)[self.t >= after_s]
        return float(np.nanmax(np.abs(v)))


def run(truth: Truth, deliveries: list[Delivery], cfg: EkfConfig | None = None,
        init_from_truth: bool = False, tick_s: float = 0.1) -> RunResult:
    """Feed the deliveries in delivery order; at each control tick compare the
    estimate at the tick time with the truth. The EWMA baseline gets the same
    GPS and cube positions."""
    filt = OwnStateEKF(cfg or EkfConfig())
    ewma = EwmaBaseline()
    if init_from_truth:
        filt.initialize(0.0, truth.north[0], truth.east[0], truth.heading[0],
                        position_sigma_m=0.5, heading_sigma_rad=math.radians(3), surge_mps=1.0)
    ticks = np.arange(tick_s, truth.t[-1] + 1e-9, tick_s)
    errs = {k: np.full(len(ticks), np.nan) for k in ("pos", "hdg", "vel", "rate", "ewma")}
    estimates = []
    j = 0
    for k, tick in enumerate(ticks):
        while j < len(deliveries) and deliveries[j].delivery_s <= tick + 1e-9:
            item = deliveries[j].item
            if isinstance(item, MotionInput):
                filt.set_command(deliveries[j].delivery_s, item)
            else:
                filt.add(item)
                if isinstance(item, GpsPositionMeasurement):
                    ewma.add_gps(item.time_s, item.north_m, item.east_m)
                elif isinstance(item, CubeFixMeasurement):
                    ewma.add_cube(item.time_s, item.north_m, item.east_m)
            j += 1
        i = truth.index(tick)
        est = filt.estimate(float(tick))
        estimates.append(est)
        if est is not None:
            errs["pos"][k] = math.hypot(est.north_m - truth.north[i], est.east_m - truth.east[i])
            errs["hdg"][k] = float(wrap(est.heading_rad - truth.heading[i]))
            errs["vel"][k] = math.hypot(est.vel_north_mps - truth.vel_n[i], est.vel_east_mps - truth.vel_e[i])
            errs["rate"][k] = est.yaw_rate_radps - truth.yaw_rate[i]
        ew = ewma.estimate(float(tick))
        if ew is not None:
            errs["ewma"][k] = math.hypot(ew.north_m - truth.north[i], ew.east_m - truth.east[i])
    return RunResult(ticks, errs["pos"], errs["hdg"], errs["vel"], errs["rate"], errs["ewma"],
                     filt, estimates)
