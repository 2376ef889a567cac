"""`scarab boat` with file cameras, as real processes against the simulator's
emulated autopilot (for its clock and attitude), against the simulator's own
camera path on the same frames.

The scene (tests/data/dock-still.yaml) is calm water with boat 1's autopilot
refusing to arm, so nothing moves and two runs of the simulator give the same
telemetry: run A is the simulator's camera path (frames over the perception
stream, recorded by a second client), run B the same frames as video files
(lossless FFV1, one per camera) played by the autopilot's clock through the
`cameras:` section, with their calibrations as an OpenCV FileStorage file and
a ROS camera_info file. The cube fixes of the frames both runs processed must
agree (same method, same range within the detector's noise), and so must the
neighbour records (boat 2 is in the port camera's view). Then a folder of real
photographs (tests/harness/apriltag_photos.py) through `scarab boat` against
the same frames through the simulator path's code, in this process.
"""
from __future__ import annotations

import math
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from pymavlink import mavutil

from apriltag_photos import PhotosUnavailable, photos_dir
from boat_harness import HERE, PYTHON, REPO, Proc, read_log, start_boat
from onboard.localisation import VisionFrontEnd
from onboard.perception.calibration import ros_camera_info_yaml, save_calibration
from onboard.perception.camera_model import CameraInfo, CameraIntrinsics, MountPose
from onboard.perception.capture import load_playback_index
from onboard.perception.frame import Frame, frame_to_packet_parts
from onboard.perception.vision import VisionConfig
from onboard.perception.wire import Packet

pytestmark = pytest.mark.timeout(240)
SCENARIO = REPO / "tests" / "data" / "dock-still.yaml"
PORT_BASE = 24710
SIM_SECONDS = 5.0
DOCK = {"type": "dock", "standoff_cube_m": [5.0, 0.0], "cube": {"north_m": 0.0, "east_m": 0.0, "heading_deg": 180.0}}


def _start_sim(out: Path) -> Proc:
    sim = Proc([PYTHON, "-m", "onboard.cli", "sim", str(SCENARIO), "--speed", "1", "--duration", str(SIM_SECONDS),
                "--port-base", str(PORT_BASE), "--quiet", "--wait-for-boats", "--out", str(out)])
    sim.wait_for("boat 2 autopilot listening", 30)
    return sim


def _announce_boat_2() -> None:
    """Boat 2 has no process; one heartbeat lets the simulator's start (which waits
    for every boat) go ahead. Its autopilot then stays disarmed."""
    link = mavutil.mavlink_connection(f"udpout:127.0.0.1:{PORT_BASE + 10}", source_system=2, source_component=191)
    link.mav.heartbeat_send(mavutil.mavlink.MAV_TYPE_ONBOARD_CONTROLLER, mavutil.mavlink.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    link.close()


def _boat_config(tmp: Path, name: str, **extra) -> Path:
    cfg = {"boat_id": 1, "autopilot": {"url": f"udpout:127.0.0.1:{PORT_BASE}", "heartbeat_timeout_s": 2.0},
           "mission": DOCK, "log": {"path": str(tmp / f"{name}.jsonl")}}
    cfg.update(extra)
    path = tmp / f"{name}.yaml"
    path.write_text(yaml.safe_dump(cfg, sort_keys=False))
    return path


def _run(tmp: Path, name: str, config: Path, recorder_out: Path | None = None) -> list[dict]:
    sim = _start_sim(tmp / f"sim-{name}")
    recorder = None
    try:
        if recorder_out is not None:
            recorder = Proc([PYTHON, str(HERE / "frame_recorder.py"), "--port", str(PORT_BASE + 1),
                             "--out", str(recorder_out)])
            recorder.wait_for("connected", 30)
        _announce_boat_2()
        boat = start_boat(config)
        try:
            sim.wait_for("scarab sim: duration", 60)
        finally:
            assert boat.stop() == 0, boat.stderr
    finally:
        sim.stop()
        if recorder is not None:
            recorder.stop()
    return read_log(Path(yaml.safe_load(config.read_text())["log"]["path"]))


def _fixes(log: list[dict]) -> dict[tuple[float, str], list]:
    return {(f[0], f[2]): f for t in log if t.get("type") == "tick" for f in t["cube_fixes"]}


def _shutdown(log: list[dict]) -> dict:
    return [r for r in log if r.get("event") == "shutdown"][-1]


def _mount_degrees(m: MountPose) -> dict:
    return {"x_m": m.x_m, "y_m": m.y_m, "z_m": m.z_m, "yaw_deg": math.degrees(m.yaw_rad),
            "pitch_deg": math.degrees(m.pitch_rad), "roll_deg": math.degrees(m.roll_rad)}


def _videos_from_recording(recording: Path, out: Path) -> list[dict]:
    """One lossless video per camera of the recording, its calibration file, and
    its `cameras:` entry, played by the autopilot's clock from its first frame."""
    cameras, frames = load_playback_index(recording)
    entries = []
    for i, (name, camera) in enumerate(sorted(cameras.items())):
        mine = [f for f in frames if f["camera"] == name]
        times = [f["time_boot_ms"] for f in mine]
        period = times[1] - times[0]
        assert all(b - a == period for a, b in zip(times, times[1:])), f"{name}: frames missing from the recording"
        k = camera.intrinsics
        video = out / f"{name}.mkv"
        writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"FFV1"), 1000.0 / period,
                                 (k.width_px, k.height_px), False)
        for f in mine:
            writer.write(cv2.imread(str(recording / f["file"]), cv2.IMREAD_GRAYSCALE))
        writer.release()
        if i % 2 == 0:
            calibration = f"{name}.yaml"
            save_calibration(out / calibration, k)
        else:
            calibration = f"{name}-camera_info.yaml"
            (out / calibration).write_text(ros_camera_info_yaml(k, name))
        entries.append({"name": name, "source": f"file:{video.name}", "calibration": calibration,
                        "playback": "clock", "start_ms": times[0], "mount": _mount_degrees(camera.mount)})
    return entries


def test_boat_with_video_cameras_matches_the_simulator_camera_path(tmp_path):
    recording = tmp_path / "recorded"
    a = _run(tmp_path, "stream", _boat_config(tmp_path, "stream", perception={"url": f"tcp:127.0.0.1:{PORT_BASE + 1}"}),
             recorder_out=recording)
    videos = tmp_path / "videos"
    videos.mkdir()
    cameras = _videos_from_recording(recording, videos)
    config = _boat_config(videos, "files", cameras=cameras)
    b = _run(tmp_path, "files", config)

    fixes_a, fixes_b = _fixes(a), _fixes(b)
    common = sorted(set(fixes_a) & set(fixes_b))
    # Every frame the file cameras' detector finished gives the fix the simulator's path
    # gave for it; frames the detector could not keep up with are dropped and counted
    # (below), never late: on a loaded machine there are more of them.
    assert len(fixes_a) > 25 and len(common) >= len(fixes_b) - 2, (len(fixes_a), len(fixes_b), len(common))
    assert len(fixes_b) >= 0.5 * len(fixes_a), (len(fixes_a), len(fixes_b))
    for key in common:
        fa, fb = fixes_a[key], fixes_b[key]
        assert fa[1] == fb[1], (key, fa, fb)                          # method
        assert abs(fa[3] - fb[3]) <= 0.005 * fa[3], (key, fa, fb)     # range
    end_a = [t for t in a if t.get("type") == "tick"][-1]
    end_b = [t for t in b if t.get("type") == "tick"][-1]
    assert math.hypot(end_a["est_north_m"] - end_b["est_north_m"], end_a["est_east_m"] - end_b["est_east_m"]) < 0.05

    sa, sb = _shutdown(a), _shutdown(b)
    assert sa["neighbour_records_from_frames"] > 10
    assert sb["neighbour_records_from_frames"] >= 0.5 * sa["neighbour_records_from_frames"]
    # the last frames may still wait for an autopilot time the simulator stopped short of,
    # or for the detector, when the process stops
    recorded = len(load_playback_index(recording)[1])
    assert recorded - 2 <= sb["camera_frames"] <= recorded
    assert sb["camera_frames"] - 2 <= sb["camera_dropped_frames"] + sb["camera_detected_frames"] <= sb["camera_frames"]
    assert set(sb["cameras"]) == {"front", "port"} and sb["camera_clock_offset_ms"] is not None
    events = {r["event"] for r in b if r.get("type") == "event"}
    assert {"camera_open", "camera_ended"} <= events
    ticks = [t for t in b if t.get("type") == "tick"]
    assert ticks and all(t["perception"] in ("connected", "down") for t in ticks)


def test_boat_with_a_folder_of_real_photographs_matches_the_simulator_path(tmp_path):
    try:
        photos = photos_dir()
    except PhotosUnavailable as exc:
        pytest.fail(f"real AprilTag photographs not available: {exc}")
    intrinsics = CameraIntrinsics.from_hfov(799, 533, math.radians(60.0))
    (tmp_path / "photo-camera_info.yaml").write_text(ros_camera_info_yaml(intrinsics, "photo"))
    mount = {"x_m": 0.55, "y_m": 0.0, "z_m": -0.4}
    start_ms = 1000
    camera = {"name": "photo", "source": f"file:{photos}", "calibration": "photo-camera_info.yaml",
              "rate_hz": 2.0, "playback": "clock", "start_ms": start_ms, "mount": mount}
    log = _run(tmp_path, "photos", _boat_config(tmp_path, "photos", cameras=[camera]))
    fixes = _fixes(log)
    ticks = [t for t in log if t.get("type") == "tick"]
    assert _shutdown(log)["camera_frames"] == 3 and len(fixes) == 3, fixes

    # the same images as `frame` packets through the simulator path's code, with the
    # attitude the boat had (at rest: the heading it logged, level)
    heading = ticks[-1]["heading_rad"]
    front = VisionFrontEnd(VisionConfig(), own_boat_id=1)
    for t in range(0, 4000, 100):
        front.add_attitude(t, 0.0, 0.0, heading)
    info = CameraInfo("photo", intrinsics, MountPose(**mount))
    names = sorted(p.name for p in photos.glob("*.jpg"))
    try:
        for k, name in enumerate(names):
            image = cv2.cvtColor(cv2.imread(str(photos / name)), cv2.COLOR_BGR2GRAY)
            packet = Packet(*frame_to_packet_parts(Frame(image, start_ms + 500 * k, info)))
            ref = front.process_packet(packet, 0).cube_fix
            got = fixes[(round((start_ms + 500 * k) / 1000.0, 3), "photo")]
            assert ref is not None and got[1] == ref.method, (name, got, ref)
            assert abs(got[3] - ref.range_m) <= 0.005 * ref.range_m, (name, got, ref.range_m)
    finally:
        front.close()
    assert np.isfinite([f[3] for f in fixes.values()]).all()
