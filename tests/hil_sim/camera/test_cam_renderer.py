"""Renderer geometry and sensor effects."""
from __future__ import annotations

import math
import time

import cv2
import numpy as np
import pytest

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, boat_object, cube_object
from hil_sim.camera.stream import CameraRig, RigCamera, scene_objects
from hil_sim.truth import VehicleTruth
from onboard.perception.camera_model import CameraInfo, CameraIntrinsics, MountPose, default_camera
from onboard.perception.detector import AprilTag3Detector
from onboard.perception.frame import frame_from_packet
from onboard.perception.tag_layout import CubePlacement, cube_layout
from onboard.perception.wire import Packet

CAM = default_camera()
CUBE = CubePlacement()             # tag 0 faces north, its centre 0.4 m above the water at (0.4, 0)


def _north_of_cube(dist_m: float, east_m: float = 0.0) -> "Pose":
    """Boat north of the cube, heading south, camera dist_m from tag 0's face."""
    return body_pose(0.4 + dist_m + CAM.mount.x_m, east_m, math.pi)


def test_tag_centre_is_the_pinhole_projection_of_its_3d_centre():
    r = CameraRenderer(CAM, CameraEffects.ideal())
    detector = AprilTag3Detector()
    layout = cube_layout()
    for dist, east, yaw in [(3.0, 0.3, 0.0), (7.0, -1.0, 0.2), (12.0, 1.5, -0.15)]:
        T = body_pose(0.4 + dist + CAM.mount.x_m, east, math.pi + yaw)
        image = r.render(T, [cube_object(CUBE)])
        tag0 = [d for d in detector.detect(image) if d.tag_id == 0][0]
        c = tag0.corners_px
        # intersection of the diagonals (projective invariant: the image of the centre)
        A = np.array([c[2] - c[0], c[1] - c[3]]).T
        s = np.linalg.solve(A, c[1] - c[0])[0]
        centre_px = c[0] + s * (c[2] - c[0])
        # the 3-D centre projected by hand: world -> body -> camera -> pixels
        p_world = CUBE.T_world_cube.apply(layout.tag_by_id[0].T_obj_tag.t)
        R_wb, t_wb = T.R, T.t
        p_body = R_wb.T @ (p_world - t_wb)
        p_cam = CAM.mount.R_body_cam.T @ (p_body - CAM.mount.t_body_cam)
        k = CAM.intrinsics
        expected = np.array([k.fx_px * p_cam[0] / p_cam[2] + k.cx_px, k.fy_px * p_cam[1] / p_cam[2] + k.cy_px])
        assert np.linalg.norm(centre_px - expected) < 0.3, (dist, centre_px, expected)


@pytest.mark.parametrize("dist", [2.0, 5.11, 12.3])
def test_edges_are_sub_pixel_exact(dist):
    """A pixel's value is the area it covers: the mid-level crossing of the black
    square's left and right edges on the centre row sits on the true edge."""
    r = CameraRenderer(CAM, CameraEffects.ideal(), sun_azimuth_rad=0.0)   # tag 0 faces the sun: full light
    T = _north_of_cube(dist, east_m=0.0017)
    image = r.render(T, [cube_object(CUBE)]).astype(float)
    c = r.visible_tags(T, [cube_object(CUBE)])[0]
    row = image[int(round((c[0, 1] + c[3, 1]) / 2))]
    mid = (225 + 25) / 2

    def crossing(x_true, step):
        x = int(round(x_true)) - 3 * step
        for _ in range(12):
            a, b = row[x], row[x + step]
            if (a - mid) * (b - mid) <= 0 and a != b:
                return x + step * (a - mid) / (a - b)
            x += step
    assert abs(crossing((c[0, 0] + c[3, 0]) / 2, 1) - (c[0, 0] + c[3, 0]) / 2) < 0.1
    assert abs(crossing((c[1, 0] + c[2, 0]) / 2, -1) - (c[1, 0] + c[2, 0]) / 2) < 0.1


def test_nearer_boat_hides_the_cube_tag():
    r = CameraRenderer(CAM, CameraEffects.ideal())
    T = _north_of_cube(12.0)
    alone = r.render(T, [cube_object(CUBE)])
    truth = VehicleTruth(0.0, 6.0, 0.0, math.pi / 2, 0, 0, 0, 0, 0, 0, 0)     # broadside, between us and the cube
    blocked = r.render(T, [cube_object(CUBE), boat_object(7, truth)])
    blocked_reversed = r.render(T, [boat_object(7, truth), cube_object(CUBE)])
    detector = AprilTag3Detector()
    assert 0 in {d.tag_id for d in detector.detect(alone)}
    ids = {d.tag_id for d in detector.detect(blocked)}
    assert 0 not in ids and 73 in ids                   # its port-side tag instead (it heads east)
    assert np.array_equal(blocked, blocked_reversed)     # painter's order does not depend on list order


def test_horizon_row_and_sky_above_water():
    r = CameraRenderer(CAM, CameraEffects.ideal())
    image = r.render(body_pose(0, 0, 0.0), []).astype(float)
    # level camera: the horizon is the principal point's row
    assert image[:300].mean() > image[420:].mean() + 60
    pitched = CameraRenderer(CameraInfo("p", CAM.intrinsics, MountPose(z_m=-0.4, pitch_rad=math.radians(-10))),
                             CameraEffects.ideal())
    # looking 10 deg down: the horizon moves up by fy * tan(10 deg) = 195 px
    col = pitched.render(body_pose(0, 0, 0.0), []).astype(float)[:, 640]
    horizon = int(np.argmax(np.abs(np.diff(col))))
    assert abs(horizon - (CAM.intrinsics.cy_px - CAM.intrinsics.fy_px * math.tan(math.radians(10)))) < 3


def test_distortion_moves_corners_where_opencv_says():
    k = CameraIntrinsics.from_hfov(1280, 720, math.radians(60), dist=(-0.25, 0.08, 0.001, -0.0005, 0.0))
    cam = CameraInfo("wide", k, CAM.mount)
    r = CameraRenderer(cam, CameraEffects.ideal())
    T = body_pose(0.4 + 4.0 + cam.mount.x_m, 1.2, math.pi - 0.1)     # tag off-centre, where distortion bites
    image = r.render(T, [cube_object(CUBE)])
    truth = r.visible_tags(T, [cube_object(CUBE)])[0]
    # ground truth by OpenCV's own projection
    layout = cube_layout()
    T_cam_world = r.camera_pose(T).inverse()
    pts = T_cam_world.apply(CUBE.T_world_cube.apply(layout.tag_by_id[0].corners_obj))
    cv_px, _ = cv2.projectPoints(pts, np.zeros(3), np.zeros(3), k.K, k.dist_coeffs)
    assert np.abs(cv_px.reshape(4, 2) - truth).max() < 1e-6
    found = [d for d in AprilTag3Detector().detect(image) if d.tag_id == 0][0]
    assert np.abs(found.corners_px - truth).max() < 0.6
    ideal = CameraRenderer(CameraInfo("pin", CameraIntrinsics.from_hfov(1280, 720, math.radians(60)), CAM.mount),
                           CameraEffects.ideal()).visible_tags(T, [cube_object(CUBE)])[0]
    assert np.abs(ideal - truth).max() > 3.0             # distortion did move them


def test_effects_noise_low_light_and_blur():
    T = _north_of_cube(5.0)
    scene = CameraRenderer(CAM, CameraEffects.ideal()).render_scene(T, [cube_object(CUBE)])
    day = CameraRenderer(CAM, CameraEffects(), seed=1)
    night = CameraRenderer(CAM, CameraEffects.low_light(), seed=1)
    d = day.apply_effects(scene).astype(float)
    n = night.apply_effects(scene).astype(float)
    sky = (slice(50, 150), slice(100, 400))
    assert 1.0 < np.std(d[sky] - scene[sky]) < 5.0
    assert n.mean() < 0.6 * d.mean()                     # dimmer
    assert np.std(n[sky]) > 2.0 * np.std(d[sky])         # and noisier
    # motion blur: a turning boat smears vertical edges horizontally
    still = CameraRenderer(CAM, CameraEffects(exposure_s=0.02, read_noise_dn=0, shot_noise_dn2_per_dn=0,
                                              exposure_jitter=0))
    sharp = still.apply_effects(scene, 0.0).astype(float)
    smeared = still.apply_effects(scene, 1.0).astype(float)    # 1 rad/s x 20 ms x fx = 22 px
    gx = lambda im: np.abs(np.diff(im, axis=1)).max()
    assert gx(smeared) < 0.3 * gx(sharp)
    assert np.abs(np.diff(smeared, axis=0)).max() > 0.5 * np.abs(np.diff(sharp, axis=0)).max()
    # seeded: the same seed gives the same frame
    a = CameraRenderer(CAM, CameraEffects(), seed=5).render(T, [cube_object(CUBE)])
    b = CameraRenderer(CAM, CameraEffects(), seed=5).render(T, [cube_object(CUBE)])
    assert np.array_equal(a, b)


def test_rig_schedules_frames_and_stamps_autopilot_time():
    rig = CameraRig(2, [RigCamera(default_camera("front"), rate_hz=10.0),
                        RigCamera(default_camera("rear", MountPose(x_m=-0.6, z_m=-0.4, yaw_rad=math.pi)),
                                  rate_hz=5.0, phase_s=0.05)])
    truths = {2: VehicleTruth(0.0, 20.0, 0.0, math.pi, 0, 0, 0, 0, 0, 0, 0),
              3: VehicleTruth(0.0, 26.0, 0.5, 0.0, 0, 0, 0, 0, 0, 0, 0)}
    stamps = []
    for step in range(51):                               # 1 s at the 50 Hz physics rate
        t = step * 0.02
        for header, payload in rig.capture_due(t, truths, CUBE):
            frame = frame_from_packet(Packet(header, payload))
            stamps.append((frame.camera.name, frame.capture_time_boot_ms))
    assert [s for n, s in stamps if n == "front"] == [100 * k for k in range(11)]
    assert [s for n, s in stamps if n == "rear"] == [60, 260, 460, 660, 860]    # first step at or after 50 + 200 k ms
    with pytest.raises(ValueError, match="differ"):
        CameraRig(1, [RigCamera(default_camera()), RigCamera(default_camera())])


def test_render_speed_is_reported():
    """Not a pass/fail on a shared machine; prints ms/frame for a 6-boat scene."""
    truths = {i + 1: VehicleTruth(0.0, (i // 3) * 3.0, (i % 3) * 3.0, 0.3 * i, 0, 0, 0, 0, 0, 0, 0) for i in range(6)}
    objs = scene_objects(truths, CubePlacement(north_m=25.0, east_m=3.0, yaw_rad=math.pi))
    r = CameraRenderer(CAM, CameraEffects())
    T = body_pose(-0.5, 4.5, 0.0)
    r.render(T, objs)
    start = time.perf_counter()
    for _ in range(10):
        r.render(T, objs)
    ms = (time.perf_counter() - start) * 100.0
    print(f"render 1280x720, 6 boats + cube: {ms:.1f} ms/frame")
    assert ms < 200.0


def test_obstacles_are_drawn_on_the_water_under_the_boats():
    """A sandbar ahead shows as a lighter patch below the horizon; the boats over it
    are drawn as before, and a scene without obstacles renders exactly as before."""
    from hil_sim.camera.scene import obstacle_patches
    from hil_sim.obstacles import Sandbar
    truths = {2: VehicleTruth(0.0, 12.0, 0.0, math.pi, 0, 0, 0, 0, 0, 0, 0)}
    bar = Sandbar(1, ((6.0, -8.0), (9.0, -8.0), (9.0, 8.0), (6.0, 8.0)))
    r = CameraRenderer(CAM, CameraEffects.ideal())
    T = body_pose(0.0, 0.0, 0.0)
    plain = r.render_scene(T, scene_objects(truths))
    with_bar = r.render_scene(T, scene_objects(truths, patches=obstacle_patches([bar])))
    assert np.array_equal(plain, r.render_scene(T, scene_objects(truths, patches=[])))
    changed = np.argwhere(with_bar != plain)
    assert len(changed) > 1000
    rows = changed[:, 0]
    assert rows.min() > CAM.intrinsics.cy_px                # below the horizon: on the water
    assert with_bar[changed[:, 0], changed[:, 1]].astype(int).mean() > plain[changed[:, 0], changed[:, 1]].mean()
    # the boat's tags are where they were
    assert r.visible_tags(T, scene_objects(truths, patches=obstacle_patches([bar]))).keys() == \
        r.visible_tags(T, scene_objects(truths)).keys()
