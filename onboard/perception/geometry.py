"""Rigid-body geometry for perception: rotations, poses, the rotation mean.

Naming: `R_a_b` (or `rotation_a_from_b`) maps a vector's coordinates in frame b
to frame a; `t_a_b` is the origin of b in a's coordinates. So a point p_b maps
as p_a = R_a_b @ p_b + t_a_b, and T_a_c = T_a_b * T_b_c.

Frames used across perception:
- world: local NED (x north, y east, z down);
- body: x forward, y starboard, z down (a boat, or the docking cube's object frame);
- camera: OpenCV's (x right, y down, z forward along the optical axis);
- tag: OpenCV's marker frame (origin at the tag centre, x right, y up, z out of
  the face towards a viewer), corners TL, TR, BR, BL as a viewer sees the tag
  upright - the object-point order cv2.SOLVEPNP_IPPE_SQUARE requires.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np



def rot_x(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(angle_rad: float) -> np.ndarray:
    c, s = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def euler_zyx(yaw_rad: float, pitch_rad: float = 0.0, roll_rad: float = 0.0) -> np.ndarray:
    """R_parent_child for aerospace Z-Y-X Euler angles (yaw, then pitch, then roll).

    With parent = NED and child = body this is the usual attitude matrix: yaw
    clockwise from north seen from above, pitch nose up, roll starboard down.
    """
    return rot_z(yaw_rad) @ rot_y(pitch_rad) @ rot_x(roll_rad)


def yaw_pitch_roll(R_parent_child: np.ndarray) -> tuple[float, float, float]:
    """Inverse of euler_zyx (pitch in [-pi/2, pi/2])."""
    R = np.asarray(R_parent_child, dtype=float)
    pitch = math.asin(max(-1.0, min(1.0, -R[2, 0])))
    yaw = math.atan2(R[1, 0], R[0, 0])
    roll = math.atan2(R[2, 1], R[2, 2])
    return yaw, pitch, roll


# A camera-forward frame (x along the optical axis, y right, z down: a body-like
# frame on the camera, in which the mount's yaw/pitch/roll are given) holds the
# OpenCV camera frame's axes as: x_cv = y_fwd (right), y_cv = z_fwd (down),
# z_cv = x_fwd (forward). R_FWD_CV maps OpenCV camera coordinates to camera-forward ones.
R_FWD_CV = np.array([[0.0, 0.0, 1.0],
                     [1.0, 0.0, 0.0],
                     [0.0, 1.0, 0.0]])


@dataclass(frozen=True)
class Pose:
    """T_a_b: frame b's pose in frame a (R_a_b, t_a_b)."""

    R: np.ndarray
    t: np.ndarray

    @staticmethod
    def identity() -> "Pose":
        return Pose(np.eye(3), np.zeros(3))

    def __matmul__(self, other: "Pose") -> "Pose":
        return Pose(self.R @ other.R, self.R @ other.t + self.t)

    def inverse(self) -> "Pose":
        return Pose(self.R.T, -self.R.T @ self.t)

    def apply(self, points_b: np.ndarray) -> np.ndarray:
        """Points (N,3) or (3,) in frame b -> frame a."""
        p = np.asarray(points_b, dtype=float)
        return p @ self.R.T + self.t


def rotation_angle_rad(R: np.ndarray) -> float:
    """Angle of the rotation R (geodesic distance from the identity)."""
    c = (float(np.trace(R)) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def rotation_distance_rad(R1: np.ndarray, R2: np.ndarray) -> float:
    return rotation_angle_rad(R1.T @ R2)


def matrix_to_quaternion(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (w, x, y, z) of a rotation matrix (Shepperd's method:
    branch on the largest diagonal term so no square root is taken of a small
    number)."""
    R = np.asarray(R, dtype=float)
    tr = R[0, 0] + R[1, 1] + R[2, 2]
    if tr > max(R[0, 0], R[1, 1], R[2, 2]):
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [0.25 * s, (R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s]
    elif R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [(R[2, 1] - R[1, 2]) / s, 0.25 * s, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s]
    elif R[1, 1] >= R[2, 2]:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 2] - R[2, 0]) / s, (R[0, 1] + R[1, 0]) / s, 0.25 * s, (R[1, 2] + R[2, 1]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[1, 0] - R[0, 1]) / s, (R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, 0.25 * s]
    q = np.array(q)
    return q / np.linalg.norm(q)


def quaternion_to_matrix(q: np.ndarray) -> np.ndarray:
    w, x, y, z = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ])


def rotation_mean(rotations: list[np.ndarray] | np.ndarray,
                  weights: list[float] | np.ndarray | None = None) -> np.ndarray:
    """Weighted chordal L2 mean of rotations: the R minimising sum w_i ||R - R_i||_F^2.

    Computed as the principal eigenvector of M = sum w_i q_i q_i^T (Markley,
    Cheng, Crassidis, Oshman, "Averaging Quaternions", J. Guidance, Control and
    Dynamics 30(4), 2007, eq. 12-13). q and -q give the same q q^T, so the sign
    of each quaternion does not matter and, unlike chained SLERP, the result does
    not depend on the order of the inputs.
    """
    Rs = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    if len(Rs) == 0:
        raise ValueError("rotation_mean of no rotations")
    w = np.ones(len(Rs)) if weights is None else np.asarray(weights, dtype=float).ravel()
    if w.shape != (len(Rs),) or np.any(w < 0) or not np.any(w > 0):
        raise ValueError("rotation_mean weights must be one non-negative value per rotation, not all zero")
    Q = np.array([matrix_to_quaternion(R) for R in Rs])
    M = (Q * w[:, None]).T @ Q
    eigenvalues, eigenvectors = np.linalg.eigh(M)
    return quaternion_to_matrix(eigenvectors[:, int(np.argmax(eigenvalues))])
