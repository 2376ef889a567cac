"""Where the AprilTags are: on the docking cube and on every boat.

Both are boxes carrying one tag at the centre of each vertical side face. The
simulator renders them from these definitions and the boat process uses the
same ones to turn detections into poses, so the two cannot drift apart.

Object frame of a box (the cube's frame, or a boat's body frame): x forward,
y starboard, z down, origin at the centre of the bottom face (the waterline);
the box spans x in [-L/2, L/2], y in [-W/2, W/2], z in [-H, 0].
Faces, by index: 0 front (+x, a boat's bow), 1 starboard (+y), 2 back (-x,
stern), 3 port (-y). Tag frames follow geometry.py (OpenCV marker frame: x right,
y up, z out of the face, seen from outside the box).

Tag ids (36h11): the cube carries 0..3 (face 0..3); boat b carries 10*b + face,
so boat ids 1..58 fit in the family's 587 codes and a tag id names its boat.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from onboard.perception.geometry import Pose, euler_zyx

FACE_NAMES = ("front", "starboard", "back", "port")
FACE_NORMALS_OBJ = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
_DOWN = np.array([0.0, 0.0, 1.0])

CUBE_FIRST_TAG_ID = 0
BOAT_TAG_STRIDE = 10
TAG36H11_CODES = 587
MAX_BOAT_ID = (TAG36H11_CODES - 4) // BOAT_TAG_STRIDE     # 58: its face-3 tag is 583

# Default docking cube (assumed): 0.6 m tags (black-square edge) on a
# 0.8 m cube, which leaves the one-cell (0.075 m) white border the tag needs.
DEFAULT_CUBE_EDGE_M = 0.8
DEFAULT_CUBE_TAG_SIZE_M = 0.6
# Boats (assumed): a tag board 0.5 m high around the hull; 0.4 m tags fit the
# 0.5 m bow face of the 1.2 m x 0.5 m "bay" with their 0.05 m white border.
DEFAULT_BOAT_BOX_HEIGHT_M = 0.5
DEFAULT_BOAT_TAG_SIZE_M = 0.4


def tag_corners_in_tag(size_m: float) -> np.ndarray:
    """The black square's corners in the tag frame, TL, TR, BR, BL (the object
    points cv2.SOLVEPNP_IPPE_SQUARE expects)."""
    h = size_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def face_rotation_obj_tag(face: int) -> np.ndarray:
    """R_obj_tag of a tag upright on a side face: z_tag = outward normal, y_tag = up
    (-z of the object frame), x_tag = right as seen from outside."""
    n = FACE_NORMALS_OBJ[face]
    x_tag = np.cross(_DOWN, -n)
    y_tag = -_DOWN
    return np.column_stack([x_tag, y_tag, n])


@dataclass(frozen=True)
class TagPlacement:
    tag_id: int
    size_m: float
    face: int
    T_obj_tag: Pose

    @cached_property
    def corners_obj(self) -> np.ndarray:
        """Black-square corners (4,3) in the object frame, TL, TR, BR, BL."""
        return self.T_obj_tag.apply(tag_corners_in_tag(self.size_m))


@dataclass(frozen=True)
class TaggedBox:
    name: str
    length_m: float
    width_m: float
    height_m: float
    tags: tuple[TagPlacement, ...]

    @cached_property
    def tag_by_id(self) -> dict[int, TagPlacement]:
        return {t.tag_id: t for t in self.tags}

    def face_extent_m(self, face: int) -> float:
        """Width of a side face (along the tag's x axis)."""
        return self.width_m if face in (0, 2) else self.length_m

    def face_centre_obj(self, face: int) -> np.ndarray:
        half = self.length_m / 2.0 if face in (0, 2) else self.width_m / 2.0
        return FACE_NORMALS_OBJ[face] * half + np.array([0.0, 0.0, -self.height_m / 2.0])

    def face_corners_obj(self, face: int) -> np.ndarray:
        """A side face's corners (4,3), TL, TR, BR, BL as seen from outside."""
        R = face_rotation_obj_tag(face)
        c = self.face_centre_obj(face)
        hw, hh = self.face_extent_m(face) / 2.0, self.height_m / 2.0
        local = np.array([[-hw, hh, 0.0], [hw, hh, 0.0], [hw, -hh, 0.0], [-hw, -hh, 0.0]])
        return local @ R.T + c

    def top_corners_obj(self) -> np.ndarray:
        hl, hw = self.length_m / 2.0, self.width_m / 2.0
        z = -self.height_m
        return np.array([[hl, -hw, z], [hl, hw, z], [-hl, hw, z], [-hl, -hw, z]])


def tagged_box(name: str, length_m: float, width_m: float, height_m: float,
               tag_ids: tuple[int, int, int, int], tag_size_m: float) -> TaggedBox:
    """A box with one tag centred on each side face (ids in face order)."""
    if min(length_m, width_m, height_m) <= 0:
        raise ValueError(f"{name}: box dimensions must be > 0, got {length_m} x {width_m} x {height_m}")
    border = tag_size_m * 10.0 / 8.0    # the tag with its one-cell white border
    if tag_size_m <= 0 or border > min(length_m, width_m, height_m) + 1e-9:
        raise ValueError(f"{name}: a {tag_size_m} m tag (with its white border, {border:.3f} m) "
                         f"does not fit a {length_m} x {width_m} x {height_m} m box")
    box = TaggedBox(name, length_m, width_m, height_m, ())
    tags = tuple(TagPlacement(int(tid), float(tag_size_m), face,
                              Pose(face_rotation_obj_tag(face), box.face_centre_obj(face)))
                 for face, tid in enumerate(tag_ids))
    return TaggedBox(name, length_m, width_m, height_m, tags)


def cube_layout(edge_m: float = DEFAULT_CUBE_EDGE_M, tag_size_m: float = DEFAULT_CUBE_TAG_SIZE_M,
                first_tag_id: int = CUBE_FIRST_TAG_ID) -> TaggedBox:
    return tagged_box("cube", edge_m, edge_m, edge_m, tuple(first_tag_id + f for f in range(4)), tag_size_m)


def boat_tag_ids(boat_id: int) -> tuple[int, int, int, int]:
    if not (1 <= boat_id <= MAX_BOAT_ID):
        raise ValueError(f"boat id {boat_id} has no tag ids (1..{MAX_BOAT_ID} fit the 36h11 family)")
    return tuple(BOAT_TAG_STRIDE * boat_id + f for f in range(4))


def boat_id_of_tag(tag_id: int) -> int | None:
    """The boat a tag belongs to, or None for the cube's (and unused) ids."""
    if tag_id < BOAT_TAG_STRIDE or tag_id >= TAG36H11_CODES:
        return None
    return tag_id // BOAT_TAG_STRIDE


def boat_layout(boat_id: int, length_m: float = 1.2, beam_m: float = 0.5,
                height_m: float = DEFAULT_BOAT_BOX_HEIGHT_M,
                tag_size_m: float = DEFAULT_BOAT_TAG_SIZE_M) -> TaggedBox:
    return tagged_box(f"boat{boat_id}", length_m, beam_m, height_m, boat_tag_ids(boat_id), tag_size_m)


@dataclass(frozen=True)
class CubePlacement:
    """The docking cube's pose in the world: T_world_cube, its object frame's origin
    (bottom-face centre) at (north, east, down) and its front face (tag 0's)
    outward normal along the heading yaw_rad (clockwise from north)."""

    north_m: float = 0.0
    east_m: float = 0.0
    down_m: float = 0.0           # < 0 raises the cube's bottom above the water
    yaw_rad: float = 0.0

    @property
    def T_world_cube(self) -> Pose:
        return Pose(euler_zyx(self.yaw_rad), np.array([self.north_m, self.east_m, self.down_m]))
