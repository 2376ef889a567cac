"""`scarab vision run` on real photographs of tag36h11 tags (the AprilTag
library's own test images, tests/harness/apriltag_photos.py): it finds every tag
the library's own detector finds in them, with every corner within 1 px, and
writes the per-frame log, the summary and annotated images.

The library accepts a decode with up to 2 corrected bits; the boat accepts 1
(`vision.detector.max_hamming`, fewer false tags), so at the boat's settings the
comparison is with the library's decodes of at most 1 corrected bit, and with
`max_hamming: 2` with all of them (one of the 46 tags here needs 2)."""
from __future__ import annotations

import json
import subprocess
import sys

import cv2
import numpy as np
import pytest
import yaml

from apriltag_photos import IMAGES, HOW_TO_GET, PhotosUnavailable, photos_dir, reference_detections
from onboard.perception.detector import AprilTag3Detector, DetectorConfig

pytestmark = pytest.mark.timeout(240)


@pytest.fixture(scope="module")
def photos():
    try:
        return photos_dir()
    except PhotosUnavailable as exc:
        pytest.fail(f"real AprilTag photographs not available: {exc}")


def _vision_run(photos, out, *extra):
    result = subprocess.run([sys.executable, "-m", "onboard.cli", "vision", "run", "--source", str(photos),
                             "--out", str(out), *extra], capture_output=True, text=True, timeout=180)
    assert result.returncode == 0, result.stdout + result.stderr
    frames = [json.loads(line) for line in (out / "vision.jsonl").read_text().splitlines()]
    return result, frames, json.loads((out / "summary.json").read_text())


def _config(tmp_path, **detector) -> str:
    path = tmp_path / f"vision-{len(list(tmp_path.glob('vision-*.yaml')))}.yaml"
    path.write_text(yaml.safe_dump({"vision": {"detector": detector}}))
    return str(path)


def _library_detections(photos, name, refine_edges: bool, max_hamming: int = 2):
    """The library (pupil-apriltags' AprilTag 3) on the same grey image, with its own
    thresholds and decoding limits; our detector's quad_decimate (1). Its raw corners
    in our convention: reversed order, pixel centres at integers."""
    image = cv2.cvtColor(cv2.imread(str(photos / f"{name}.jpg")), cv2.COLOR_BGR2GRAY)
    library = AprilTag3Detector(DetectorConfig(refine_edges=refine_edges, noise_contrast_factor=0.0,
                                               max_hamming=2, min_decision_margin=0.0))
    try:
        raw = library._detector.detect(image)
        return [(int(r.tag_id), np.asarray(r.corners, float)[::-1] - 0.5) for r in raw if r.hamming <= max_hamming]
    finally:
        library.close()


def _match(ours: list[dict], theirs: list[tuple[int, np.ndarray]]) -> tuple[list, float]:
    """Each of theirs -> ours with the same id and centre within 2 px; the worst corner error."""
    missing, worst = [], 0.0
    for tag_id, corners in theirs:
        best = None
        for d in ours:
            c = np.asarray(d["corners_px"])
            gap = np.linalg.norm(c.mean(axis=0) - corners.mean(axis=0))
            if d["tag_id"] == tag_id and gap < 2.0 and (best is None or gap < best[0]):
                best = (gap, c)
        if best is None:
            missing.append((tag_id, corners.mean(axis=0).round(1).tolist()))
        else:
            worst = max(worst, float(np.abs(best[1] - corners).max()))
    return missing, worst


@pytest.mark.parametrize("max_hamming", [1, 2])
def test_vision_run_finds_what_the_library_finds_in_photographs(photos, tmp_path, max_hamming):
    extra = () if max_hamming == 1 else ("--config", _config(tmp_path, max_hamming=2))
    result, frames, summary = _vision_run(photos, tmp_path / "run", *extra)
    assert "no calibration: assumed a pinhole camera of 60 deg" in result.stdout
    assert [f["name"] for f in frames] == [f"{n}.jpg" for n in IMAGES]
    total = library_total = 0
    for frame in frames:
        theirs = _library_detections(photos, frame["name"][:-4], refine_edges=True, max_hamming=max_hamming)
        missing, worst = _match(frame["detections"], theirs)
        assert not missing, f"{frame['name']}: the library found tags we did not: {missing}"
        assert worst < 1.0, f"{frame['name']}: a corner {worst:.2f} px from the library's"
        assert len(theirs) >= 10
        total += len(frame["detections"])
        library_total += len(theirs)
    assert library_total == (45 if max_hamming == 1 else 46)
    assert summary["frames"] == 3 and summary["frames_with_detections"] == 3 and summary["detections"] == total
    assert summary["detection_rate"] == 1.0 and summary["ms_per_frame_median"] > 0
    assert summary["assumed_camera"] and summary["cube_fixes"] == 3      # tag 0 is a cube id
    assert len(summary["annotated"]) == 3
    for name in summary["annotated"]:
        image = cv2.imread(str(tmp_path / "run" / name))
        assert image is not None and image.shape == (533, 799, 3)
        assert (image[:, :, 0] != image[:, :, 1]).any()                  # drawn over in colour


def test_vision_run_against_the_library_test_references(photos, tmp_path):
    """The .txt beside each photograph is what the library's own regression test
    expects (AprilTag 3.4.5, refine_edges off). With the same setting, every tag
    the installed library version also finds is found, within 1 px."""
    config = _config(tmp_path, refine_edges=False, max_hamming=2)
    _, frames, _ = _vision_run(photos, tmp_path / "run", "--config", config)
    found = expected = 0
    for frame in frames:
        name = frame["name"][:-4]
        references = [(tag_id, c[::-1] - 0.5) for tag_id, c in reference_detections(photos, name)]
        library = _library_detections(photos, name, refine_edges=False)
        in_library = [r for r in references if not _match([{"tag_id": t, "corners_px": c.tolist()}
                                                           for t, c in library], [r])[0]]
        missing, worst = _match(frame["detections"], in_library)
        assert not missing and worst < 1.0, (name, missing, worst)
        found += len(references) - len(_match(frame["detections"], references)[0])
        expected += len(references)
    assert expected == 47 and found >= 46


def test_photographs_name_what_to_install_when_missing(tmp_path, monkeypatch):
    monkeypatch.setenv("SCARAB_TEST_CACHE", str(tmp_path))
    with pytest.raises(PhotosUnavailable) as info:
        photos_dir(fetch=False)
    assert "apriltag-python==3.4.5" in str(info.value) and str(info.value).endswith(HOW_TO_GET.split("; ")[-1])
