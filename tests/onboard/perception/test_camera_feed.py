"""The boat's own cameras off the event loop (CameraFeed): a camera faster than
the detector loses frames, counted, never time; taking the finished detections
never waits; what the tick then computes from a detected frame is what the
simulator's path computes from the same frame as a packet."""
from __future__ import annotations

import asyncio
import time

import cv2
import numpy as np

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, boat_object, cube_object
from hil_sim.truth import VehicleTruth
from onboard.config import config_from_mapping
from onboard.localisation import VisionFrontEnd
from onboard.perception.calibration import save_calibration
from onboard.perception.camera_feed import CameraFeed
from onboard.perception.camera_model import default_camera
from onboard.perception.frame import frame_to_packet_parts
from onboard.perception.tag_layout import CubePlacement
from onboard.perception.vision import VisionConfig
from onboard.perception.wire import Packet

CAMERA = default_camera()


def _scene_images(n: int) -> list[np.ndarray]:
    renderer = CameraRenderer(CAMERA, CameraEffects(), seed=2)
    objects = [cube_object(CubePlacement(0.0, 0.0, 0.0, 3.14159)),
               boat_object(2, VehicleTruth(-4.0, -1.5, 1.2, 0, 0, 0, 0, 0, 0, 0, 0))]
    rng = np.random.default_rng(3)
    return [renderer.render(body_pose(-10.0, 0.3, 0.05), objects, 0.0, 1, rng) for _ in range(n)]


def _config(tmp_path, rate_hz: float, **camera):
    folder = tmp_path / "frames"
    folder.mkdir(exist_ok=True)
    for i, image in enumerate(_scene_images(40)):
        cv2.imwrite(str(folder / f"{i:03d}.bmp"), image)      # fast to read: the detector is the slow part
    save_calibration(tmp_path / "front.yaml", CAMERA.intrinsics)
    entry = {"name": "front", "source": "file:frames", "calibration": "front.yaml", "rate_hz": rate_hz,
             "mount": {"x_m": CAMERA.mount.x_m, "z_m": CAMERA.mount.z_m}}
    entry.update(camera)
    data = {"boat_id": 1, "mission": {"type": "dock", "standoff_cube_m": [5, 0],
                                      "cube": {"north_m": 0, "east_m": 0, "heading_deg": 180}},
            "cameras": [entry]}
    return config_from_mapping(data, str(tmp_path / "boat.yaml"))


def _run_feed(cfg, seconds: float):
    events = []

    async def main():
        feed = CameraFeed(cfg.cameras, cfg.vision, lambda e, m=None, **f: events.append((e, m, f)),
                          lambda where, exc: events.append(("error", where, exc)))
        feed.observe_autopilot_time(0)     # the clock is known before the first frame is read
        feed.start(asyncio.get_running_loop())
        taken, take_ms = [], []
        t0 = time.monotonic()
        ap_ms = 0
        while time.monotonic() - t0 < seconds:
            feed.observe_autopilot_time(ap_ms)        # telemetry at 100 Hz, real time
            if ap_ms % 100 == 0:                      # the control tick at 10 Hz
                start = time.perf_counter()
                taken.extend(feed.take())
                take_ms.append((time.perf_counter() - start) * 1000.0)
            ap_ms += 10
            await asyncio.sleep(0.01)
            if all(c.ended for c in feed.channels) and ap_ms % 100 == 0:
                await asyncio.sleep(0.3)
                taken.extend(feed.take())
                break
        await feed.close()
        return feed, taken, take_ms
    feed, taken, take_ms = asyncio.run(main())
    return feed, taken, take_ms, events


def test_a_camera_faster_than_the_detector_drops_frames_and_counts_them(tmp_path):
    cfg = _config(tmp_path, rate_hz=1000.0)          # 1 kHz: faster than any detector here
    feed, taken, take_ms, events = _run_feed(cfg, seconds=10.0)
    stats = feed.stats()
    assert stats["camera_frames"] == 40
    assert stats["camera_dropped_frames"] > 20
    assert stats["camera_dropped_frames"] + stats["camera_detected_frames"] == 40
    assert len(taken) == stats["camera_detected_frames"]
    assert max(take_ms) < 5.0                        # the tick never waits for the detector
    stamps = [d.frame.capture_time_boot_ms for d in taken]
    assert stamps == sorted(stamps) and all(d.detections for d in taken)
    names = [e[0] for e in events]
    assert "camera_frames_dropped" in names and "camera_open" in names and "camera_ended" in names


def test_a_detected_frame_gives_what_the_packet_path_gives(tmp_path):
    cfg = _config(tmp_path, rate_hz=20.0, playback="clock", start_ms=200)
    feed, taken, _, _ = _run_feed(cfg, seconds=8.0)
    assert feed.stats()["camera_dropped_frames"] == 0 and len(taken) == 40
    assert [d.frame.capture_time_boot_ms for d in taken] == [200 + 50 * k for k in range(40)]
    live, sim = (VisionFrontEnd(cfg.vision or VisionConfig(), 1, attitude_keep_ms=10000) for _ in range(2))
    try:
        for front in (live, sim):
            for t in range(0, 9000, 100):
                front.add_attitude(t, 0.0, 0.0, 0.05)
        for detected in taken:
            a = live.process_detected(detected, 0)
            b = sim.process_packet(Packet(*frame_to_packet_parts(detected.frame)), 0)
            assert a.error is None and b.error is None
            assert a.cube_fix is not None and a.cube_fix.to_record() == b.cube_fix.to_record()
            assert a.neighbours == b.neighbours and [r.neighbour_id for r in a.neighbours] == [2]
    finally:
        live.close()
        sim.close()
