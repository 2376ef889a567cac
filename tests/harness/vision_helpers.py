"""Shared scene builders for the vision tests: rendered frames with known truth."""
from __future__ import annotations

import math

import numpy as np

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, cube_object
from onboard.perception.camera_model import default_camera
from onboard.perception.geometry import Pose
from onboard.perception.tag_layout import CubePlacement, cube_layout

CAMERA = default_camera()
PLACEMENT = CubePlacement(north_m=0.0, east_m=0.0, yaw_rad=0.0)   # tag 0 faces north


def renderer(effects: CameraEffects | None = None, seed: int = 0, camera=CAMERA) -> CameraRenderer:
    return CameraRenderer(camera, effects if effects is not None else CameraEffects.ideal(), seed=seed)


def pose_looking_at_tag0(range_m: float, view_deg: float, aim_offset_deg: float = 0.0,
                         placement: CubePlacement = PLACEMENT, camera=CAMERA) -> Pose:
    """T_world_body with the camera range_m from tag 0's centre at view_deg off its normal."""
    layout = cube_layout()
    T = placement.T_world_cube
    tag = layout.tag_by_id[0]
    p_tag = T.apply(tag.T_obj_tag.t)
    n = T.R @ tag.T_obj_tag.R[:, 2]
    yaw = math.atan2(n[1], n[0]) + math.radians(view_deg)
    p_cam = p_tag[:2] + range_m * np.array([math.cos(yaw), math.sin(yaw)])
    look = p_tag[:2] - p_cam
    heading = math.atan2(look[1], look[0]) + math.radians(aim_offset_deg)
    m = camera.mount
    c, s = math.cos(heading), math.sin(heading)
    p_body = p_cam - np.array([c * m.x_m - s * m.y_m, s * m.x_m + c * m.y_m])
    return body_pose(float(p_body[0]), float(p_body[1]), heading)


def cube_scene(placement: CubePlacement = PLACEMENT):
    return [cube_object(placement)]


def heading_of(T_world_body: Pose) -> float:
    return math.atan2(T_world_body.R[1, 0], T_world_body.R[0, 0])
