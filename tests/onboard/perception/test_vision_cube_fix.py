"""The boat's pose from the cube, on rendered frames with known truth."""
from __future__ import annotations

import math

import numpy as np
import pytest

from hil_sim.camera.renderer import CameraEffects
from onboard.perception.cube import CubeLocaliser
from onboard.perception.detector import AprilTag3Detector
from onboard.angles import wrap_pi
from onboard.perception.pose import Attitude
from onboard.perception.tag_layout import CubePlacement
from hil_sim.camera.scene import cube_object
from vision_helpers import CAMERA, cube_scene, heading_of, pose_looking_at_tag0, renderer

DETECTOR = AprilTag3Detector()


def _fix(T, placement=None, heading_offset=0.0, effects=None, method="auto"):
    placement = placement or CubePlacement()
    image = renderer(effects).render(T, [cube_object(placement)])
    localiser = CubeLocaliser(placement, method=method)
    fix = localiser.locate(DETECTOR.detect(image), CAMERA, Attitude(0.0, 0.0, heading_of(T) + heading_offset), 500)
    return fix, localiser


def test_two_faces_at_45_deg_give_centimetres_and_heading():
    T = pose_looking_at_tag0(8.0, 45.0)
    fix, loc = _fix(T)
    assert fix.method == "pose" and len(fix.tag_ids) == 2 and loc.last_observation.joint_refined
    assert math.hypot(fix.north_m - T.t[0], fix.east_m - T.t[1]) < 0.05
    assert abs(wrap_pi(fix.heading_rad - heading_of(T))) < math.radians(0.5)
    assert fix.heading_sd_rad is not None and fix.position_sd_m < 0.2


def test_cube_anywhere_in_the_world():
    placement = CubePlacement(north_m=120.0, east_m=-45.0, yaw_rad=2.2)
    T = pose_looking_at_tag0(6.0, -30.0, placement=placement)
    fix, _ = _fix(T, placement)
    assert math.hypot(fix.north_m - T.t[0], fix.east_m - T.t[1]) < 0.05
    # the same position in the cube's own frame
    p_cube = placement.T_world_cube.inverse().apply(T.t)
    assert math.hypot(fix.cube_x_m - p_cube[0], fix.cube_y_m - p_cube[1]) < 0.05


def test_far_face_on_tag_uses_range_and_bearing():
    T = pose_looking_at_tag0(30.0, 0.0, aim_offset_deg=4.0)
    fix, loc = _fix(T, effects=CameraEffects(), heading_offset=math.radians(0.5))
    assert fix.method == "bearing" and fix.heading_rad is None
    # a compass 0.5 deg off at 30 m: about 0.26 m across the line of sight
    err = math.hypot(fix.north_m - T.t[0], fix.east_m - T.t[1])
    assert err < 0.6
    pose = loc.last_candidates["pose"]
    assert math.hypot(pose.north_m - T.t[0], pose.east_m - T.t[1]) > err   # what it avoided
    # the predicted covariance is of the right size
    assert 0.1 < fix.position_sd_m < 1.5
    # what the camera measured, in the level body frame: the vector to the seen
    # tags' centre, without the compass's error; the world position is that vector
    # turned with the compass, 0.5 deg off
    b = fix.body_vector
    heading = heading_of(T)
    c, s = math.cos(heading), math.sin(heading)
    d_north, d_east = b.target_north_m - T.t[0], b.target_east_m - T.t[1]
    true_fwd, true_stbd = c * d_north + s * d_east, -s * d_north + c * d_east
    across_body = np.array([-true_stbd, true_fwd]) / math.hypot(true_fwd, true_stbd)
    across_world = np.array([c * across_body[0] - s * across_body[1], s * across_body[0] + c * across_body[1]])
    assert abs(across_body @ [b.fwd_m - true_fwd, b.stbd_m - true_stbd]) < 0.05
    assert abs(across_world @ [fix.north_m - T.t[0], fix.east_m - T.t[1]]) > 0.2
    compass = heading + math.radians(0.5)
    c, s = math.cos(compass), math.sin(compass)
    assert fix.north_m == pytest.approx(b.target_north_m - (c * b.fwd_m - s * b.stbd_m), abs=1e-9)
    assert fix.east_m == pytest.approx(b.target_east_m - (s * b.fwd_m + c * b.stbd_m), abs=1e-9)
    # its covariance has no compass part (range x 1 deg across), the world one has
    compass_var = (30.0 * math.radians(1.0)) ** 2
    assert across_body @ b.cov_m2 @ across_body < 0.1 * compass_var
    assert across_world @ fix.cov_ne_m2 @ across_world > 0.9 * compass_var
    assert pose.body_vector is None


def test_without_a_compass_the_pose_method_is_used():
    T = pose_looking_at_tag0(6.0, 20.0)
    image = renderer().render(T, cube_scene())
    fix = CubeLocaliser(CubePlacement()).locate(DETECTOR.detect(image), CAMERA, Attitude(), 0)
    assert fix.method == "pose" and math.hypot(fix.north_m - T.t[0], fix.east_m - T.t[1]) < 0.1


def test_no_cube_tags_no_fix():
    assert CubeLocaliser(CubePlacement()).locate([], CAMERA, Attitude(0, 0, 0), 0) is None


def test_systematic_error_grows_with_range_and_is_inflated():
    """The part of a fix's error that consecutive fixes share: the range reading
    short (corner bias over the tag's side in pixels) along the line of sight, the
    tags' heading bias across it for pose fixes only; inflated so the filter does
    not average it away."""
    from onboard.perception.cube import FixNoiseModel
    loc = CubeLocaliser(CubePlacement())
    noise = loc.noise
    north = loc.systematic_cov_m2("bearing", 40.0, 10.0, 0.0)      # cube due north of the boat
    along = 40.0 * 2 * noise.corner_bias_px / 10.0
    assert north[0, 0] == pytest.approx(noise.systematic_inflation * along ** 2)
    assert north[1, 1] == pytest.approx(0.0, abs=1e-12) and north[0, 1] == pytest.approx(0.0, abs=1e-12)
    pose = loc.systematic_cov_m2("pose", 20.0, 20.0, math.pi / 2)   # cube due east: across is north
    across = 20.0 * math.tan(noise.pose_heading_bias_per_m_rad * 20.0)
    assert pose[0, 0] == pytest.approx(noise.systematic_inflation * across ** 2)
    near = loc.systematic_cov_m2("pose", 3.0, 120.0, 0.0)
    assert np.trace(near) < 1e-3 < np.trace(pose) < np.trace(north)
    off = CubeLocaliser(CubePlacement(), noise=FixNoiseModel(systematic_inflation=0.0))
    assert not off.systematic_cov_m2("bearing", 40.0, 10.0, 0.0).any()
