"""A real camera's side: source strings, the readers (a video file, a folder of
images, a FrameRecorder folder), and the capture clock that puts a read's
monotonic time on the autopilot clock."""
from __future__ import annotations

import cv2
import numpy as np
import pytest

from onboard.perception.camera_model import default_camera
from onboard.perception.capture import (CameraOpenError, CaptureReader, CaptureSettings, FolderReader, SourceSpec,
                                        make_reader, opencv_has_gstreamer, parse_source)
from onboard.perception.capture_clock import CaptureClock
from onboard.perception.frame import Frame
from onboard.perception.sources import FrameRecorder


@pytest.mark.parametrize("text, kind, target", [
    ("v4l2:///dev/video0", "v4l2", "/dev/video0"),
    ("v4l2:/dev/v4l/by-id/usb-Arducam-video-index0", "v4l2", "/dev/v4l/by-id/usb-Arducam-video-index0"),
    ("v4l2://2", "v4l2", 2),
    ("/dev/video1", "v4l2", "/dev/video1"),
    ("gst:libcamerasrc ! video/x-raw,width=1280,height=720 ! videoconvert ! appsink", "gst",
     "libcamerasrc ! video/x-raw,width=1280,height=720 ! videoconvert ! appsink"),
    ("rtsp://10.0.0.5:8554/front", "url", "rtsp://10.0.0.5:8554/front"),
    ("https://cam.local/stream.mjpg", "url", "https://cam.local/stream.mjpg"),
    ("file:runs/front.mkv", "file", "runs/front.mkv"),
    ("file:///data/photos", "file", "/data/photos"),
])
def test_source_strings(text, kind, target):
    spec = parse_source(text)
    assert (spec.kind, spec.target) == (kind, target)


@pytest.mark.parametrize("text, expected", [
    ("/dev/ttyACM0", "expected a camera source"),
    ("camera0", "expected a camera source"),
    ("gst:videotestsrc ! videoconvert", "must end in appsink"),
    ("v4l2:video0", "expected v4l2:///dev/videoN"),
    ("", "expected a camera source"),
])
def test_bad_source_strings_name_the_forms(text, expected):
    with pytest.raises(ValueError, match=expected) as info:
        parse_source(text)
    if expected == "expected a camera source":
        assert "file:PATH" in str(info.value) and "gst:PIPELINE" in str(info.value)


def test_bare_path_only_where_allowed(tmp_path):
    assert parse_source(str(tmp_path), allow_bare_path=True) == SourceSpec("file", str(tmp_path), str(tmp_path))
    with pytest.raises(ValueError):
        parse_source(str(tmp_path))


def test_video_file_frames_and_their_times(tmp_path):
    path = tmp_path / "clip.mkv"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 5.0, (320, 240), False)
    images = [np.full((240, 320), 30 * k, np.uint8) for k in range(4)]
    for img in images:
        writer.write(img)
    writer.release()
    reader = make_reader(parse_source(f"file:{path}"))
    assert isinstance(reader, CaptureReader) and not reader.live
    reader.open()
    frames = []
    while (raw := reader.read()) is not None:
        frames.append(raw)
    reader.close()
    assert [f.media_ms for f in frames] == [0, 200, 400, 600]
    assert all(np.array_equal(f.image, img) for f, img in zip(frames, images))      # lossless, grey


def test_folder_of_images_in_name_order(tmp_path):
    for k in (10, 2, 1):
        cv2.imwrite(str(tmp_path / f"shot{k}.jpg"), np.full((60, 80, 3), 20 * k, np.uint8))
    (tmp_path / "notes.txt").write_text("not an image")
    (tmp_path / "shot3.png").write_bytes(b"broken")
    reader = FolderReader(tmp_path, rate_hz=4.0)
    reader.open()
    assert len(reader) == 4
    got = []
    while True:
        try:
            raw = reader.read()
        except Exception as exc:          # the broken one: a FrameError, the reader goes on
            got.append(type(exc).__name__)
            continue
        if raw is None:
            break
        got.append((raw.name, raw.media_ms, raw.image.shape))
    assert got == [("shot1.jpg", 0, (60, 80)), ("shot2.jpg", 250, (60, 80)), "FrameError",
                   ("shot10.jpg", 750, (60, 80))]


def test_recording_folder_gives_its_times_and_cameras(tmp_path):
    rec = FrameRecorder(tmp_path / "rec")
    front, rear = default_camera("front"), default_camera("rear")
    for k in range(3):
        rec.record(Frame(np.full((720, 1280), k, np.uint8), 1000 + 100 * k, front))
        rec.record(Frame(np.full((720, 1280), k, np.uint8), 1050 + 100 * k, rear))
    rec.close()
    reader = FolderReader(tmp_path / "rec", camera_name="rear")
    reader.open()
    frames = [reader.read() for _ in range(3)]
    assert reader.read() is None
    assert [f.media_ms for f in frames] == [1050, 1150, 1250] and all(f.camera == rear for f in frames)
    with pytest.raises(CameraOpenError, match="holds cameras front, rear"):
        FolderReader(tmp_path / "rec", camera_name="port").open()


def test_sources_that_cannot_open_say_why(tmp_path):
    with pytest.raises(CameraOpenError, match="no such file"):
        make_reader(parse_source(f"file:{tmp_path / 'none.mkv'}")).open()
    with pytest.raises(CameraOpenError, match="no images"):
        make_reader(parse_source(f"file:{tmp_path}")).open()
    with pytest.raises(CameraOpenError, match="V4L2 device /dev/video99"):
        make_reader(parse_source("v4l2:///dev/video99"), CaptureSettings(640, 480, 30, "MJPG")).open()
    if not opencv_has_gstreamer():
        with pytest.raises(CameraOpenError, match="built without GStreamer.*python3-opencv"):
            make_reader(parse_source("gst:videotestsrc ! videoconvert ! appsink")).open()


def test_capture_clock_takes_the_least_delayed_sample():
    clock = CaptureClock(window_s=10.0)
    assert clock.autopilot_ms(5000.0) is None
    offset = 123456.0
    rng = np.random.default_rng(1)
    for k in range(200):                     # 20 Hz telemetry, 2-40 ms of delay, one 1 ms
        ap = 100 + 50 * k
        delay = 1.0 if k == 120 else float(rng.uniform(2.0, 40.0))
        clock.observe(ap + offset + delay, ap)
    assert clock.offset_ms == pytest.approx(offset + 1.0)
    assert clock.autopilot_ms(offset + 7000.0) == 6999
    assert 10.0 < clock.spread_ms < 30.0
    for k in range(200, 460):                # 13 s later the 1 ms sample has left the window
        ap = 100 + 50 * k
        clock.observe(ap + offset + 2.5, ap)
    assert clock.offset_ms == pytest.approx(offset + 2.5)
    clock.reset()
    assert clock.offset_ms is None


def test_capture_clock_follows_a_drifting_crystal():
    clock = CaptureClock(window_s=10.0)
    for k in range(2400):                     # 20 ppm fast for 2 minutes, 3 ms delay
        ap = 50.0 * k
        clock.observe(ap * (1 + 20e-6) + 777.0 + 3.0, ap)
    true_offset_now = 50.0 * 2399 * 20e-6 + 777.0
    assert abs(clock.offset_ms - (true_offset_now + 3.0)) < 0.3



def test_camera_check_for_preflight(tmp_path):
    from onboard.config import config_from_mapping
    from onboard.perception.calibration import save_calibration
    from onboard.perception.camera_check import check_cameras
    from onboard.perception.camera_model import CameraIntrinsics
    for k in range(6):
        cv2.imwrite(str(tmp_path / f"{k}.png"), np.full((48, 64), 10 * k, np.uint8))
    save_calibration(tmp_path / "good.yaml", CameraIntrinsics.from_hfov(64, 48, 1.0))
    save_calibration(tmp_path / "other.yaml", CameraIntrinsics.from_hfov(640, 480, 1.0))
    cameras = [{"name": "good", "source": "file:.", "calibration": "good.yaml", "rate_hz": 10},
               {"name": "wrong", "source": "file:.", "calibration": "other.yaml"},
               {"name": "gone", "source": "v4l2:///dev/video99", "calibration": "good.yaml", "rate_hz": 30}]
    cfg = config_from_mapping({"boat_id": 1, "mission": {"type": "dock", "standoff_cube_m": [5, 0],
                                                         "cube": {"north_m": 0, "east_m": 0}},
                               "cameras": cameras}, str(tmp_path / "boat.yaml"))
    good, wrong, gone = check_cameras(cfg.cameras, seconds=1.0)
    assert good.ok and good.frames == 6 and good.line().startswith("camera good: ok: 6 frames")
    assert not wrong.ok and "calibrated for 640x480" in wrong.problem
    assert not gone.ok and gone.frames == 0 and "V4L2 device /dev/video99" in gone.line()
