"""The EKF against synthetic truth: a boat weaving towards the docking cube and
flying full loops in a 0.19 m/s current, with seeded sensor noise
(estimation_synthetic.py). Figures are printed (pytest -s) and quoted in
docs/estimation.md."""
from __future__ import annotations

import math

import numpy as np
import pytest

from estimation_synthetic import (GpsPositionMeasurement, SensorSpec, make_deliveries,
                                  make_truth, run)
from onboard.estimation import EkfConfig


@pytest.fixture(scope="module")
def truth():
    return make_truth()


_RUNS: dict = {}


def cached(truth, name: str, spec: SensorSpec, seed: int, cfg: EkfConfig | None = None,
           init_from_truth: bool = False):
    """Runs shared between tests (each takes ~0.4 s): (deliveries, result)."""
    if name not in _RUNS:
        deliveries = make_deliveries(truth, spec, seed)
        _RUNS[name] = deliveries, run(truth, deliveries, cfg, init_from_truth=init_from_truth)
    return _RUNS[name]


def rmse_within(truth, result, max_range_m=15.0, after_s=10.0) -> float:
    """Position RMSE on the ticks where the boat is within max_range_m of the cube."""
    idx = np.array([truth.index(t) for t in result.t])
    near = (np.hypot(truth.north[idx], truth.east[idx]) < max_range_m) & (result.t >= after_s)
    return float(np.sqrt(np.mean(result.pos_err[near] ** 2)))


def nees_mean(truth, result, after_s=10.0) -> float:
    values = []
    for est, t in zip(result.estimates, result.t):
        if est is None or t < after_s:
            continue
        i = truth.index(t)
        err = np.array([est.north_m - truth.north[i], est.east_m - truth.east[i]])
        values.append(err @ np.linalg.solve(est.position_cov_m2, err))
    return float(np.mean(values))


def raw_gps_rmse(truth, deliveries, after_s=5.0) -> float:
    errs = [math.hypot(d.item.north_m - truth.north[truth.index(d.item.time_s)],
                       d.item.east_m - truth.east[truth.index(d.item.time_s)])
            for d in deliveries if isinstance(d.item, GpsPositionMeasurement) and d.item.time_s >= after_s]
    return float(np.sqrt(np.mean(np.square(errs))))


def test_gps_imu_tracks_truth(truth):
    """GPS (5 Hz, 0.8 m slow Gauss-Markov + 0.5 m white per axis) + compass + gyro
    with a 0.3 deg/s bias: the filter removes the white part and the bias; what
    is left is the GPS's own slow error, which nothing on board can see."""
    deliveries, result = cached(truth, "gps", SensorSpec(cube=False), 1)
    gps = raw_gps_rmse(truth, deliveries)
    pos = result.rmse()
    hdg = math.degrees(result.rmse("heading_err"))
    vel = result.rmse("vel_err")
    est = result.estimates[-1]
    print(f"\nGPS+IMU: position RMSE {pos:.3f} m (raw GPS {gps:.3f} m), heading {hdg:.2f} deg, "
          f"velocity {vel:.3f} m/s, yaw rate {result.rmse('yaw_rate_err'):.4f} rad/s, "
          f"gyro bias {est.gyro_bias_radps:.5f} (truth {math.radians(0.3):.5f}) rad/s, "
          f"current ({est.current_north_mps:.3f}, {est.current_east_mps:.3f}) (truth 0.12, -0.15) m/s")
    assert pos < gps
    assert pos < 1.6
    assert hdg < 1.0
    assert vel < 0.12
    assert abs(est.gyro_bias_radps - math.radians(0.3)) < math.radians(0.05)
    assert abs(est.current_north_mps - 0.12) < 0.05 and abs(est.current_east_mps + 0.15) < 0.05


def test_white_gps_is_smoothed(truth):
    """With white GPS noise only (1.5 m per axis) the filter beats the raw fixes by far."""
    spec = SensorSpec(cube=False, gps_drift_sigma_m=1e-6, gps_white_sigma_m=1.5)
    deliveries = make_deliveries(truth, spec, seed=2)
    result = run(truth, deliveries)
    gps = raw_gps_rmse(truth, deliveries)
    print(f"\nwhite GPS: position RMSE {result.rmse():.3f} m, raw GPS {gps:.3f} m")
    assert result.rmse() < 0.4 * gps


def test_gps_off_cube_fixes_bound_the_error(truth):
    """GPS off: the filter starts at the first cube fix (28 m out) and dead-reckons
    through the gaps (3-4 s while weaving, 11-13 s in the loops). Without fixes the
    same dead reckoning drifts away."""
    _, with_cube = cached(truth, "cube", SensorSpec(gps=False), 3)
    _, no_cube = cached(truth, "imu", SensorSpec(gps=False, cube=False), 3, init_from_truth=True)
    rmse, worst = with_cube.rmse(after_s=10.0), with_cube.max_abs(after_s=10.0)
    drift_end = float(no_cube.pos_err[-1])
    on_fix = np.isfinite(with_cube.ewma_pos_err) & (with_cube.t >= 10.0)
    ekf_on_fix = float(np.sqrt(np.mean(with_cube.pos_err[on_fix] ** 2)))
    ewma_on_fix = float(np.sqrt(np.mean(with_cube.ewma_pos_err[on_fix] ** 2)))
    print(f"\nGPS off, cube fixes: position RMSE {rmse:.3f} m, worst {worst:.2f} m, "
          f"within 15 m of the cube {rmse_within(truth, with_cube):.3f} m "
          f"(ticks with a fix in the last 1 s: EKF {ekf_on_fix:.3f} m, EWMA baseline "
          f"{ewma_on_fix:.3f} m, baseline available {on_fix.mean():.0%} of ticks); "
          f"without cube fixes: {drift_end:.1f} m after 90 s")
    assert with_cube.filt.stats["cube_pose"].accepted > 200
    assert rmse < 0.4
    assert worst < 1.2
    assert drift_end > 10 * rmse
    assert ekf_on_fix < ewma_on_fix


def test_current_state_earns_its_place(truth):
    """In the loops, a boat's water velocity turns with it while the current does
    not: modelling the current keeps dead reckoning through a 12 s loop honest."""
    _, with_current = cached(truth, "cube", SensorSpec(gps=False), 3)
    _, without = cached(truth, "cube-no-current", SensorSpec(gps=False), 3,
                        EkfConfig(estimate_current=False))
    print(f"\nGPS off, cube fixes: RMSE with current state {with_current.rmse(after_s=10):.3f} m "
          f"(worst {with_current.max_abs(after_s=10):.2f}), without "
          f"{without.rmse(after_s=10):.3f} m (worst {without.max_abs(after_s=10):.2f})")
    assert with_current.rmse(after_s=10) < 0.6 * without.rmse(after_s=10)


def test_commands_help_dead_reckoning(truth):
    """The optional command input (speed through the water, yaw rate) predicts the
    speed changes the constant-velocity model has to learn from fixes."""
    _, plain = cached(truth, "cube", SensorSpec(gps=False), 3)
    _, commanded = cached(truth, "cube-commands", SensorSpec(gps=False, commands=True), 3)
    print(f"\nGPS off, cube fixes: RMSE without commands {plain.rmse(after_s=10):.3f} m, "
          f"with commands {commanded.rmse(after_s=10):.3f} m")
    assert commanded.rmse(after_s=10) < plain.rmse(after_s=10)


def test_cube_relative_fixes(truth):
    """Body-frame vector to the cube (range + bearing against the filter's heading)."""
    _, result = cached(truth, "cube-relative", SensorSpec(gps=False, cube_mode="relative"), 3)
    print(f"\nGPS off, cube relative fixes: position RMSE {result.rmse(after_s=10):.3f} m, "
          f"worst {result.max_abs(after_s=10):.2f} m, within 15 m {rmse_within(truth, result):.3f} m, heading {math.degrees(result.rmse('heading_err')):.2f} deg")
    assert result.filt.stats["cube_relative"].accepted > 200
    assert result.rmse(after_s=10) < 0.4


def test_fusion_beats_gps_alone(truth):
    """GPS + cube fixes (more accurate within ~25 m) beat GPS alone, and beat the
    paper's EWMA of the same GPS and cube positions."""
    _, gps_only = cached(truth, "gps", SensorSpec(cube=False), 1)
    _, fused = cached(truth, "gps+cube", SensorSpec(), 1)
    print(f"\nGPS alone {gps_only.rmse():.3f} m; GPS+cube EKF {fused.rmse():.3f} m; "
          f"GPS+cube EWMA baseline {fused.rmse('ewma_pos_err'):.3f} m")
    assert fused.rmse() < 0.3 * gps_only.rmse()
    assert fused.rmse() < fused.rmse("ewma_pos_err")


def test_estimates_are_consistent(truth):
    """The filter's own covariance covers its error: the 2-D position NEES stays
    under the 95% chi-square bound (5.99) on at least ~90% of the ticks (GPS off,
    where the model's white-noise assumptions hold best)."""
    _, result = cached(truth, "cube", SensorSpec(gps=False), 3)
    inside = []
    for est, t in zip(result.estimates, result.t):
        if est is None or t < 10.0:
            continue
        i = truth.index(t)
        err = np.array([est.north_m - truth.north[i], est.east_m - truth.east[i]])
        inside.append(err @ np.linalg.solve(est.position_cov_m2, err) < 5.99)
    coverage = float(np.mean(inside))
    print(f"\nGPS off: position NEES < 5.99 on {coverage:.1%} of ticks, mean NEES "
          f"{nees_mean(truth, result):.2f} (2 = consistent; lower = conservative)")
    assert coverage > 0.9


def test_gps_bias_state_earns_its_place(truth):
    """GNSS error is slow. Treated as white, 5 fixes a second average down to a
    covariance far below the real error (mean NEES >> 2), and then cube fixes
    that disagree with the GPS by its drift get gated out. As a state, the bias
    keeps the covariance honest and the cube calibrates the GPS."""
    near = SensorSpec(cube_max_range_m=12.0)          # the cube seen only close in
    _, gps_bias = cached(truth, "gps", SensorSpec(cube=False), 1)
    _, gps_white = cached(truth, "gps-white", SensorSpec(cube=False), 1, EkfConfig(estimate_gps_bias=False))
    _, near_bias = cached(truth, "gps+near-cube", near, 1)
    _, near_white = cached(truth, "gps+near-cube-white", near, 1, EkfConfig(estimate_gps_bias=False))
    nb, nw = nees_mean(truth, gps_bias), nees_mean(truth, gps_white)
    rb, rw = near_bias.filt.stats["cube_pose"], near_white.filt.stats["cube_pose"]
    print(f"\nGPS alone: mean NEES {nb:.2f} with the GPS bias state, {nw:.1f} without. "
          f"GPS + cube within 12 m: RMSE {near_bias.rmse():.3f} m with, {near_white.rmse():.3f} m "
          f"without; cube fixes rejected {rb.rejected}/{rb.accepted + rb.rejected} with, "
          f"{rw.rejected}/{rw.accepted + rw.rejected} without")
    assert nb < 3.0 < 10.0 < nw
    assert near_bias.rmse() < 0.6 * near_white.rmse()
    assert rb.rejected <= 0.02 * (rb.accepted + rb.rejected)


def test_deterministic(truth):
    """Time only from the caller: the same inputs give the same numbers, bit for bit."""
    deliveries, first = cached(truth, "gps+cube", SensorSpec(), 1)
    again = run(truth, deliveries)
    a, b = first.estimates[-1], again.estimates[-1]
    assert np.array_equal(a.x, b.x) and np.array_equal(a.P, b.P)
