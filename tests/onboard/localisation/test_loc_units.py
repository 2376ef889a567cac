"""The pure pieces of onboard/localisation.py: the routing of cube fixes into the
EKF, the GNSS reader, and the GPS-only baseline."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hil_sim.autopilot.geo import ned_to_latlon
from onboard.estimation import EkfConfig
from onboard.localisation import GpsFixReader, Localiser, VisionFrontEnd
from onboard.perception.cube import CubeFix, LevelBodyVector
from onboard.perception.vision import vision_config_from_dict

HOME = (32.7060, -97.1895)


def _bearing_fix(north, east, heading, target=(0.0, 0.0), sd_along=0.05, sd_across=0.02, compass_sd=0.0):
    """A bearing fix of a boat at (north, east) whose heading is `heading`: the level
    body vector to `target` with sd_along along the line of sight and sd_across
    across it, and the world fix with the compass part (range x compass sd across)."""
    d = np.array([target[0] - north, target[1] - east])
    rng = float(np.linalg.norm(d))
    u = d / rng
    perp = np.array([-u[1], u[0]])
    cov_ne = (sd_along ** 2 * np.outer(u, u) + (sd_across ** 2 + (rng * compass_sd) ** 2) * np.outer(perp, perp))
    c, s = math.cos(heading), math.sin(heading)
    R_ne_level = np.array([[c, -s], [s, c]])
    v = R_ne_level.T @ d
    cov_level = R_ne_level.T @ (sd_along ** 2 * np.outer(u, u) + sd_across ** 2 * np.outer(perp, perp)) @ R_ne_level
    body = LevelBodyVector(float(v[0]), float(v[1]), cov_level, target[0], target[1])
    return CubeFix(1000, "front", "bearing", north, east, None, cov_ne, None, rng, math.atan2(d[1], d[0]),
                   (0,), 0.0, 0.0, None, body)


def _localiser(**vision):
    cfg = vision_config_from_dict({"cube": {"north_m": 0.0, "east_m": 0.0, "yaw_rad": math.pi}, **vision})
    return Localiser(VisionFrontEnd(cfg, 1), EkfConfig())


def test_bearing_fixes_go_in_as_cube_relative_and_pose_fixes_as_cube_pose():
    loc = _localiser()
    heading = math.radians(-20.0)
    for k in range(21):
        loc.add_attitude(k * 50, 0.0, 0.0, heading, 0.0)
    fix = _bearing_fix(-8.0, 3.0, heading, target=(0.3, 0.1))
    assert loc.add_cube_fix(fix, 0.5) == "initialized"
    pose = CubeFix(600, "front", "pose", -8.01, 3.0, heading, np.eye(2) * 0.03 ** 2, 0.01, 8.5, 0.0,
                   (0, 3), 0.0, 0.0, 0.0)
    assert loc.add_cube_fix(pose, 0.6) == "accepted"
    stats = loc.ekf.stats
    assert stats["cube_relative"].accepted == 1 and stats["cube_pose"].accepted == 1
    assert loc.counters.bearing_fixes == 1 and loc.counters.pose_fixes == 1
    est = loc.estimate(1.0)
    assert est.ekf.north_m == pytest.approx(-8.0, abs=0.05) and est.ekf.east_m == pytest.approx(3.0, abs=0.05)
    assert est.own_state is not None and est.gps_only is None
    assert est.ewma is not None and est.ewma.samples == 2


def test_gps_reader_recovers_the_origin_and_takes_each_fix_once():
    reader = GpsFixReader()
    # the autopilot's estimate at one instant, in both frames
    north, east = 12.0, -7.5
    lat, lon = ned_to_latlon(*HOME, north, east)
    reader.local_position(5000, north, east)
    assert reader.origin_e7 is None
    reader.global_position(5000, round(lat * 1e7), round(lon * 1e7))
    assert reader.origin_e7 is not None
    # a fix elsewhere, converted by hil_sim's own (independent) flat-earth code
    lat2, lon2 = ned_to_latlon(*HOME, -30.0, 41.0)
    fix = reader.raw_fix(3, round(lat2 * 1e7), round(lon2 * 1e7), 5_100_000, 150, 9000, 5200, 0)
    assert fix.north_m == pytest.approx(-30.0, abs=0.02) and fix.east_m == pytest.approx(41.0, abs=0.02)
    assert fix.time_s == pytest.approx(5.1)                       # boot-time stamp kept
    assert fix.vel_north_mps == pytest.approx(0.0, abs=1e-9) and fix.vel_east_mps == pytest.approx(1.5)
    assert reader.raw_fix(3, round(lat2 * 1e7), round(lon2 * 1e7), 5_100_000, 150, 9000, 5300, 0) is None
    # ArduPilot sends UNIX time in time_usec: the arrival time on the autopilot clock is used
    epoch = reader.raw_fix(3, round(lat2 * 1e7) + 10, round(lon2 * 1e7), 1_700_000_000_000_000, 0, 0, 5400, 250)
    assert epoch.time_s == pytest.approx(5.65)
    assert reader.raw_fix(1, 1, 1, 5_500_000, 0, 0, 5500, 0) is None            # no 3-D fix


def test_without_cube_fixes_the_fused_filter_is_the_gps_only_one():
    loc = _localiser()
    rng = np.random.default_rng(3)
    for k in range(200):
        t_ms = k * 50
        loc.add_attitude(t_ms, 0.0, 0.0, 0.3, 0.0)
        if k % 4 == 0:
            loc.add_gps(t_ms / 1000.0, 5.0 + rng.normal(0, 0.5), -3.0 + rng.normal(0, 0.5))
    est = loc.estimate(10.0)
    assert est.gps_only is not None
    assert est.ekf.north_m == est.gps_only.north_m and est.ekf.east_m == est.gps_only.east_m
    assert est.ekf.north_m == pytest.approx(5.0, abs=0.5)


def _drive_then_lose_gps(command_when_lost):
    """A boat heading north at 1 m/s on 5 Hz GPS for 20 s; the fixes stop and it is
    told to stop (a bay's ~3 s surge lag carries it ~3 m on). The estimate 15 s later."""
    loc = _localiser()
    for k in range(700):
        t_ms = k * 50
        t_s = t_ms / 1000.0
        loc.add_attitude(t_ms, 0.0, 0.0, 0.0, 0.0)
        if t_s < 20.0 and k % 4 == 0:
            loc.add_gps(t_s, t_s * 1.0, 0.0, vel_north_mps=1.0, vel_east_mps=0.0)
        if t_s >= 20.0 and k % 2 == 0 and command_when_lost:
            loc.set_surge_command(t_s, 0.0)
    return loc.estimate(35.0).ekf


def test_told_it_stopped_the_coasting_estimate_stops_too_and_its_covariance_still_grows():
    blind = _drive_then_lose_gps(command_when_lost=False)
    told = _drive_then_lose_gps(command_when_lost=True)
    assert blind.north_m > 30.0                    # carried on at the last velocity, 10+ m out
    assert told.north_m == pytest.approx(23.0, abs=1.0)   # the model's 3 s surge lag
    assert abs(told.vel_north_mps) < 0.1
    assert told.position_sigma_m > 1.0             # 15 s without a fix: no longer localised


def test_no_command_is_the_constant_velocity_model():
    loc = _localiser()
    loc.add_attitude(0, 0.0, 0.0, 0.0, 0.0)
    loc.add_gps(0.0, 0.0, 0.0)
    loc.set_surge_command(0.5, None)
    loc.add_attitude(1000, 0.0, 0.0, 0.0, 0.0)
    ref = _localiser()
    ref.add_attitude(0, 0.0, 0.0, 0.0, 0.0)
    ref.add_gps(0.0, 0.0, 0.0)
    ref.add_attitude(1000, 0.0, 0.0, 0.0, 0.0)
    assert loc.estimate(2.0).ekf.position_sigma_m == ref.estimate(2.0).ekf.position_sigma_m
