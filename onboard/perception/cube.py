"""The boat's pose from the docking cube's tags.

Two ways to turn a frame into a fix:
- `pose`: the cube's full pose in the camera from its tags
  (body_pose.observe_box), inverted against the cube's known world pose:
  T_world_body = T_world_cube * inverse(T_cam_cube) * inverse(T_body_cam).
  Gives position and heading; but a rotation error e of the cube's pose turns
  into a position error of e x range, and a far tag's rotation is poor.
- `bearing`: only the tags' positions in the camera (range and bearing, which stay
  good far out) are used. What it measures is a vector in the level body frame
  (x forward, y starboard, horizontal: the IMU's roll and pitch taken out, no
  heading) from the body origin to the seen tags' centre, whose world position is
  known; the fix carries that vector as measured (`LevelBodyVector`, for the EKF,
  which turns it with its own heading) and, for everything else, the position it
  gives with the compass heading: p = p_tags - R(heading) v. That position's
  error is about range x compass error. No heading comes out.
Which one is better depends on range AND view: measured (bench_tags,
docs/perception.md), a lone tag seen face-on has a weak yaw and `bearing` wins
beyond a few metres, while two faces seen at 45 deg give a joint PnP so good
that `pose` wins out to 40 m. So the switch is made per frame on the predicted
position covariance of each method (first-order propagation of the corner noise
through the PnP, plus the compass noise for `bearing`): the smaller one is
used. `far_range_m` is a hard limit beyond which only `bearing` is used.
The fixes go raw to the EKF and to the paper's EWMA baseline
(onboard/localisation.py, onboard/estimation/).

Frames: world NED, cube = the cube's object frame (tag_layout.py), body, camera.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import cv2
import numpy as np

from onboard.perception.body_pose import BoxObservation, observe_box
from onboard.perception.camera_model import CameraInfo
from onboard.perception.detector import TagDetection
from onboard.angles import wrap_pi
from onboard.perception.geometry import Pose, euler_zyx, yaw_pitch_roll
from onboard.perception.pose import Attitude, up_in_camera
from onboard.perception.tag_layout import CubePlacement, TaggedBox, cube_layout

FIX_METHODS = ("pose", "bearing")
# 1-sigma corner error per detector, from rendered frames against true corners
# (RMS per coordinate 0.09-0.17 px for AprilTag 3 and 0.12-0.39 px for ArUco
# over 2-40 m, docs/perception.md), raised to cover the detectors' correlated
# corner bias on big tags, which independent noise does not model.
CORNER_SD_PX_BY_DETECTOR = {"apriltag3": 0.25, "aruco": 0.4}


@dataclass(frozen=True)
class FixNoiseModel:
    """Noise figures behind a fix's covariance.

    corner_sd_px: 1-sigma error of a detected corner (measured on rendered tags
      against true corners, docs/perception.md), propagated through the PnP;
    compass_sd_rad: 1-sigma error of the IMU heading the bearing method uses;
    min_position_sd_m: a floor for what the model does not know (cube placement,
      mount calibration).
    """

    corner_sd_px: float = 0.25
    compass_sd_rad: float = math.radians(1.0)
    min_position_sd_m: float = 0.01
    min_heading_sd_rad: float = math.radians(0.1)
    # Systematic errors: what corner NOISE does not cover, because it does not
    # average out over consecutive fixes (it changes slowly with the view).
    # corner_bias_px: a detected quad sits about this much outside the true edge
    #   on small tags (docs/perception.md, "Camera path against the sensor
    #   fidelity": ~0.2 px on 10 px boat tags; ~0.07 px on the cube's 27 px tags at
    #   25 m in the tag bench): the tag looks 2 bias / side bigger, so the range
    #   reads short by that fraction, along the line of sight;
    # pose_heading_bias_per_m_rad: a pose fix's heading from the tags' rotation is
    #   biased by about this much per metre of range (a far tag's rotation comes from
    #   ever fewer pixels), which moves the fix across the line of sight by range x
    #   bias: 2.5e-4 gives 0.04, 0.07, 0.12, 0.18 m across at 12, 17, 22, 27 m, where
    #   0.03, 0.07, 0.15, 0.25 m were measured (docs/docking.md, "Measured");
    # systematic_inflation: how many consecutive fixes share one systematic error
    #   (about 2 s at 8.5 fixes a second): the filter would otherwise average them
    #   as independent and trust them that many times too much (covariance
    #   inflation for time-correlated measurement errors). 0 turns the term off.
    corner_bias_px: float = 0.1
    pose_heading_bias_per_m_rad: float = 2.5e-4
    systematic_inflation: float = 16.0


@dataclass(frozen=True)
class LevelBodyVector:
    """What a bearing fix measured: the vector from the body origin to a known world
    point (the centre of the cube tags seen, weighted as in the fix) in the level
    body frame (x forward, y starboard, horizontal; the IMU's roll and pitch taken
    out, no heading), and its covariance in that frame: corner noise, floor and the
    systematic part, no compass."""

    fwd_m: float
    stbd_m: float
    cov_m2: np.ndarray                # 2x2, level body frame
    target_north_m: float             # the world point it points at (NED)
    target_east_m: float


@dataclass(frozen=True)
class CubeFix:
    """One frame's estimate of the boat's pose (its body origin) from the cube."""

    capture_time_boot_ms: int
    camera: str
    method: str                       # "pose" or "bearing"
    north_m: float
    east_m: float
    heading_rad: float | None         # from the tags (pose method); None for bearing fixes
    cov_ne_m2: np.ndarray             # 2x2, (north, east)
    heading_sd_rad: float | None
    range_m: float                    # camera to the nearest cube tag seen
    bearing_world_rad: float          # direction boat -> cube, clockwise from north
    tag_ids: tuple[int, ...]
    # the same position and heading in the cube's frame (x front, y right of the cube)
    cube_x_m: float
    cube_y_m: float
    cube_heading_rad: float | None
    body_vector: LevelBodyVector | None = None    # bearing fixes: what the camera measured

    @property
    def position_sd_m(self) -> float:
        return math.sqrt(float(np.trace(self.cov_ne_m2)))

    def to_record(self) -> dict:
        c = self.cov_ne_m2
        return {"time_boot_ms": self.capture_time_boot_ms, "camera": self.camera, "method": self.method,
                "north_m": round(self.north_m, 4), "east_m": round(self.east_m, 4),
                "heading_rad": None if self.heading_rad is None else round(self.heading_rad, 5),
                "cov_m2": [float(f"{c[0, 0]:.3e}"), float(f"{c[0, 1]:.3e}"), float(f"{c[1, 1]:.3e}")],
                "heading_sd_rad": None if self.heading_sd_rad is None else float(f"{self.heading_sd_rad:.3e}"),
                "range_m": round(self.range_m, 3), "tag_ids": list(self.tag_ids)}


def _numerical_jacobian(f, x0: np.ndarray, step: float = 1e-6) -> np.ndarray:
    y0 = np.asarray(f(x0))
    J = np.zeros((len(y0), len(x0)))
    for i in range(len(x0)):
        dx = np.zeros(len(x0))
        dx[i] = step
        J[:, i] = (np.asarray(f(x0 + dx)) - np.asarray(f(x0 - dx))) / (2.0 * step)
    return J


@dataclass(frozen=True)
class _Candidate:
    method: str
    north_m: float
    east_m: float
    heading_rad: float | None
    cov_ne: np.ndarray
    heading_sd_rad: float | None
    body_vector: LevelBodyVector | None = None


@dataclass
class CubeLocaliser:
    placement: CubePlacement
    layout: TaggedBox | None = None
    far_range_m: float = 60.0
    noise: FixNoiseModel = FixNoiseModel()
    # "auto" (smaller predicted covariance), or force "pose" / "bearing"
    method: str = "auto"

    def __post_init__(self) -> None:
        if self.layout is None:
            self.layout = cube_layout()
        if not (self.far_range_m > 0.0):
            raise ValueError(f"far_range_m must be > 0, got {self.far_range_m}")
        if self.method not in ("auto",) + FIX_METHODS:
            raise ValueError(f"cube fix method must be auto, pose or bearing, got {self.method!r}")
        self.T_world_cube = self.placement.T_world_cube
        self.last_observation: BoxObservation | None = None
        self.last_candidates: dict[str, _Candidate] = {}

    def locate(self, detections: list[TagDetection], camera: CameraInfo, attitude: Attitude,
               capture_time_boot_ms: int) -> CubeFix | None:
        """A fix from this frame's cube tags, or None if it shows none usable."""
        self.last_observation = None
        self.last_candidates = {}
        if not any(d.tag_id in self.layout.tag_by_id for d in detections):
            return None
        R_world_body_imu = attitude.R_world_body()
        R_world_cam_imu = R_world_body_imu @ camera.mount.R_body_cam
        predicted = None
        if attitude.heading_rad is not None:
            predicted = R_world_cam_imu.T @ self.T_world_cube.R      # R_cam_cube
        obs = observe_box(self.layout, detections, camera.intrinsics, up_in_camera(R_world_cam_imu), predicted)
        self.last_observation = obs
        if obs is None:
            return None
        cov_rt = obs.covariance_rvec_tvec(camera.intrinsics, self.noise.corner_sd_px)
        candidates = {"pose": self.pose_candidate(obs, camera, attitude, cov_rt)}
        if attitude.heading_rad is not None:
            candidates["bearing"] = self.bearing_candidate(obs, camera, attitude, cov_rt)
        self.last_candidates = candidates
        range_m = obs.nearest_range_m
        if self.method != "auto" and self.method in candidates:
            chosen = candidates[self.method]
        elif "bearing" in candidates and (range_m > self.far_range_m or
                                          np.trace(candidates["bearing"].cov_ne) < np.trace(candidates["pose"].cov_ne)):
            chosen = candidates["bearing"]
        else:
            chosen = candidates["pose"]
        return self._fix(chosen, obs, camera, capture_time_boot_ms, range_m)

    # -- the two methods, each as a function of the PnP result, so that the
    #    covariance is the same function's Jacobian times the PnP covariance

    def _pose_function(self, camera: CameraInfo, attitude: Attitude):
        t_body_cam = camera.mount.t_body_cam
        R_cam_body = camera.mount.R_body_cam.T

        def f(x: np.ndarray) -> np.ndarray:
            R_cam_obj, _ = cv2.Rodrigues(x[:3].reshape(3, 1))
            T_world_cam = self.T_world_cube @ Pose(R_cam_obj, x[3:6]).inverse()
            heading, _, _ = yaw_pitch_roll(T_world_cam.R @ R_cam_body)
            # tilt from the IMU (better than a tag's), heading from the tags
            p = T_world_cam.t - euler_zyx(heading, attitude.pitch_rad, attitude.roll_rad) @ t_body_cam
            return np.array([p[0], p[1], heading])
        return f

    def pose_candidate(self, obs: BoxObservation, camera: CameraInfo, attitude: Attitude,
                       cov_rt: np.ndarray) -> _Candidate:
        f = self._pose_function(camera, attitude)
        rvec, _ = cv2.Rodrigues(obs.T_cam_obj.R)
        x0 = np.concatenate([rvec.ravel(), obs.T_cam_obj.t])
        y = f(x0)

        def unwrapped(x: np.ndarray) -> np.ndarray:    # heading relative to y's, so no wrap jump
            v = f(x)
            return np.array([v[0], v[1], wrap_pi(v[2] - y[2])])
        J = _numerical_jacobian(unwrapped, x0)
        cov = J @ cov_rt @ J.T
        n = self.noise
        cov_ne = cov[:2, :2] + np.eye(2) * n.min_position_sd_m ** 2
        heading_sd = math.sqrt(max(cov[2, 2], 0.0) + n.min_heading_sd_rad ** 2)
        return _Candidate("pose", float(y[0]), float(y[1]), wrap_pi(float(y[2])), cov_ne, heading_sd)

    def bearing_candidate(self, obs: BoxObservation, camera: CameraInfo, attitude: Attitude,
                          cov_rt: np.ndarray) -> _Candidate:
        tag_centres_obj = np.array([self.layout.tag_by_id[tp.tag_id].T_obj_tag.t for tp in obs.tag_poses])
        weights = np.array([d.side_px ** 2 for d in obs.detections])
        weights = weights / weights.sum()
        target_world = weights @ self.T_world_cube.apply(tag_centres_obj)
        t_body_cam = camera.mount.t_body_cam
        R_body_cam = camera.mount.R_body_cam
        R_level_body = euler_zyx(0.0, attitude.pitch_rad, attitude.roll_rad)

        def f(x: np.ndarray) -> np.ndarray:
            """PnP result -> the level body frame's vector to the tags' centre."""
            R_cam_obj, _ = cv2.Rodrigues(x[:3].reshape(3, 1))
            p_cam_target = weights @ (tag_centres_obj @ R_cam_obj.T + x[3:6])
            return (R_level_body @ (R_body_cam @ p_cam_target + t_body_cam))[:2]
        rvec, _ = cv2.Rodrigues(obs.T_cam_obj.R)
        x0 = np.concatenate([rvec.ravel(), obs.T_cam_obj.t])
        v_level = f(x0)
        J = _numerical_jacobian(f, x0)
        cov_level = J @ cov_rt @ J.T + np.eye(2) * self.noise.min_position_sd_m ** 2
        # level body -> world NE with the compass: p = target - R(heading) v; the
        # compass error moves p by -R(heading) S v per radian, S a quarter turn
        c, s = math.cos(attitude.heading_rad), math.sin(attitude.heading_rad)
        R_ne_level = np.array([[c, -s], [s, c]])
        p_ne = target_world[:2] - R_ne_level @ v_level
        dp_dheading = -R_ne_level @ np.array([-v_level[1], v_level[0]])
        cov_ne = (R_ne_level @ cov_level @ R_ne_level.T
                  + self.noise.compass_sd_rad ** 2 * np.outer(dp_dheading, dp_dheading))
        body = LevelBodyVector(float(v_level[0]), float(v_level[1]), cov_level,
                               float(target_world[0]), float(target_world[1]))
        return _Candidate("bearing", float(p_ne[0]), float(p_ne[1]), None, cov_ne, None, body)

    def systematic_cov_m2(self, method: str, range_m: float, side_px: float,
                          bearing_rad: float) -> np.ndarray:
        """The fix's systematic error as a covariance, already inflated by
        systematic_inflation: range reading short along the line of sight (the
        corner bias over the biggest tag's side in pixels), and for pose fixes the
        heading bias across it. bearing_rad is the line of sight's direction, from
        north in (north, east), or from the bow in the level body frame (x forward,
        y starboard) for a bearing fix's body vector: the covariance is in that frame."""
        n = self.noise
        if n.systematic_inflation <= 0.0 or side_px <= 0.0:
            return np.zeros((2, 2))
        along = range_m * 2.0 * n.corner_bias_px / side_px
        across = range_m * math.tan(n.pose_heading_bias_per_m_rad * range_m) if method == "pose" else 0.0
        u = np.array([math.cos(bearing_rad), math.sin(bearing_rad)])    # towards the cube
        v = np.array([-u[1], u[0]])
        return n.systematic_inflation * (along ** 2 * np.outer(u, u) + across ** 2 * np.outer(v, v))

    def _fix(self, c: _Candidate, obs: BoxObservation, camera: CameraInfo, time_ms: int, range_m: float) -> CubeFix:
        d = self.T_world_cube.t[:2] - np.array([c.north_m, c.east_m])
        bearing = math.atan2(d[1], d[0])
        side_px = max((det.side_px for det in obs.detections), default=0.0)
        systematic_ne = self.systematic_cov_m2(c.method, range_m, side_px, bearing)
        body = c.body_vector
        if body is not None:     # the same error along the line of sight in the level body frame
            los_level_rad = math.atan2(body.stbd_m, body.fwd_m)
            body = replace(body, cov_m2=body.cov_m2 + self.systematic_cov_m2(c.method, range_m, side_px,
                                                                            los_level_rad))
        c = replace(c, cov_ne=c.cov_ne + systematic_ne, body_vector=body)
        p_cube = self.T_world_cube.inverse().apply(np.array([c.north_m, c.east_m, 0.0]))
        cube_heading = None if c.heading_rad is None else wrap_pi(c.heading_rad - self.placement.yaw_rad)
        return CubeFix(time_ms, camera.name, c.method, c.north_m, c.east_m, c.heading_rad, c.cov_ne,
                       c.heading_sd_rad, range_m, bearing, obs.tag_ids, float(p_cube[0]), float(p_cube[1]),
                       cube_heading, c.body_vector)
