"""Both detectors report corners in our convention (TL, TR, BR, BL of the upright
official tag, OpenCV pixel centres), checked against the renderer's true
corners: pupil-apriltags needs its order reversed and -0.5 px, ArUco a roll by 2
(onboard/perception/detector.py). The raw outputs are checked too, so a library
change that alters its convention fails here rather than silently in the field."""
from __future__ import annotations

import numpy as np
import pytest

from onboard.perception.detector import AprilTag3Detector, ArucoTagDetector, DetectorConfig, make_detector
from vision_helpers import cube_scene, pose_looking_at_tag0, renderer

POSES = [(3.0, 0.0, 0.0), (4.0, 30.0, 5.0), (6.0, -35.0, -8.0), (9.0, 15.0, 12.0), (12.0, 40.0, 0.0)]


def _scenes():
    r = renderer()
    out = []
    for range_m, view, aim in POSES:
        T = pose_looking_at_tag0(range_m, view, aim)
        out.append((r.render(T, cube_scene()), r.visible_tags(T, cube_scene())))
    return out


SCENES = _scenes()


@pytest.mark.parametrize("kind", ["apriltag3", "aruco"])
def test_detected_corners_match_rendered_truth(kind):
    detector = make_detector(DetectorConfig(kind=kind))
    matched = 0
    for image, truth in SCENES:
        for det in detector.detect(image):
            assert det.tag_id in truth, f"{kind} reported tag {det.tag_id}, not in the scene"
            err = np.abs(det.corners_px - truth[det.tag_id]).max()
            assert err < 0.5, f"{kind} tag {det.tag_id}: corner error {err:.3f} px"
            matched += 1
    assert matched >= len(SCENES)


def test_raw_apriltag_convention_is_reversed_and_half_pixel_shifted():
    detector = AprilTag3Detector()
    offsets = []
    for image, truth in SCENES:
        for raw in detector._detector.detect(image):
            ours = truth[raw.tag_id]
            # raw corner 0 is our BL (index 3), going the other way round
            offsets.append(np.asarray(raw.corners)[::-1] - ours)
    mean = np.concatenate(offsets).mean(axis=0)
    assert np.allclose(mean, [0.5, 0.5], atol=0.12), f"mean raw - true = {mean}"


def test_raw_aruco_starts_at_official_bottom_right():
    detector = ArucoTagDetector()
    for image, truth in SCENES:
        corners, ids, _ = detector._detector.detectMarkers(image)
        for c, tag_id in zip(corners, ids.ravel()):
            raw = c.reshape(4, 2)
            assert np.abs(raw[0] - truth[int(tag_id)][2]).max() < 0.5     # raw first = our BR


def test_detectors_agree_with_each_other():
    a, b = AprilTag3Detector(), ArucoTagDetector()
    for image, _ in SCENES:
        da = {d.tag_id: d.corners_px for d in a.detect(image)}
        db = {d.tag_id: d.corners_px for d in b.detect(image)}
        for tag_id in set(da) & set(db):
            assert np.abs(da[tag_id] - db[tag_id]).max() < 0.6
