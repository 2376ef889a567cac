"""Neighbours from pixels: other boats' tags in a frame become relative-position
records in our own body frame - the same NeighbourRecord (record.py) as the
simulator's `sensor` fidelity writes (hil_sim/sensing/relative_sensor.py), so
the formation controller cannot tell which fidelity fed it.

A neighbour is a tagged box (tag_layout.boat_layout); its tags give its pose in
our camera (body_pose.observe_box), whose origin is its body origin. With one
tag seen, the IPPE ambiguity is settled by gravity only (we do not know the
neighbour's heading), then by reprojection; the position error that a wrong
yaw causes is bounded by the tag's offset from the hull's centre (half the
beam or half the length), and the covariance says so.

Frames: camera (OpenCV) -> body (x forward, y starboard, z down) through the
mount; records keep the horizontal part (x_fwd_m, y_stbd_m).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable

import numpy as np

from onboard.perception.body_pose import observe_box
from onboard.perception.camera_model import CameraInfo
from onboard.perception.detector import TagDetection
from onboard.perception.pose import Attitude, up_in_camera
from onboard.perception.record import NeighbourRecord
from onboard.perception.tag_layout import TaggedBox, boat_id_of_tag, boat_layout


@dataclass(frozen=True)
class NeighbourNoiseModel:
    """How sure a neighbour's position is: the corner noise (corner_sd_px)
    propagated through the PnP to the neighbour's origin (first order, as for
    the cube, cube.py), plus - when only one face is seen, so the yaw flip may be
    unresolved - the hull-centre offset times `single_face_yaw_sd_rad`, and a
    floor for what the model does not know (tag placement on the hull)."""

    corner_sd_px: float = 0.25
    single_face_yaw_sd_rad: float = math.radians(5.0)
    min_position_sd_m: float = 0.02


def observe_neighbours(detections: list[TagDetection], camera: CameraInfo, attitude: Attitude,
                       capture_ms: int, own_boat_id: int | None = None,
                       layout_for: Callable[[int], TaggedBox] = boat_layout,
                       noise: NeighbourNoiseModel = NeighbourNoiseModel()) -> list[NeighbourRecord]:
    """One record per neighbouring boat with at least one tag in this frame, stamped
    capture_ms. A neighbour whose numbers come out non-finite gives no record."""
    by_boat: dict[int, list[TagDetection]] = {}
    for d in detections:
        boat = boat_id_of_tag(d.tag_id)
        if boat is None or boat == own_boat_id:
            continue
        by_boat.setdefault(boat, []).append(d)
    if not by_boat:
        return []
    R_world_cam = attitude.R_world_body() @ camera.mount.R_body_cam
    up_cam = up_in_camera(R_world_cam)
    T_body_cam = camera.mount.T_body_cam
    out = []
    for boat, dets in sorted(by_boat.items()):
        try:
            box = layout_for(boat)
        except ValueError:
            continue
        obs = observe_box(box, dets, camera.intrinsics, up_cam)
        if obs is None:
            continue
        p_body = T_body_cam.apply(obs.T_cam_obj.t)
        nearest = min(obs.tag_poses, key=lambda tp: tp.range_m)
        # (rvec, tvec) covariance; tvec is the neighbour's origin in our camera frame
        cov_t_cam = obs.covariance_rvec_tvec(camera.intrinsics, noise.corner_sd_px)[3:, 3:]
        cov = (T_body_cam.R @ cov_t_cam @ T_body_cam.R.T)[:2, :2]
        faces = {box.tag_by_id[t].face for t in obs.tag_ids}
        extra = noise.min_position_sd_m ** 2
        if len(faces) == 1:
            face = next(iter(faces))
            offset = box.length_m / 2.0 if face in (0, 2) else box.width_m / 2.0
            extra += (offset * noise.single_face_yaw_sd_rad) ** 2
        cov = cov + np.eye(2) * extra
        numbers = (float(p_body[0]), float(p_body[1]), float(cov[0, 0]), float(cov[0, 1]), float(cov[1, 1]))
        if not all(math.isfinite(v) for v in numbers):
            continue
        x, y, xx, xy, yy = numbers
        out.append(NeighbourRecord(boat, capture_ms, x, y, (xx, xy, yy), nearest.tag_id))
    return out
