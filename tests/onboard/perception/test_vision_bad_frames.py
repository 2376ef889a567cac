"""Frames with nothing, noise or garbage in them: no crash, no fix, a reason."""
from __future__ import annotations

import numpy as np
import pytest

from onboard.perception.frame import Frame, FrameError, frame_from_packet, frame_to_packet_parts
from onboard.perception.pose import Attitude
from onboard.perception.vision import VisionConfig, VisionPipeline, vision_config_from_dict
from onboard.perception.detector import DetectorConfig
from onboard.perception.wire import Packet, PacketDecoder, encode_packet
from vision_helpers import CAMERA, cube_scene, heading_of, pose_looking_at_tag0, renderer

ATT = Attitude(0.0, 0.0, 0.0)


@pytest.fixture(scope="module", params=["apriltag3", "aruco"])
def pipeline(request):
    return VisionPipeline(VisionConfig(detector=DetectorConfig(kind=request.param)), own_boat_id=1)


def _frame(image) -> Frame:
    return Frame(image, 1000, CAMERA)


def test_frame_without_a_tag(pipeline):
    from hil_sim.camera.renderer import CameraEffects
    image = renderer(CameraEffects(), seed=2).render(pose_looking_at_tag0(10.0, 180.0), [])   # water and sky only
    result = pipeline.process(_frame(image), ATT)
    assert result.error is None and result.detections == () and result.cube_fix is None
    assert result.neighbours == ()


def test_frame_of_pure_noise(pipeline):
    rng = np.random.default_rng(11)
    for image in (rng.integers(0, 256, (720, 1280), dtype=np.uint8),
                  np.clip(rng.normal(128, 40, (720, 1280)), 0, 255).astype(np.uint8)):
        result = pipeline.process(_frame(image), ATT)
        assert result.error is None
        assert result.cube_fix is None and result.neighbours == ()


@pytest.mark.parametrize("image, reason", [
    (None, "no image"),
    ("not an image", "not a numpy array"),
    (np.zeros((720, 1280), np.float32), "dtype"),
    (np.zeros((720, 1280, 3), np.uint8), "shape"),
    (np.zeros((480, 640), np.uint8), "calibrated for 1280x720"),
    (np.zeros((4, 4), np.uint8), "too small"),
])
def test_corrupt_frames_are_reported_not_raised(pipeline, image, reason):
    result = pipeline.process(_frame(image), ATT)
    assert result.cube_fix is None and result.neighbours == ()
    assert result.error is not None and reason in result.error


def test_not_a_frame_at_all(pipeline):
    result = pipeline.process(None, ATT)
    assert result.error is not None and result.cube_fix is None


def test_truncated_and_malformed_frame_packets():
    image = renderer().render(pose_looking_at_tag0(5.0, 0.0), cube_scene())
    header, payload = frame_to_packet_parts(Frame(image, 1234, CAMERA))
    good = frame_from_packet(Packet(header, payload))
    assert good.capture_time_boot_ms == 1234 and np.array_equal(good.image, image)
    with pytest.raises(FrameError, match="payload is"):
        frame_from_packet(Packet(header, payload[:-100]))
    with pytest.raises(FrameError, match="encoding"):
        frame_from_packet(Packet(dict(header, encoding="rgb8"), payload))
    broken = {k: v for k, v in header.items() if k != "intrinsics"}
    with pytest.raises(FrameError, match="intrinsics"):
        frame_from_packet(Packet(broken, payload))
    with pytest.raises(FrameError, match="time_boot_ms"):
        frame_from_packet(Packet({k: v for k, v in header.items() if k != "time_boot_ms"}, payload))
    # through the wire decoder, a packet cut short simply never completes
    data = encode_packet(header, payload)
    assert PacketDecoder().feed(data[:-1]) == []


def test_a_good_frame_gives_a_fix(pipeline):
    # the counterpart of the above: the same pipeline does see a tag when there is one
    T = pose_looking_at_tag0(5.0, 30.0)
    image = renderer().render(T, cube_scene())
    result = pipeline.process(_frame(image), Attitude(0.0, 0.0, heading_of(T)))
    assert result.error is None and result.cube_fix is not None
    assert np.hypot(result.cube_fix.north_m - T.t[0], result.cube_fix.east_m - T.t[1]) < 0.05


def test_config_errors_name_the_key():
    with pytest.raises(ValueError, match=r"vision\.detector\.kind"):
        vision_config_from_dict({"detector": {"kind": "yolo"}})
    with pytest.raises(ValueError, match=r"vision\.cube\.tag_sizem: unknown key"):
        vision_config_from_dict({"cube": {"tag_sizem": 0.6}})
    with pytest.raises(ValueError, match=r"vision\.fix\.far_range_m: expected a number"):
        vision_config_from_dict({"fix": {"far_range_m": "far"}})
    with pytest.raises(ValueError, match="does not fit"):
        vision_config_from_dict({"cube": {"edge_m": 0.5, "tag_size_m": 0.6}})
    cfg = vision_config_from_dict({"detector": {"kind": "aruco"}, "cube": {"north_m": 3, "yaw_rad": 1.0}})
    assert cfg.detector.kind == "aruco" and cfg.cube.north_m == 3.0


def test_process_async_runs_off_the_loop():
    import asyncio
    T = pose_looking_at_tag0(6.0, 30.0)
    image = renderer().render(T, cube_scene())
    vision = VisionPipeline(VisionConfig(), own_boat_id=1)

    async def main():
        ticks = []

        async def ticker():
            while True:
                ticks.append(1)
                await asyncio.sleep(0)
        task = asyncio.create_task(ticker())
        results = [await vision.process_async(_frame(image), Attitude(0.0, 0.0, heading_of(T))) for _ in range(3)]
        task.cancel()
        return results, len(ticks)
    try:
        results, ticks = asyncio.run(main())
    finally:
        vision.close()
    assert all(r.cube_fix is not None for r in results) and ticks > 3


@pytest.mark.parametrize("image, reason", [
    (np.zeros((0, 0), np.uint8), "too small"),
    (np.zeros((720, 0), np.uint8), "too small"),
    (np.zeros((4096, 4096), np.uint8), "calibrated for 1280x720"),     # oversized
])
def test_empty_and_oversized_frames_give_no_fix(pipeline, image, reason):
    result = pipeline.process(_frame(image), ATT)
    assert result.cube_fix is None and result.neighbours == ()
    assert result.error is not None and reason in result.error


def test_random_bytes_and_absurd_sizes_on_the_frame_stream():
    from onboard.perception.wire import PACKET_HEADER, WireError
    rng = np.random.default_rng(5)
    decoder = PacketDecoder()
    for _ in range(300):
        try:
            packets = decoder.feed(rng.integers(0, 256, int(rng.integers(1, 4000)), dtype=np.uint8).tobytes())
        except WireError:
            decoder = PacketDecoder()
            continue
        for packet in packets:
            try:
                frame_from_packet(packet)
            except FrameError:
                pass
    with pytest.raises(WireError, match="out of range"):
        PacketDecoder().feed(PACKET_HEADER.pack(10, 0xFFFFFFFF) + b"{}")     # a 4 GiB frame announced
