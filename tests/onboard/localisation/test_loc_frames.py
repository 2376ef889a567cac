"""Rendered frames through the localiser (onboard/localisation.py): a boat at a
known pose 10 m from the cube localises from its camera alone; frames that are
noise, corrupt, of the wrong size, without a tag or without an IMU attitude
give no fix and no crash."""
from __future__ import annotations

import math

import numpy as np

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, cube_object
from onboard.estimation import EkfConfig, EwmaConfig
from onboard.localisation import Localiser, VisionFrontEnd
from onboard.perception.camera_model import default_camera
from onboard.perception.frame import Frame, frame_to_packet_parts
from onboard.perception.tag_layout import CubePlacement
from onboard.perception.vision import vision_config_from_dict
from onboard.perception.wire import Packet

CUBE = CubePlacement(north_m=0.0, east_m=0.0, yaw_rad=math.pi)       # tag 0 looks south
CAMERA = default_camera()
# 10 m south-east of the cube, looking at it: tag 0 at ~27 deg, tag 3 (east face) grazing
BOAT_NE = (-9.0, 4.5)
HEADING = math.atan2(-BOAT_NE[1], -BOAT_NE[0])


def _localiser() -> Localiser:
    cfg = vision_config_from_dict({"cube": {"north_m": CUBE.north_m, "east_m": CUBE.east_m,
                                            "yaw_rad": CUBE.yaw_rad}})
    return Localiser(VisionFrontEnd(cfg, own_boat_id=1), EkfConfig(), EwmaConfig())


def _frames(n: int, seed: int = 5):
    renderer = CameraRenderer(CAMERA, CameraEffects(), seed=seed)
    rng = np.random.default_rng(seed)
    T = body_pose(BOAT_NE[0], BOAT_NE[1], HEADING)
    scene = [cube_object(CUBE)]
    return [Frame(renderer.render(T, scene, 0.0, None, rng), 100 * (k + 1), CAMERA) for k in range(n)]


def test_a_still_boat_localises_from_the_cube_alone():
    loc = _localiser()
    frames = _frames(12)
    t_ms = 0
    outcomes = []
    for frame in frames:
        # the IMU runs ahead of the camera: frames come 100 ms after capture
        while t_ms <= frame.capture_time_boot_ms + 100:
            loc.add_attitude(t_ms, 0.0, 0.0, HEADING, 0.0)
            t_ms += 50
        out = loc.process_frame(frame, offset_ms=0)
        assert out.error is None and out.cube_fix is not None
        outcomes.append(out)
    est = loc.estimate(t_ms / 1000.0)
    assert est.ekf is not None
    error = math.hypot(est.ekf.north_m - BOAT_NE[0], est.ekf.east_m - BOAT_NE[1])
    assert error < 0.1, error
    assert abs(math.degrees(math.remainder(est.ekf.heading_rad - HEADING, math.tau))) < 1.0
    assert est.position_sigma_m < 0.15
    assert est.ewma is not None
    assert math.hypot(est.ewma.north_m - BOAT_NE[0], est.ewma.east_m - BOAT_NE[1]) < 0.2
    c = loc.front_end.counters
    assert c.frames == 12 and c.cube_fixes == 12 and c.bad_frames == 0
    assert sum(loc.counters.cube_outcomes.values()) == 12
    assert loc.counters.cube_outcomes.get("rejected", 0) <= 1
    # fixes are stamped with their capture time on the boat clock (here offset 250 ms)
    late = loc.front_end.process(frames[0], offset_ms=250)
    assert late.capture_ms == frames[0].capture_time_boot_ms + 250


def test_frames_that_cannot_give_a_fix_do_not_crash_and_do_not_fix():
    loc = _localiser()
    for t_ms in range(0, 2000, 50):
        loc.add_attitude(t_ms, 0.0, 0.0, HEADING, 0.0)
    w, h = CAMERA.intrinsics.width_px, CAMERA.intrinsics.height_px
    rng = np.random.default_rng(1)
    noise = Frame(rng.integers(0, 256, (h, w), dtype=np.uint8), 1000, CAMERA)
    renderer = CameraRenderer(CAMERA, CameraEffects(), seed=2)
    empty_sky_and_water = Frame(renderer.render(body_pose(-9.0, 4.5, HEADING + math.pi), [cube_object(CUBE)],
                                                0.0, None, rng), 1100, CAMERA)
    wrong_size = Frame(np.zeros((h // 2, w), np.uint8), 1200, CAMERA)
    header, payload = frame_to_packet_parts(_frames(1)[0])
    corrupt = Packet(header, payload[: len(payload) // 3])            # truncated pixels
    not_a_frame = Packet({"type": "frame", "time_boot_ms": 1300, "camera": "front"}, b"xx")
    results = [loc.process_frame(noise, 0), loc.process_frame(empty_sky_and_water, 0),
               loc.process_frame(wrong_size, 0), loc.process_packet(corrupt, 0),
               loc.process_packet(not_a_frame, 0), loc.process_frame("garbage", 0)]
    assert all(r.cube_fix is None for r in results)
    assert results[0].error is None and results[1].error is None     # fine frames, nothing in them
    assert all(r.error for r in results[2:])
    assert loc.front_end.counters.bad_frames == 4
    assert not loc.ekf.initialized and loc.estimate(2.0).ekf is None


def test_a_frame_from_before_the_imu_woke_up_is_dropped():
    loc = _localiser()
    frame = _frames(1)[0]
    out = loc.process_frame(frame, 0)
    assert out.cube_fix is None and out.error and loc.front_end.counters.no_attitude == 1
    assert not loc.ekf.initialized
