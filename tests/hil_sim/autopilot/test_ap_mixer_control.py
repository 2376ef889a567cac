"""Skid-steer mixer, servo PWM and the GUIDED loops closed over the real bay physics."""
import math

import pytest

from ap_helpers import DT, Runner, make_core, spt_velocity
from hil_sim.autopilot.mixer import pwm_from_angle, scaled_throttle, skid_steer_mix


@pytest.mark.parametrize("steer,thr,mix,expected", [
    (0, 50, 0.5, (0.5, 0.5)),
    (2250, 50, 0.5, (1.0, 0.0)),              # |s|+|t| = 1: no scaling
    (4500, 100, 0.5, (1.0, 0.0)),             # fair: both halved -> (0.5 + 0.5, 0.5 - 0.5)
    (4500, 100, 1.0, (1.0, -1.0)),            # steering priority: throttle squeezed to 0
    (4500, 100, 0.0, (1.0, 1.0)),             # throttle priority: steering squeezed to 0
    (-4500, -100, 0.5, (-1.0, 0.0)),
    (9000, 0, 0.5, (1.0, -1.0)),              # steering clipped to +-1
])
def test_skid_steer_mix(steer, thr, mix, expected):
    assert skid_steer_mix(steer, thr, mix) == pytest.approx(expected)


def test_pwm_from_angle_and_reverse():
    assert pwm_from_angle(1000, 1000, 1100, 1500, 1900, False) == 1900
    assert pwm_from_angle(-1000, 1000, 1100, 1500, 1900, False) == 1100
    assert pwm_from_angle(500, 1000, 1000, 1500, 2000, False) == 1750
    assert pwm_from_angle(500, 1000, 1100, 1500, 1900, True) == 1300
    assert pwm_from_angle(3000, 1000, 1100, 1500, 1900, False) == 1900   # saturates
    # asymmetric trim: each side scales to its own end point
    assert pwm_from_angle(-500, 1000, 1000, 1400, 1900, False) == 1200


def test_throttle_min_and_expo():
    assert scaled_throttle(0.0, 10, 0.0) == 0.0
    assert scaled_throttle(50.0, 10, 0.0) == pytest.approx(55.0)
    assert scaled_throttle(-50.0, 10, 0.0) == pytest.approx(-55.0)
    assert scaled_throttle(100.0, 0, 0.5) == pytest.approx(100.0)
    assert 25.0 < scaled_throttle(25.0, 0, 0.5) < 50.0


def test_disarmed_output_trim_or_zero():
    r = Runner(make_core(SERVO1_TRIM=1520))
    pwm = r.run(0.1)
    assert pwm[0] == 1520 and pwm[2] == 1500 and pwm[1] == 0
    r2 = Runner(make_core(MOT_SAFE_DISARM=1))
    pwm = r2.run(0.1)
    assert pwm[0] == 0 and pwm[2] == 0


def test_servo_reversed_and_thr_max_in_manual():
    from ap_helpers import rc_override
    r = Runner(make_core(SERVO3_REVERSED=1, MOT_THR_MAX=50))
    r.run(0.1)
    r.arm()
    r.send(rc_override(ch1=1500, ch3=1900))
    pwm = r.run(0.1)
    assert pwm[0] == 1700            # 100 % stick limited to MOT_THR_MAX 50 %
    assert pwm[2] == 1300            # reversed output


def test_mot_slewrate_limits_throttle():
    from ap_helpers import rc_override
    r = Runner(make_core(MOT_SLEWRATE=100))      # 100 %/s
    r.run(0.1)
    r.arm()
    r.send(rc_override(ch1=1500, ch3=1900))
    r.run(0.5)
    assert r.core.vehicle.motors.throttle == pytest.approx(50.0, abs=2.5)


def test_guided_tracks_heading_and_speed_on_bay_physics():
    """Rover's own loops (ATC_STR_*, ATC_SPEED_*, CRUISE_*) in sitl-bay.parm drive the
    bay model to a commanded course and speed."""
    from hil_sim.physics.hull import load_boat_model
    from hil_sim.physics.thrusters import pwm_to_command
    from hil_sim.physics.vessel import Vessel

    model = load_boat_model("bay")
    vessel = Vessel(model)
    core = make_core()
    r = Runner(core, truth=lambda t: vessel.truth(t))
    r.run(0.1)
    r.set_mode(15)
    r.arm()
    course = math.radians(60.0)
    t = 0.0
    headings, speeds = [], []
    while t < 15.0:
        if abs(t * 10 - round(t * 10)) < 1e-6:
            r.send(spt_velocity(1.5 * math.cos(course), 1.5 * math.sin(course)))
        truth = vessel.truth(r.t)
        pwm = core.update(r.t, DT, truth)
        cmds = [pwm_to_command(pwm[s.servo_channel - 1], 1100, 1500, 1900) for s in model.thrusters]
        vessel.step(DT, cmds, None, r.t)
        r.t = round(r.t + DT, 9)
        t = r.t
        if t > 10.0:
            headings.append(truth.heading_rad)
            speeds.append(truth.surge_mps)
    err = max(abs(math.degrees(math.remainder(h - course, 2 * math.pi))) for h in headings)
    assert err < 2.0
    assert sum(speeds) / len(speeds) == pytest.approx(1.5, abs=0.1)
