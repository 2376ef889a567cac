"""The planar ambiguity: IPPE gives two poses for a square; far away both fit
the corners within the noise. Gravity (tag upright, camera tilt known) must pick
the right one when they differ in tilt, the compass-predicted rotation when they
differ in yaw, and clear pixel evidence must never be overruled."""
from __future__ import annotations

import math

import numpy as np

from onboard.perception.camera_model import default_camera
from onboard.perception.geometry import R_FWD_CV, Pose, euler_zyx, rotation_distance_rad
from onboard.perception.pose import choose_tag_pose, solve_tag_pose_candidates, up_in_camera
from onboard.perception.tag_layout import tag_corners_in_tag

K = default_camera().intrinsics
# tag frame (x right, y up, z out) of an upright tag facing south, towards the camera south of it
R_WORLD_TAG_FACING_SOUTH = np.column_stack([[0.0, 1.0, 0.0], [0.0, 0.0, -1.0], [-1.0, 0.0, 0.0]])


def _scene(camera_pitch_deg: float, tag_yaw_deg: float, range_m: float):
    """Camera at the origin looking north, pitched; tag range_m north of it at the
    height the pitch aims at, upright, turned tag_yaw_deg about the vertical.
    Returns (R_world_cam, true T_cam_tag)."""
    R_world_cam = euler_zyx(0.0, math.radians(camera_pitch_deg), 0.0) @ R_FWD_CV
    R_world_tag = euler_zyx(math.radians(tag_yaw_deg)) @ R_WORLD_TAG_FACING_SOUTH
    p_tag = np.array([range_m, 0.0, -range_m * math.tan(math.radians(camera_pitch_deg))])
    return R_world_cam, Pose(R_world_cam.T @ R_world_tag, R_world_cam.T @ p_tag)


def _corners(T_cam_tag: Pose, noise_px: float, seed: int) -> np.ndarray:
    px = K.project(T_cam_tag.apply(tag_corners_in_tag(0.6)))
    return px + np.random.default_rng(seed).normal(0.0, noise_px, px.shape)


def _err_deg(tag_pose, truth: Pose) -> float:
    return math.degrees(rotation_distance_rad(tag_pose.T_cam_tag.R, truth.R))


def test_two_solutions_exist_and_gravity_picks_the_true_one_without_noise():
    # the camera looks up 6 deg at a tag 15 m away: the mirror solution is
    # tilted, not upright
    R_world_cam, truth = _scene(camera_pitch_deg=6.0, tag_yaw_deg=0.0, range_m=15.0)
    cands = solve_tag_pose_candidates(_corners(truth, 0.0, 0), 0.6, K)
    assert len(cands) == 2
    errors = sorted(math.degrees(rotation_distance_rad(c.T_cam_tag.R, truth.R)) for c in cands)
    assert errors[0] < 0.01 and errors[1] > 5.0
    chosen = choose_tag_pose(0, cands, up_cam=up_in_camera(R_world_cam))
    assert _err_deg(chosen, truth) < 0.01


def test_gravity_beats_reprojection_far_away():
    wrong_by_reprojection = 0
    wrong_by_gravity = 0
    cases = 0
    for seed in range(30):
        R_world_cam, truth = _scene(camera_pitch_deg=6.0, tag_yaw_deg=0.0, range_m=30.0)
        cands = solve_tag_pose_candidates(_corners(truth, 0.1, seed), 0.6, K)
        errors = [math.degrees(rotation_distance_rad(c.T_cam_tag.R, truth.R)) for c in cands]
        if len(cands) < 2 or abs(errors[0] - errors[1]) < 4.0:
            continue                                  # both about as good: nothing to choose
        cases += 1
        right = int(np.argmin(errors))
        wrong_by_reprojection += right != 0           # candidates are sorted by reprojection
        chosen = choose_tag_pose(0, cands, up_cam=up_in_camera(R_world_cam))
        wrong_by_gravity += abs(_err_deg(chosen, truth) - min(errors)) > 1e-9
    assert cases >= 15
    assert wrong_by_reprojection >= 0.2 * cases      # the case is genuinely ambiguous
    assert wrong_by_gravity <= 0.1 * cases, (wrong_by_gravity, cases)


def test_heading_prediction_resolves_the_yaw_flip():
    # camera level with the tag, tag turned 30 deg: the two solutions are both
    # upright (gravity cannot tell) and mirror each other in yaw
    wrong = 0
    for seed in range(20):
        R_world_cam, truth = _scene(camera_pitch_deg=0.0, tag_yaw_deg=30.0, range_m=35.0)
        cands = solve_tag_pose_candidates(_corners(truth, 0.15, seed), 0.6, K)
        if len(cands) < 2:
            continue
        # the compass is off by 2 deg: predicted R_cam_tag from a slightly wrong heading
        R_world_cam_compass = euler_zyx(math.radians(2.0)) @ R_world_cam
        predicted = R_world_cam_compass.T @ (euler_zyx(math.radians(30.0)) @ R_WORLD_TAG_FACING_SOUTH)
        chosen = choose_tag_pose(0, cands, up_cam=up_in_camera(R_world_cam), predicted_R_cam_tag=predicted)
        wrong += _err_deg(chosen, truth) > 15.0
    assert wrong == 0


def test_gravity_alone_does_not_guess_a_yaw_flip():
    R_world_cam, truth = _scene(camera_pitch_deg=0.0, tag_yaw_deg=30.0, range_m=15.0)
    cands = solve_tag_pose_candidates(_corners(truth, 0.05, 3), 0.6, K)
    chosen = choose_tag_pose(0, cands, up_cam=up_in_camera(R_world_cam))
    assert chosen.chosen_by == "reprojection"
    assert _err_deg(chosen, truth) < 3.0


def test_clear_pixel_evidence_is_not_overruled_by_a_wrong_prior():
    R_world_cam, truth = _scene(camera_pitch_deg=0.0, tag_yaw_deg=40.0, range_m=3.0)
    cands = solve_tag_pose_candidates(_corners(truth, 0.05, 1), 0.6, K)
    assert cands[1].reprojection_px > 3 * cands[0].reprojection_px
    mirrored = cands[1].T_cam_tag.R                  # a prior pointing at the wrong solution
    chosen = choose_tag_pose(0, cands, predicted_R_cam_tag=mirrored)
    assert chosen.chosen_by == "reprojection"
    assert _err_deg(chosen, truth) < 1.0
