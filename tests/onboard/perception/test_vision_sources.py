"""Frame sources: the simulator's stream over a real TCP socket on 127.0.0.1,
recording and playback (a real camera's readers: test_camera_capture.py)."""
from __future__ import annotations

import asyncio

import numpy as np
import pytest

from hil_sim.camera.stream import CameraRig, RigCamera, scene_objects
from hil_sim.perception_server import PerceptionServer
from hil_sim.truth import VehicleTruth
from onboard.perception.camera_model import default_camera
from onboard.perception.frame import Frame
from onboard.perception.capture import CameraOpenError
from onboard.perception.sources import (FrameRecorder, PacketFrameSource, PlaybackSource,
                                        RecordingSource, SimStreamSource)
from onboard.perception.tag_layout import CubePlacement


def _truths():
    return {1: VehicleTruth(0.0, -10.0, 0.0, 0.0, 0.0, 0.0, 0.05, 0.0, 0.0, 0.0, 0.0)}


async def _poll_server_until(server: PerceptionServer, condition, timeout_s: float = 3.0):
    deadline = asyncio.get_running_loop().time() + timeout_s
    while not condition():
        server.flush()
        server._accept()
        if asyncio.get_running_loop().time() > deadline:
            raise TimeoutError("condition not met")
        await asyncio.sleep(0.01)


def test_sim_stream_over_tcp_delivers_frames():
    async def main():
        server = PerceptionServer("127.0.0.1", 0)        # the simulator's real server, any free port
        port = server._listener.getsockname()[1]
        others = []
        source = SimStreamSource("127.0.0.1", port, on_other=others.append, retry_s=0.05)
        try:
            assert await source.wait_connected(3.0)
            await _poll_server_until(server, lambda: server.client_count == 1)
            rig = CameraRig(1, [RigCamera(default_camera(), rate_hz=10.0)], seed=3)
            sent = []
            for k in range(3):
                for header, payload in rig.capture_due(0.1 * k, _truths(), CubePlacement()):
                    server.send(header, payload)
                    sent.append((header["time_boot_ms"], payload))
            server.send({"type": "observations", "time_boot_ms": 250, "records": []})
            got = [await asyncio.wait_for(source.read(), 3.0) for _ in range(3)]
            assert [f.capture_time_boot_ms for f in got] == [t for t, _ in sent] == [0, 100, 200]
            for f, (_, payload) in zip(got, sent):
                assert f.image.shape == (720, 1280) and f.image.tobytes() == payload
                assert f.camera == default_camera()
            await _poll_server_until(server, lambda: len(others) == 1)
            assert others[0].kind == "observations"
        finally:
            await source.close()
            server.close()
    asyncio.run(main())


def test_sim_stream_reconnects_after_a_corrupt_packet():
    from onboard.perception.frame import frame_to_packet_parts
    from onboard.perception.wire import encode_packet
    good = encode_packet(*frame_to_packet_parts(Frame(np.full((720, 1280), 7, np.uint8), 42, default_camera())))

    async def main():
        connections = []

        async def serve(reader, writer):
            connections.append(writer)
            # first connection: a header claiming an absurd size (out of step); then a good frame
            writer.write(b"\xff" * 16 if len(connections) == 1 else good)
            await writer.drain()
        server = await asyncio.start_server(serve, "127.0.0.1", 0)
        port = server.sockets[0].getsockname()[1]
        source = SimStreamSource("127.0.0.1", port, retry_s=0.05)
        try:
            frame = await asyncio.wait_for(source.read(), 5.0)
            assert frame.capture_time_boot_ms == 42 and int(frame.image[0, 0]) == 7
            assert source.resets == 1 and source.connects == 2 and source.bad_frames == 1
            assert "corrupt" in source.last_error
        finally:
            await source.close()
            for w in connections:
                w.close()
            server.close()
            await server.wait_closed()
    asyncio.run(main())


def test_packet_source_drops_oldest_and_counts_bad_packets():
    async def main():
        from onboard.perception.frame import frame_to_packet_parts
        from onboard.perception.wire import Packet
        src = PacketFrameSource(max_queue=2)
        cam = default_camera()
        for t in range(4):
            header, payload = frame_to_packet_parts(Frame(np.full((720, 1280), t, np.uint8), t, cam))
            src.on_packet(Packet(header, payload))
        src.on_packet(Packet(header, payload[:10]))          # truncated
        assert src.dropped == 2 and src.bad_frames == 1
        assert (await src.read()).capture_time_boot_ms == 2
        assert (await src.read()).capture_time_boot_ms == 3
        src.end()
        assert await src.read() is None
    asyncio.run(main())


def test_record_and_play_back(tmp_path):
    async def main():
        rig = CameraRig(1, [RigCamera(default_camera("front")), RigCamera(default_camera("rear"), phase_s=0.05)])
        objs = scene_objects(_truths(), CubePlacement())
        frames = [rig.capture(i % 2, 0.05 * i, _truths()[1], objs) for i in range(4)]
        inner = PacketFrameSource(max_queue=10)
        from onboard.perception.frame import frame_to_packet_parts
        from onboard.perception.wire import Packet
        for f in frames:
            inner.on_packet(Packet(*frame_to_packet_parts(f)))
        inner.end()
        recording = RecordingSource(inner, FrameRecorder(tmp_path / "rec", flush_every=3))
        passed = [f async for f in recording]
        await recording.close()
        assert len(passed) == 4
        playback = PlaybackSource(tmp_path / "rec")
        assert len(playback) == 4 and set(playback.cameras) == {"front", "rear"}
        replayed = [f async for f in playback]
        await playback.close()
        for a, b in zip(frames, replayed):
            assert a.capture_time_boot_ms == b.capture_time_boot_ms and a.camera == b.camera
            assert np.array_equal(a.image, b.image)
    asyncio.run(main())


def test_playback_of_a_broken_recording(tmp_path):
    with pytest.raises(CameraOpenError, match="missing"):
        PlaybackSource(tmp_path)
    (tmp_path / "index.json").write_text("{not json")
    with pytest.raises(CameraOpenError, match="cannot read"):
        PlaybackSource(tmp_path)

    async def main():
        rec = FrameRecorder(tmp_path / "r")
        rec.record(Frame(np.zeros((720, 1280), np.uint8), 5, default_camera()))
        rec.record(Frame(np.zeros((720, 1280), np.uint8), 6, default_camera()))
        rec.close()
        (tmp_path / "r" / "000000_front.png").write_bytes(b"not a png")
        src = PlaybackSource(tmp_path / "r")
        frames = [f async for f in src]
        assert [f.capture_time_boot_ms for f in frames] == [6] and src.bad_frames == 1
    asyncio.run(main())
