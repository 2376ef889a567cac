"""Calibration files people have: OpenCV FileStorage (YAML as OpenCV's sample
writes it, XML) and ROS camera_info YAML; what we write reads back; every bad
file is one line naming the file and the problem, also through the boat config."""
from __future__ import annotations

import pytest

from onboard.config import ConfigError, config_from_mapping
from onboard.perception.calibration import (CalibrationError, load_calibration, ros_camera_info_yaml,
                                            save_calibration)
from onboard.perception.camera_model import CameraIntrinsics

K5 = CameraIntrinsics(1280, 720, 1002.5, 1003.25, 641.5, 358.75, (-0.31, 0.12, 0.0011, -0.0007, -0.021))

# As OpenCV's calibration sample (samples/cpp/calibration.cpp) writes it, 1.0 header style.
OPENCV_SAMPLE = """%YAML:1.0
---
calibration_time: "Thu 12 Oct 2023 10:00:00"
nr_of_frames: 14
image_width: 640
image_height: 480
board_width: 9
board_height: 6
square_size: 2.5000000372529030e-02
flags: 0
camera_matrix: !!opencv-matrix
   rows: 3
   cols: 3
   dt: d
   data: [ 5.3590117051173883e+02, 0., 3.4227429926016583e+02, 0.,
       5.3596151109942071e+02, 2.3557531560552048e+02, 0., 0., 1. ]
distortion_coefficients: !!opencv-matrix
   rows: 5
   cols: 1
   dt: d
   data: [ -2.6643160989580222e-01, -3.8505305722612772e-02,
       1.7844280073183410e-03, -2.7702634059870549e-04,
       2.3850218962079497e-01 ]
avg_reprojection_error: 3.9259109564815912e-01
"""

# As ROS camera_calibration writes it (ost.yaml).
ROS_INFO = """image_width: 640
image_height: 480
camera_name: narrow_stereo
camera_matrix:
  rows: 3
  cols: 3
  data: [535.9, 0.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]
distortion_model: plumb_bob
distortion_coefficients:
  rows: 1
  cols: 5
  data: [-0.2664, -0.0385, 0.00178, -0.000277, 0.2385]
rectification_matrix:
  rows: 3
  cols: 3
  data: [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
projection_matrix:
  rows: 3
  cols: 4
  data: [535.9, 0.0, 342.3, 0.0, 0.0, 536.0, 235.6, 0.0, 0.0, 0.0, 1.0, 0.0]
"""


def test_opencv_sample_file_is_read(tmp_path):
    path = tmp_path / "out_camera_data.yml"
    path.write_text(OPENCV_SAMPLE)
    k = load_calibration(path)
    assert (k.width_px, k.height_px) == (640, 480)
    assert k.fx_px == pytest.approx(535.90117051173883) and k.cy_px == pytest.approx(235.57531560552048)
    assert k.dist == pytest.approx((-0.26643160989580222, -0.038505305722612772, 0.0017844280073183410,
                                    -0.00027702634059870549, 0.23850218962079497))


def test_ros_camera_info_is_read(tmp_path):
    path = tmp_path / "ost.yaml"
    path.write_text(ROS_INFO)
    k = load_calibration(path)
    assert (k.width_px, k.height_px, k.fx_px, k.fy_px, k.cx_px, k.cy_px) == (640, 480, 535.9, 536.0, 342.3, 235.6)
    assert k.dist == (-0.2664, -0.0385, 0.00178, -0.000277, 0.2385)


@pytest.mark.parametrize("name", ["front.yaml", "front.xml"])
def test_what_we_write_reads_back_exactly(tmp_path, name):
    save_calibration(tmp_path / name, K5, reprojection_error_px=0.31, frames=12, board="chessboard 9x6")
    assert load_calibration(tmp_path / name) == K5
    ros = tmp_path / "ros.yaml"
    ros.write_text(ros_camera_info_yaml(K5))
    assert load_calibration(ros) == K5


def test_eight_coefficients_and_trailing_zeros(tmp_path):
    k8 = CameraIntrinsics(800, 600, 700.0, 700.0, 399.5, 299.5, (0.1, 0.01, 0.0, 0.0, 0.001, 0.2, 0.02, 0.002))
    save_calibration(tmp_path / "k8.yaml", k8)
    assert load_calibration(tmp_path / "k8.yaml") == k8
    none = CameraIntrinsics(800, 600, 700.0, 700.0, 399.5, 299.5)
    save_calibration(tmp_path / "none.yaml", none)            # written as five zeros, read as no distortion
    assert load_calibration(tmp_path / "none.yaml") == none


@pytest.mark.parametrize("text, expected", [
    ("%YAML:1.0\n---\nimage_width: 640\n", "no camera_matrix, image_height"),
    (ROS_INFO.replace("plumb_bob", "equidistant"), "'equidistant' is not supported"),
    (ROS_INFO.replace("data: [535.9, 0.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]",
                      "data: [535.9, 0.0, 342.3, 0.0, 536.0, 235.6]"), "camera_matrix.data must hold 9 numbers"),
    (ROS_INFO.replace("data: [535.9, 0.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]",
                      "data: [535.9, 3.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]"), "skew"),
    (ROS_INFO.replace("data: [535.9, 0.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]",
                      "data: [-535.9, 0.0, 342.3, 0.0, 536.0, 235.6, 0.0, 0.0, 1.0]"), "focal lengths must be > 0"),
    ("image_width: 640\nimage_height: 480\n", "neither an OpenCV calibration file nor a ROS camera_info"),
    ("camera_matrix: [1, 2\n", "not valid YAML"),
    ("%YAML:1.0\n---\ncamera_matrix: !!opencv-matrix\n  rows: [\n", "not an OpenCV FileStorage file"),
])
def test_bad_files_are_one_line_errors(tmp_path, text, expected):
    path = tmp_path / "cal.yaml"
    path.write_text(text)
    with pytest.raises(CalibrationError) as info:
        load_calibration(path)
    message = str(info.value)
    assert expected in message and str(path) in message and "\n" not in message


def test_a_key_given_twice_is_refused_with_its_line_and_column(tmp_path):
    # plain YAML would keep the second camera_matrix silently; this one's focal
    # lengths are a tenth of the first's
    second = "camera_matrix:\n  rows: 3\n  cols: 3\n  data: [53.6, 0.0, 342.3, 0.0, 53.6, 235.6, 0.0, 0.0, 1.0]\n"
    path = tmp_path / "cal.yaml"
    path.write_text(ROS_INFO + second)
    with pytest.raises(CalibrationError) as info:
        load_calibration(path)
    line = ROS_INFO.count("\n") + 1
    assert str(info.value) == f"{path}: line {line}, column 1: not valid YAML (key 'camera_matrix' is given twice)"


def test_a_calibration_file_that_is_not_utf8_is_one_line(tmp_path):
    path = tmp_path / "cal.yaml"
    path.write_bytes(ROS_INFO.replace("narrow_stereo", "caméra").encode("latin-1"))
    with pytest.raises(CalibrationError) as info:
        load_calibration(path)
    message = str(info.value)
    assert message.startswith(f"{path}: not UTF-8 text") and "calibration file" in message and "\n" not in message


def test_missing_and_folder(tmp_path):
    with pytest.raises(CalibrationError, match="no such calibration file"):
        load_calibration(tmp_path / "nothing.yaml")
    with pytest.raises(CalibrationError, match="is a folder"):
        load_calibration(tmp_path)


def _boat(tmp_path, **camera):
    entry = {"name": "front", "source": "v4l2:///dev/video0"}
    entry.update(camera)
    return {"boat_id": 1, "mission": {"type": "dock", "standoff_cube_m": [5, 0],
                                      "cube": {"north_m": 0, "east_m": 0}},
            "cameras": [entry]}


def test_boat_config_needs_a_good_calibration(tmp_path):
    src = str(tmp_path / "boat.yaml")
    with pytest.raises(ConfigError, match=r"cameras\[0\]\.calibration: missing \(required\)"):
        config_from_mapping(_boat(tmp_path), src)
    with pytest.raises(ConfigError, match=r"cameras\[0\]\.calibration: .*no such calibration file"):
        config_from_mapping(_boat(tmp_path, calibration="front.yaml"), src)
    save_calibration(tmp_path / "front.yaml", K5)
    with pytest.raises(ConfigError, match=r"is for 1280x720, but this camera is set to 640x480"):
        config_from_mapping(_boat(tmp_path, calibration="front.yaml", width_px=640, height_px=480), src)
    cfg = config_from_mapping(_boat(tmp_path, calibration="front.yaml", mount={"yaw_deg": 90, "x_m": 0.2}), src)
    camera = cfg.cameras[0]
    assert camera.camera.intrinsics == K5 and camera.calibration_file == str(tmp_path / "front.yaml")
    assert camera.settings.width_px == 1280          # a V4L2 device is asked for the calibrated size
    assert camera.camera.mount.yaw_rad == pytest.approx(1.5707963267948966) and camera.camera.mount.x_m == 0.2
