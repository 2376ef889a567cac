"""`camera` fidelity over the wire: `scarab sim` renders each boat's camera and
sends the frames on the boat's perception stream (TCP, autopilot port + 1);
the real detector finds the docking cube's tag in them."""
import socket
import subprocess
import sys
import time

import pytest
import yaml

from hil_sim.camera.rig_config import CameraRigError, camera_rig_spec, cube_placement
from onboard.perception.detector import DetectorConfig, make_detector
from onboard.perception.frame import frame_from_packet
from onboard.perception.wire import PacketDecoder

SCENARIO = {
    "name": "camera-stream",
    "duration_s": 30,
    "cube": {"north_m": 0.0, "east_m": 0.0, "heading_deg": 180.0},
    "boats": [{"id": 1, "gps": False, "start": {"north_m": -12.0, "east_m": 0.0, "heading_deg": 0.0}}],
    "sensing": {"fidelity": "camera", "frame_latency_s": 0.0,
                "cameras": [{"name": "front", "yaw_deg": 0, "rate_hz": 10}]},
}


def test_frames_reach_the_boat_and_show_the_cube(tmp_path):
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(SCENARIO))
    sim = subprocess.Popen([sys.executable, "-m", "onboard.cli", "sim", str(path), "--speed", "2",
                            "--port-base", "18950", "--quiet"], stdout=subprocess.PIPE, text=True)
    try:
        assert "listening" in sim.stdout.readline() + sim.stdout.readline()
        deadline = time.monotonic() + 20
        while True:
            try:
                client = socket.create_connection(("127.0.0.1", 18951), timeout=2)
                break
            except OSError:
                assert time.monotonic() < deadline, "no perception stream"
                time.sleep(0.1)
        decoder = PacketDecoder()
        frames = []
        while len(frames) < 3 and time.monotonic() < deadline:
            for packet in decoder.feed(client.recv(1 << 20)):
                frames.append(frame_from_packet(packet))
        client.close()
    finally:
        sim.terminate()
        sim.wait(timeout=10)
    assert len(frames) == 3
    assert frames[0].image.shape == (720, 1280)
    stamps = [f.capture_time_boot_ms for f in frames]
    assert all(b - a == 100 for a, b in zip(stamps, stamps[1:])), stamps
    detector = make_detector(DetectorConfig())
    try:
        seen = [d.tag_id for d in detector.detect(frames[-1].image)]
    finally:
        detector.close() if hasattr(detector, "close") else None
    assert 0 in seen           # tag 0 on the cube's south face, 12 m dead ahead


def test_rig_config_errors_name_the_key():
    with pytest.raises(CameraRigError, match=r"sensing.cameras\[0\].fov_deg: unknown key"):
        camera_rig_spec({"fidelity": "camera", "cameras": [{"fov_deg": 50}]})
    with pytest.raises(CameraRigError, match=r"sensing.cameras\[0\].rate_hz: expected a number"):
        camera_rig_spec({"fidelity": "camera", "cameras": [{"rate_hz": "fast"}]})
    with pytest.raises(CameraRigError, match=r"cube.yaw: unknown key"):
        cube_placement({"yaw": 3})
    spec = camera_rig_spec({"fidelity": "camera", "cameras": [{"name": "port", "yaw_deg": -90}]})
    mount = spec.cameras[0].camera.mount
    assert mount.y_m == pytest.approx(-0.25) and mount.x_m == pytest.approx(0.0, abs=1e-9)
