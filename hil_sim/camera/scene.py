"""What the cameras look at: tagged boxes (the docking cube, the boats) placed in
the world, over water and sky.

Frames: world = local NED; each object's frame is its TaggedBox object frame
(onboard/perception/tag_layout.py: x forward, y starboard, z down, origin at the
bottom-face centre on the waterline). T_world_obj places it.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hil_sim.truth import VehicleTruth
from onboard.perception.geometry import Pose, euler_zyx
from onboard.perception.tag_layout import CubePlacement, TaggedBox, boat_layout, cube_layout


@dataclass(frozen=True)
class Appearance:
    """Scene radiance in grey levels (0..255) at full light."""

    face_gray: int = 225          # white paint around the tags
    tag_white: int = 225
    tag_black: int = 25
    top_gray: int = 150           # top of the box (no tag)


@dataclass(frozen=True)
class SceneObject:
    box: TaggedBox
    T_world_obj: Pose
    appearance: Appearance = Appearance()
    # a boat must not render itself into its own cameras
    boat_id: int | None = None


@dataclass(frozen=True)
class FlatPatch:
    """A flat shape on the water (a sandbar's, a hazard's outline): its corners in
    world NED on the waterline (z = 0), drawn over the water and under the boxes."""
    corners_world: np.ndarray            # (N, 3)
    gray: int = 170                      # wet sand against the water's darker grey


def obstacle_patches(obstacles) -> list[FlatPatch]:
    """A patch per obstacle of hil_sim/obstacles.py (anything with outline_ned_m())."""
    return [FlatPatch(np.array([[n, e, 0.0] for n, e in o.outline_ned_m()])) for o in obstacles]


def cube_object(placement: CubePlacement, layout: TaggedBox | None = None,
                appearance: Appearance = Appearance()) -> SceneObject:
    return SceneObject(layout if layout is not None else cube_layout(), placement.T_world_cube, appearance)


def body_pose(north_m: float, east_m: float, heading_rad: float) -> Pose:
    """T_world_body of a 3-DOF boat (no roll or pitch, body origin on the waterline)."""
    return Pose(euler_zyx(heading_rad), np.array([north_m, east_m, 0.0]))


def boat_object(boat_id: int, truth: VehicleTruth, length_m: float = 1.2, beam_m: float = 0.5,
                layout: TaggedBox | None = None, appearance: Appearance = Appearance()) -> SceneObject:
    box = layout if layout is not None else boat_layout(boat_id, length_m, beam_m)
    return SceneObject(box, body_pose(truth.north_m, truth.east_m, truth.heading_rad), appearance, boat_id)


def camera_horizontal_range_m(T_world_cam: Pose, obj: SceneObject) -> float:
    d = obj.T_world_obj.t - T_world_cam.t
    return math.hypot(d[0], d[1])
