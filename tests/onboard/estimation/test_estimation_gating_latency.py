"""Chi-square gating, late-measurement replay and angle wrapping of the EKF."""
from __future__ import annotations

import math

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter
from scipy.stats import chi2

from estimation_synthetic import (CubeFixMeasurement, Delivery, GpsPositionMeasurement,
                                  SensorSpec, make_deliveries, make_truth, run)
from onboard.estimation import (ACCEPTED, REJECTED, RESET, TOO_OLD, EkfConfig, GateConfig,
                                OwnStateEKF)
from onboard.estimation.measurements import cube_position_sigma_m


@pytest.fixture(scope="module")
def truth():
    return make_truth(duration_s=40.0)


def steady_filter(heading_rad=0.0, cfg=None, t_end=5.0, north=0.0, east=0.0):
    """A filter that has settled on a boat at rest: heading/rate at 20 Hz, GPS at 5 Hz."""
    f = OwnStateEKF(cfg)
    f.initialize(0.0, north, east, heading_rad, position_sigma_m=1.0, heading_sigma_rad=0.05)
    for k in range(1, int(round(t_end * 20)) + 1):
        t = k * 0.05
        f.update_heading(t, heading_rad)
        f.update_yaw_rate(t, 0.0)
        if k % 4 == 0:
            f.update_gps_position(t, north, east)
            f.update_gps_velocity(t, 0.0, 0.0)
    return f


def test_uses_filterpy_ekf():
    assert isinstance(OwnStateEKF()._ekf, ExtendedKalmanFilter)


def test_thresholds_are_dof_correct():
    gates = GateConfig()
    assert gates.threshold("heading", 1) == pytest.approx(10.828, abs=1e-3)
    assert gates.threshold("gps_position", 2) == pytest.approx(13.816, abs=1e-3)
    assert gates.threshold("cube_pose", 3) == pytest.approx(16.266, abs=1e-3)
    assert gates.threshold("yaw_rate", 1) == pytest.approx(chi2.ppf(0.9999, 1))
    assert GateConfig(probability={"cube_pose": 1.0}).threshold("cube_pose", 3) == math.inf


def test_gps_jump_of_20_m_is_gated_and_counted(truth):
    """One 20 m GPS fix in a GPS-only run: rejected and counted, and the run is
    exactly the run without that fix."""
    spec = SensorSpec(cube=False, gps_outliers={100: (20.0, 0.0)})   # fix 100 = t 20 s
    jumped_deliveries = make_deliveries(truth, spec, seed=11)
    clean_deliveries = make_deliveries(truth, SensorSpec(cube=False), seed=11)
    without_fix = [d for d in clean_deliveries
                   if not (isinstance(d.item, GpsPositionMeasurement) and d.item.time_s == 20.0)]
    assert len(without_fix) == len(clean_deliveries) - 1
    jumped = run(truth, jumped_deliveries)
    reference = run(truth, without_fix)
    stats = jumped.filt.stats["gps_position"]
    diff = float(np.nanmax(np.abs(jumped.pos_err - reference.pos_err)))
    print(f"\n20 m GPS jump: rejected {stats.rejected} of {stats.accepted + stats.rejected} fixes "
          f"(run without it: {reference.filt.stats['gps_position'].rejected}); "
          f"difference to the run without that fix {diff:.1e} m")
    assert stats.rejected == reference.filt.stats["gps_position"].rejected + 1
    assert diff < 1e-9


def test_cube_outlier_is_gated_and_counted(truth):
    """A 20 m cube fix among good ones (GPS off): rejected, counted, no effect."""
    bad = SensorSpec(gps=False, cube_outliers={140: (0.0, -20.0)})   # capture t = 14 s (in view)
    deliveries = make_deliveries(truth, bad, seed=12)
    clean = make_deliveries(truth, SensorSpec(gps=False), seed=12)
    without_fix = [d for d in clean if not (isinstance(d.item, CubeFixMeasurement)
                                            and abs(d.item.time_s - 14.0) < 1e-9)]
    assert len(without_fix) == len(clean) - 1
    result, reference = run(truth, deliveries), run(truth, without_fix)
    extra = result.filt.stats["cube_pose"].rejected - reference.filt.stats["cube_pose"].rejected
    diff = float(np.nanmax(np.abs(result.pos_err - reference.pos_err)))
    print(f"\n20 m cube outlier: extra rejections {extra}, difference to the run without it {diff:.1e} m")
    assert extra == 1
    assert diff < 1e-9


def test_nis_of_the_outlier():
    f = steady_filter()
    assert f.update_gps_position(5.2, 20.0, 0.0) == REJECTED
    nis = f.stats["gps_position"].last_nis
    assert nis > chi2.ppf(0.999, 2)
    est = f.estimate()
    assert math.hypot(est.north_m, est.east_m) < 0.05


def test_persistent_jump_reseeds_after_the_limit():
    """A GPS that jumps 20 m for good (and nothing else fixes the position): after
    max_consecutive_rejections the filter believes it rather than itself."""
    f = steady_filter()
    limit = f.cfg.gates.max_consecutive_rejections["gps_position"]
    outcomes = [f.update_gps_position(5.0 + 0.2 * (k + 1), 20.0, 0.0) for k in range(limit + 1)]
    assert outcomes[:limit] == [REJECTED] * limit and outcomes[limit] == RESET
    assert f.stats["gps_position"].resets == 1
    assert f.estimate().north_m == pytest.approx(20.0, abs=0.01)
    assert f.update_gps_position(5.0 + 0.2 * (limit + 2), 20.0, 0.0) == ACCEPTED


def test_persistent_gps_jump_stays_out_while_the_cube_agrees():
    f = steady_filter()
    for k in range(30):
        t = 5.0 + 0.2 * (k + 1)
        f.update_heading(t, 0.0)
        assert f.update_cube_fix(t - 0.1, 0.0, 0.0, range_m=8.0) == ACCEPTED
        assert f.update_gps_position(t, 20.0, 0.0) == REJECTED
    assert f.stats["gps_position"].resets == 0
    assert abs(f.estimate().north_m) < 0.1


def test_late_measurement_replayed_equals_on_time(truth):
    """The same events, once with every cube fix on time and once with each
    delivered 0.3 s late (after 0.3 s of IMU and GPS): replay gives the same
    state and covariance to round-off; applying the late fixes as if they were
    fresh does not."""
    on_time = make_deliveries(truth, SensorSpec(cube_latency_s=0.0), seed=13)
    cube_items = [d for d in on_time if isinstance(d.item, CubeFixMeasurement)]
    assert len(cube_items) > 50
    late = sorted(Delivery(d.delivery_s + 0.3, d.seq, d.item) if isinstance(d.item, CubeFixMeasurement)
                  else d for d in on_time)
    end = truth.t[-1] + 1.0

    def feed(deliveries, restamp=False):
        f = OwnStateEKF()
        for d in deliveries:
            item = d.item
            if restamp and isinstance(item, CubeFixMeasurement):
                item = CubeFixMeasurement(d.delivery_s, item.north_m, item.east_m, item.range_m,
                                          item.heading_rad)
            f.add(item)
        return f

    a, b, naive = feed(on_time), feed(late), feed(late, restamp=True)
    ea, eb, en = a.estimate(end), b.estimate(end), naive.estimate(end)
    dx, dp = float(np.max(np.abs(ea.x - eb.x))), float(np.max(np.abs(ea.P - eb.P)))
    d_naive = math.hypot(ea.north_m - en.north_m, ea.east_m - en.east_m)
    print(f"\nlate (0.3 s) vs on time: max |dx| {dx:.2e}, max |dP| {dp:.2e}, replays {b.replays} "
          f"({b.replayed_events} events re-applied); late fixes used as fresh: {d_naive:.3f} m off")
    assert b.replays >= len(cube_items) - 5
    assert dx < 1e-9 and dp < 1e-9
    assert {k: (s.accepted, s.rejected) for k, s in a.stats.items()} == \
        {k: (s.accepted, s.rejected) for k, s in b.stats.items()}
    assert d_naive > 1e-3


def test_too_old_is_dropped_and_counted():
    f = steady_filter(t_end=5.0)
    before = f.estimate()
    assert f.update_cube_fix(5.0 - f.cfg.history_s - 0.5, 3.0, 3.0, range_m=5.0) == TOO_OLD
    assert f.stats["cube_pose"].too_old == 1
    assert np.array_equal(f.estimate().x, before.x)


def test_heading_innovation_wraps_across_pi():
    """State at +179 deg, measurement at -179 deg: a 2 deg innovation, not -358."""
    f = steady_filter(heading_rad=math.radians(179.0))
    assert f.update_heading(5.01, math.radians(-179.0)) == ACCEPTED
    nis = f.stats["heading"].last_nis
    sigma = math.sqrt(f.estimate().heading_sigma_rad ** 2 + f.cfg.imu.heading_sigma_rad ** 2)
    assert nis == pytest.approx((math.radians(2.0) / sigma) ** 2, rel=0.05)
    psi = f.estimate().heading_rad
    assert -math.pi < psi <= math.pi
    assert abs(math.remainder(psi - math.radians(179.0), 2 * math.pi)) < math.radians(2.0)
    assert abs(math.remainder(psi - math.radians(179.0), 2 * math.pi)) > 0.0
    # and keeps being right as it is told south-west-ish for a while
    for k in range(40):
        f.update_heading(5.05 + 0.05 * k, math.radians(-179.0))
    assert f.stats["heading"].rejected == 0
    assert f.estimate().heading_rad == pytest.approx(math.radians(-179.0), abs=math.radians(0.5))


def test_cube_heading_wraps_across_pi():
    f = steady_filter(heading_rad=math.radians(-179.5))
    assert f.update_cube_fix(5.0, 0.0, 0.0, range_m=5.0, heading_rad=math.radians(179.5)) == ACCEPTED
    assert f.stats["cube_pose"].last_nis < 1.0


def test_prediction_crosses_pi_cleanly():
    f = OwnStateEKF()
    f.initialize(0.0, 0.0, 0.0, math.radians(170.0), position_sigma_m=0.5, heading_sigma_rad=0.01,
                 yaw_rate_radps=0.2)
    est = f.estimate(1.0)
    expected = math.remainder(math.radians(170.0) + 0.2, 2 * math.pi)
    assert est.heading_rad == pytest.approx(expected, abs=1e-9)
    assert est.heading_rad < 0.0


def test_range_dependent_cube_noise():
    """sigma = base + linear*d + quadratic*d^2: a far fix moves the estimate less."""
    cube = EkfConfig().cube
    assert cube_position_sigma_m(0.0, cube) == pytest.approx(cube.pose_position_sigma_base_m)
    assert cube_position_sigma_m(30.0, cube) == pytest.approx(
        cube.pose_position_sigma_base_m + cube.pose_position_sigma_quadratic_per_m * 900)
    moves = {}
    for d in (5.0, 30.0):
        f = steady_filter()
        prior = f.estimate()
        f.update_cube_fix(5.0, prior.north_m + 1.0, prior.east_m, range_m=d)
        sigma = cube_position_sigma_m(d, cube)
        H = np.zeros((2, prior.x.shape[0]))
        H[0, 0] = H[1, 1] = 1.0
        K = prior.P @ H.T @ np.linalg.inv(H @ prior.P @ H.T + np.eye(2) * sigma ** 2)
        moves[d] = f.estimate().north_m - prior.north_m
        assert moves[d] == pytest.approx(K[0, 0], rel=1e-6)
    assert moves[30.0] < moves[5.0] - 0.2


def test_auto_initialisation_waits_for_a_heading():
    f = OwnStateEKF()
    assert f.update_gps_position(0.0, 5.0, 6.0) == "not_initialized"
    assert f.estimate() is None
    assert f.update_heading(0.1, 1.0) == "not_initialized"
    assert f.update_gps_position(0.2, 5.0, 6.0) == "initialized"
    est = f.estimate()
    assert (est.north_m, est.east_m, est.heading_rad) == (5.0, 6.0, 1.0)
    # and from a cube fix that carries its own heading
    g = OwnStateEKF()
    assert g.update_cube_fix(3.0, 1.0, 2.0, range_m=6.0, heading_rad=-2.0) == "initialized"
    assert g.estimate().heading_rad == -2.0


def test_bad_input_names_the_problem():
    f = OwnStateEKF()
    with pytest.raises(ValueError, match="GpsPositionMeasurement.north_m"):
        f.update_gps_position(0.0, float("nan"), 0.0)
    with pytest.raises(ValueError, match="HeadingMeasurement.sigma_rad"):
        f.update_heading(0.0, 0.0, sigma_rad=-1.0)
    with pytest.raises(ValueError, match="position_cov_m2 is not positive definite"):
        f.update_cube_fix(0.0, 0.0, 0.0, range_m=3.0, position_cov_m2=[[1.0, 0.0], [0.0, -1.0]])
    with pytest.raises(ValueError, match="not a measurement"):
        f.add("GPS 1 2")


def test_a_long_silence_restarts_the_filter():
    f = steady_filter(t_end=5.0)
    assert f.update_heading(5.0 + f.cfg.max_gap_s + 1.0, 0.0) == "not_initialized"
    assert f.gap_resets == 1 and not f.initialized
    assert f.update_gps_position(5.0 + f.cfg.max_gap_s + 1.1, 1.0, 1.0) == "initialized"
