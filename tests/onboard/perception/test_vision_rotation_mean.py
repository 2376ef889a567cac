"""The chordal L2 rotation mean (geometry.rotation_mean) and pose fusion."""
from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from onboard.perception.body_pose import fuse_poses
from onboard.perception.geometry import (Pose, euler_zyx, matrix_to_quaternion, quaternion_to_matrix, rot_x,
                                         rot_y, rot_z, rotation_distance_rad, rotation_mean)


def _axis_angle(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    Kx = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * Kx + (1 - math.cos(angle)) * Kx @ Kx


def test_symmetric_spread_averages_to_the_centre():
    centre = euler_zyx(1.2, -0.3, 0.4)
    spread = [centre @ _axis_angle(ax, s * 0.3) for ax in ([1, 0, 0], [0, 1, 0], [0, 0, 1]) for s in (1, -1)]
    assert rotation_distance_rad(rotation_mean(spread), centre) < 1e-9


def test_two_rotations_about_one_axis_average_to_the_half_angle():
    # the chordal mean of Rz(a) and Rz(b) is Rz((a+b)/2) when |a-b| < pi
    m = rotation_mean([rot_z(0.2), rot_z(1.4)])
    assert rotation_distance_rad(m, rot_z(0.8)) < 1e-9
    # across the +-pi seam, where averaging angles would give 0
    m = rotation_mean([rot_z(math.pi - 0.1), rot_z(-math.pi + 0.1)])
    assert rotation_distance_rad(m, rot_z(math.pi)) < 1e-9


def test_weighted_mean_known_answer():
    # weights 3:1 on Rz(0), Rz(t): the R minimising 3||R - I||^2 + ||R - Rz(t)||^2 is
    # Rz(phi) with phi maximising 3 cos(phi) + cos(phi - t): tan(phi) = sin t / (3 + cos t)
    t = 1.0
    m = rotation_mean([rot_z(0.0), rot_z(t)], [3.0, 1.0])
    got = math.atan2(m[1, 0], m[0, 0])
    assert abs(got - math.atan2(math.sin(t), 3.0 + math.cos(t))) < 1e-9
    assert abs(got - t / 4.0) > 0.01                 # not the weighted mean of angles


def test_order_and_quaternion_sign_do_not_matter():
    rng = np.random.default_rng(4)
    base = euler_zyx(0.5, 0.2, -0.1)
    rotations = [base @ euler_zyx(*rng.normal(0, 0.2, 3)) for _ in range(5)]
    weights = rng.uniform(0.5, 2.0, 5)
    reference = rotation_mean(rotations, weights)
    for perm in itertools.permutations(range(5)):
        m = rotation_mean([rotations[i] for i in perm], weights[list(perm)])
        assert rotation_distance_rad(m, reference) < 1e-9
    # a chained SLERP, by contrast, depends on the order
    def chained_slerp(rs):
        acc = rs[0]
        for k, r in enumerate(rs[1:], start=2):
            rel = acc.T @ r
            q = matrix_to_quaternion(rel)
            angle = 2 * math.atan2(np.linalg.norm(q[1:]), q[0])
            axis = q[1:] / max(np.linalg.norm(q[1:]), 1e-12)
            acc = acc @ _axis_angle(axis, angle / k)
        return acc
    a = chained_slerp(rotations)
    b = chained_slerp(rotations[::-1])
    assert rotation_distance_rad(a, b) > 1e-4


def test_quaternion_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(50):
        R = euler_zyx(*rng.uniform(-3, 3, 3))
        assert np.allclose(quaternion_to_matrix(matrix_to_quaternion(R)), R, atol=1e-12)
    for R in (rot_x(math.pi), rot_y(math.pi), rot_z(math.pi)):     # the 180 deg branches
        assert np.allclose(quaternion_to_matrix(matrix_to_quaternion(R)), R, atol=1e-12)


def test_bad_input_is_a_clear_error():
    with pytest.raises(ValueError, match="no rotations"):
        rotation_mean([])
    with pytest.raises(ValueError, match="weights"):
        rotation_mean([np.eye(3)], [-1.0])


def test_fuse_poses_averages_translations_and_rotations():
    a = Pose(rot_z(0.1), np.array([1.0, 0.0, 5.0]))
    b = Pose(rot_z(-0.1), np.array([3.0, 0.0, 5.0]))
    f = fuse_poses([a, b])
    assert np.allclose(f.t, [2.0, 0.0, 5.0])
    assert rotation_distance_rad(f.R, np.eye(3)) < 1e-12
