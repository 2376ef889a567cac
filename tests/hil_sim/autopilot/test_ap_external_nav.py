"""ExternalNav in the emulator's core: what Rover's EKF3 does with VISION_POSITION_ESTIMATE
when EK3_SRC1_POSXY is 6 (hil_sim/autopilot/external_nav.py), with the field file
firmware_params/bay-field.extnav.parm loaded as a crew would load it, and no GPS."""
from __future__ import annotations

import math
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

from ap_helpers import HOME, Runner, still_truth
from hil_sim.autopilot.external_nav import JitterCorrection, position_error_m
from hil_sim.autopilot.params import ParamTable, default_params_path
from hil_sim.autopilot.protocol import AutopilotCore
from onboard.link.external_nav import pose_covariance

ACCEPTED, FAILED = mav.MAV_RESULT_ACCEPTED, mav.MAV_RESULT_FAILED
GUIDED, LOITER, MANUAL = 15, 5, 0
EXTNAV_FILE = Path(__file__).resolve().parents[3] / "firmware_params" / "bay-field.extnav.parm"


def extnav_core(**overrides) -> AutopilotCore:
    p = ParamTable()
    p.load_file(default_params_path())
    p.load_file(EXTNAV_FILE)
    p.set("SIM_GPS_DISABLE", 1)
    for name, value in overrides.items():
        p.set(name, value)
    return AutopilotCore(p, *HOME, seed=0)


def pose(t_s: float, north: float, east: float, sigma_m: float = 0.05, reset: int = 0):
    return mav.MAVLink_vision_position_estimate_message(
        int(round(t_s * 1e6)), north, east, 0.0, math.nan, math.nan, math.nan,
        pose_covariance((sigma_m ** 2, 0.0, sigma_m ** 2)), reset)


def moving(speed_mps: float = 1.0):
    """A boat heading north at speed_mps from (-15, 6)."""
    return lambda t: still_truth(t, north=-15.0 + speed_mps * t, east=6.0, speed=speed_mps)


def feed(r: Runner, seconds: float, period_s: float = 0.1) -> None:
    """The boat's pose (its truth) every period_s, stamped on the autopilot clock."""
    end = r.t + seconds
    while r.t < end - 1e-9:
        tr = r.truth(r.t)
        r.send(pose(r.t, tr.north_m, tr.east_m))
        r.run(period_s)


def last_local_position(r: Runner):
    return r.of_type("LOCAL_POSITION_NED")[-1] if r.of_type("LOCAL_POSITION_NED") else None


def test_no_position_until_the_first_pose_then_it_follows_the_boat():
    r = Runner(extnav_core(), truth=moving())
    r.run(1.0)
    assert r.arm() == ACCEPTED                       # MANUAL needs no position (VisOdom check off)
    assert r.set_mode(GUIDED) == FAILED and "Flight mode change failed" in r.texts()
    r.core.streams.set_interval(32, 0.1, r.t)        # LOCAL_POSITION_NED at 10 Hz
    r.run(0.5)
    assert last_local_position(r) is None            # not sent without a position estimate
    feed(r, 3.0)
    assert "EKF3 IMU0 is using external nav data" in r.texts()
    assert any(t.startswith("EKF3 IMU0 initial pos NED = -13.") for t in r.texts())
    lp = last_local_position(r)
    truth = r.truth(lp.time_boot_ms / 1000.0)
    assert math.hypot(lp.x - truth.north_m, lp.y - truth.east_m) < 0.05
    assert r.set_mode(GUIDED) == ACCEPTED


def test_the_position_times_out_after_7_s_and_aiding_stops_after_15_s():
    r = Runner(extnav_core(), truth=moving(0.0))
    r.run(0.5)
    feed(r, 1.0)
    assert r.arm() == ACCEPTED
    r.run(6.5)
    assert r.set_mode(GUIDED) == ACCEPTED            # 6.6 s since the last pose: still a position
    assert r.set_mode(MANUAL) == ACCEPTED
    r.run(1.0)
    assert r.set_mode(GUIDED) == FAILED              # more than 7 s: EKF3 posTimeout
    assert "EKF3 IMU0 stopped aiding" not in r.texts()
    r.run(8.0)
    assert "EKF3 IMU0 stopped aiding" in r.texts()
    feed(r, 0.3)
    assert r.texts().count("EKF3 IMU0 is using external nav data") == 2
    assert r.set_mode(GUIDED) == ACCEPTED


def test_poses_are_ignored_without_a_viso_driver_or_with_another_position_source():
    for overrides in ({"VISO_TYPE": 0}, {"EK3_SRC1_POSXY": 3}):
        r = Runner(extnav_core(**overrides))
        r.run(0.2)
        feed(r, 1.0)
        assert r.arm() == ACCEPTED
        assert r.set_mode(GUIDED) == FAILED, overrides
        assert "EKF3 IMU0 is using external nav data" not in r.texts()


def test_visodom_prearm_check_when_vision_is_checked():
    r = Runner(extnav_core(ARMING_CHECK=1))          # all checks, VisualOdometry included
    r.run(0.5)
    assert r.arm() == FAILED and "PreArm: VisOdom: not healthy" in r.texts()
    r.send(pose(r.t, 0.0, 0.0))
    r.run(0.1)
    assert r.arm() == ACCEPTED                       # a pose within the last 300 ms


def test_viso_delay_rate_limit_and_quality():
    r = Runner(extnav_core(VISO_DELAY_MS=50), truth=moving(0.0))
    r.run(1.0)
    r.send(pose(1.0, 2.0, 3.0))
    ext = r.core.vehicle.external_nav
    assert abs(ext.fix.time_s - 0.95) < 1e-9 and (ext.fix.north_m, ext.fix.east_m) == (2.0, 3.0)
    r.send(pose(1.01, 9.0, 9.0))                     # 10 ms later: over the 50 Hz limit, dropped
    assert ext.fix.north_m == 2.0 and ext.used == 1
    r2 = Runner(extnav_core(VISO_QUAL_MIN=1))        # VISION_POSITION_ESTIMATE has quality 0
    r2.run(0.2)
    r2.send(pose(0.2, 1.0, 1.0))
    assert r2.core.vehicle.external_nav.fix is None and r2.core.vehicle.external_nav.healthy(0.2)


def test_the_position_error_arduPilot_derives_and_its_floor():
    cov = pose_covariance((0.25, 0.0, 0.25))         # 0.5 m 1-sigma each way
    assert abs(position_error_m(cov) - (2 * 0.25 ** 2 + 0.01 ** 2) ** (1 / 3)) < 1e-12
    assert position_error_m([math.nan] * 21) == 0.0
    r = Runner(extnav_core())
    r.run(0.2)
    r.send(pose(0.2, 0.0, 0.0, sigma_m=0.01))
    assert r.core.vehicle.external_nav.fix.pos_err_m == r.core.params.get("VISO_POS_M_NSE")


def test_jitter_correction_learns_the_link_lag():
    j = JitterCorrection()
    assert j.correct(1_000_000, 1_020_000) == 1_020_000        # first: lag taken as 20 ms
    assert j.correct(1_100_000, 1_105_000) == 1_105_000        # a faster one lowers it to 5 ms
    assert j.correct(1_200_000, 1_230_000) == 1_205_000        # a slow one is 5 ms late, not 30
    assert j.correct(1_300_000, 2_000_000) == 1_500_000        # never older than 500 ms


def test_an_ekf_origin_makes_the_position_a_location():
    r = Runner(extnav_core(), truth=moving(0.0))
    r.run(0.5)
    feed(r, 1.0)
    assert r.arm() == ACCEPTED
    assert r.set_mode(LOITER) == FAILED                        # a loiter point needs a location
    r.send(mav.MAVLink_set_gps_global_origin_message(1, int(HOME[0] * 1e7), int(HOME[1] * 1e7),
                                                     int(HOME[2] * 1000), 0))
    assert r.of_type("GPS_GLOBAL_ORIGIN")
    feed(r, 0.5)
    assert r.set_mode(LOITER) == ACCEPTED
    assert r.set_mode(GUIDED) == ACCEPTED and r.core.vehicle.guided.sub.name == "LOITER"
