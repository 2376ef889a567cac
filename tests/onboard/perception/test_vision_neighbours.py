"""Neighbours from pixels: rendered boats -> records in our body frame."""
from __future__ import annotations

import math

from hil_sim.camera.renderer import CameraEffects
from hil_sim.camera.stream import CameraRig, RigCamera, scene_objects
from hil_sim.truth import VehicleTruth
from onboard.perception.camera_model import MountPose, default_camera
from onboard.perception.pose import Attitude
from onboard.perception.record import NeighbourRecord
from onboard.perception.vision import VisionConfig, VisionPipeline


def _truth(n, e, h):
    return VehicleTruth(0.0, n, e, h, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _body(own: VehicleTruth, other: VehicleTruth) -> tuple[float, float]:
    dn, de = other.north_m - own.north_m, other.east_m - own.east_m
    c, s = math.cos(own.heading_rad), math.sin(own.heading_rad)
    return c * dn + s * de, -s * dn + c * de


TRUTHS = {1: _truth(0.0, 0.0, 0.2), 2: _truth(5.0, -0.5, 0.9), 3: _truth(9.0, 2.5, -2.0),
          4: _truth(-5.0, 0.0, 0.0)}      # boat 4 is behind us


def test_boats_in_view_become_records_near_the_truth():
    cams = [RigCamera(default_camera("front", MountPose(x_m=0.5, z_m=-0.4)), effects=CameraEffects())]
    rig = CameraRig(1, cams, seed=4)
    frame = rig.capture(0, 1.0, TRUTHS[1], scene_objects(TRUTHS))
    vision = VisionPipeline(VisionConfig(), own_boat_id=1)
    result = vision.process(frame, Attitude(0.0, 0.0, TRUTHS[1].heading_rad))
    seen = {o.neighbour_id: o for o in result.neighbours}
    assert set(seen) == {2, 3}                       # not 4 (behind), not ourselves
    for boat, obs in seen.items():
        x, y = _body(TRUTHS[1], TRUTHS[boat])
        err = math.hypot(obs.x_fwd_m - x, obs.y_stbd_m - y)
        assert err < 0.15, (boat, err)
        sd = math.sqrt(obs.cov_m2[0] + obs.cov_m2[2])
        assert err < 4 * sd + 0.02                   # the covariance is not overconfident
        assert obs.capture_ms == 1000 and isinstance(obs, NeighbourRecord)
        assert obs.tag_id // 10 == boat


def test_own_tags_are_ignored_even_if_seen():
    # our own stern camera would see our own hull if the renderer drew it; the
    # records must not contain ourselves either way
    cams = [RigCamera(default_camera("back", MountPose(x_m=-0.7, z_m=-0.4, yaw_rad=math.pi)))]
    rig = CameraRig(1, cams, seed=1)
    frame = rig.capture(0, 0.0, TRUTHS[1], scene_objects(TRUTHS))
    result = VisionPipeline(VisionConfig(), own_boat_id=1).process(frame, Attitude(0, 0, TRUTHS[1].heading_rad))
    assert all(o.neighbour_id != 1 for o in result.neighbours)
    assert {o.neighbour_id for o in result.neighbours} == {4}
