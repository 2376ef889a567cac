"""Frame sources as async iterators: the simulator's stream, recording and playback.
(A real camera's frames are read on threads by onboard/perception/camera_feed.py
through the readers of onboard/perception/capture.py.)

    source = SimStreamSource("127.0.0.1", 14551)         # the simulator's `frame` packets
    source = PacketFrameSource()                          # fed by stream_client.subscribe("frame", ...)
    source = PlaybackSource("runs/dock/frames")          # what FrameRecorder wrote
    async for frame in source: ...                       # Frame(image gray8, capture_time_boot_ms, camera)

Every source is an async iterator of Frame and never blocks the event loop
(PNG reading and writing run in a one-thread executor). A frame that cannot be
used is counted in `bad_frames` (with `last_error`) and skipped - never an
exception out of the iterator. Capture times are on the autopilot clock, as the
simulator (or the recording) stamped them.
"""
from __future__ import annotations

import asyncio
import json
import os
import re
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Callable

import cv2
import numpy as np

from onboard.perception.capture import (RECORDING_FORMAT as PLAYBACK_FORMAT, RECORDING_INDEX as PLAYBACK_INDEX,
                                        load_playback_index)
from onboard.perception.frame import Frame, FrameError, check_gray8, frame_from_packet
from onboard.perception.wire import Packet, PacketDecoder, WireError


class CameraSource:
    """Base of all sources: `await read()` -> Frame, or None at the end of the stream."""

    name = "camera"

    def __init__(self) -> None:
        self.frames = 0
        self.bad_frames = 0
        self.last_error: str | None = None

    async def read(self) -> Frame | None:
        raise NotImplementedError

    async def close(self) -> None:
        return None

    def _bad(self, message: str) -> None:
        self.bad_frames += 1
        self.last_error = message

    def __aiter__(self):
        return self

    async def __anext__(self) -> Frame:
        frame = await self.read()
        if frame is None:
            raise StopAsyncIteration
        return frame

    async def __aenter__(self):
        return self

    async def __aexit__(self, *exc) -> None:
        await self.close()


# --------------------------------------------------------------------- the simulator's stream

class PacketFrameSource(CameraSource):
    """Frames from wire.py `frame` packets handed over by someone else's connection
    (onboard/perception/stream_client.py: client.subscribe("frame", source.on_packet)).
    Keeps at most `max_queue` frames; when the consumer falls behind, the oldest
    go first (a late frame is worth less than a fresh one)."""

    name = "stream"

    def __init__(self, max_queue: int = 4):
        super().__init__()
        if max_queue < 1:
            raise ValueError("max_queue must be >= 1")
        self.max_queue = max_queue
        self.dropped = 0
        self._queue: asyncio.Queue[Frame | None] = asyncio.Queue()
        self._closed = False

    def on_packet(self, packet: Packet) -> None:
        """Subscriber callback (synchronous, never raises)."""
        if packet.kind != "frame":
            return
        try:
            frame = frame_from_packet(packet)
        except FrameError as exc:
            self._bad(str(exc))
            return
        while self._queue.qsize() >= self.max_queue:
            self._queue.get_nowait()
            self.dropped += 1
        self.frames += 1
        self._queue.put_nowait(frame)

    def end(self) -> None:
        self._closed = True
        self._queue.put_nowait(None)

    async def read(self) -> Frame | None:
        if self._closed and self._queue.empty():
            return None
        frame = await self._queue.get()
        if frame is None:
            self._closed = True
        return frame

    async def close(self) -> None:
        self.end()


class SimStreamSource(PacketFrameSource):
    """Its own TCP connection to a perception stream server (hil_sim/perception_server.py):
    reads packets with asyncio streams, decodes them (wire.PacketDecoder) and keeps
    the `frame` ones; `on_other(packet)` gets the rest (e.g. `observations`). A
    corrupt packet puts the byte stream out of step, so the connection is dropped
    and made again; a refused connection is retried every `retry_s`."""

    def __init__(self, host: str, port: int, max_queue: int = 4, retry_s: float = 0.2,
                 on_other: Callable[[Packet], None] | None = None):
        super().__init__(max_queue)
        self.host, self.port = host, port
        self.name = f"tcp:{host}:{port}"
        self.retry_s = retry_s
        self.on_other = on_other
        self.connects = 0
        self.resets = 0
        self._task: asyncio.Task | None = None
        self._connected = asyncio.Event()

    def start(self) -> None:
        if self._task is None:
            self._task = asyncio.get_running_loop().create_task(self._run(), name=f"frames {self.name}")

    async def wait_connected(self, timeout_s: float) -> bool:
        self.start()
        try:
            await asyncio.wait_for(self._connected.wait(), timeout_s)
        except asyncio.TimeoutError:
            return False
        return True

    async def _run(self) -> None:
        while not self._closed:
            try:
                reader, writer = await asyncio.open_connection(self.host, self.port)
            except OSError as exc:
                self.last_error = f"cannot connect to {self.name}: {exc.strerror or exc}"
                await asyncio.sleep(self.retry_s)
                continue
            self.connects += 1
            self._connected.set()
            decoder = PacketDecoder()
            try:
                while not self._closed:
                    data = await reader.read(1 << 20)
                    if not data:
                        self.last_error = f"{self.name} closed the connection"
                        break
                    for packet in decoder.feed(data):
                        if packet.kind == "frame":
                            self.on_packet(packet)
                        elif self.on_other is not None:
                            try:
                                self.on_other(packet)
                            except Exception as exc:  # a subscriber's bug must not stop the stream
                                self.last_error = f"on_other failed: {type(exc).__name__}: {exc}"
            except WireError as exc:
                self.resets += 1
                self._bad(f"corrupt packet from {self.name} ({exc}); reconnecting")
            except (ConnectionError, OSError) as exc:
                self.last_error = f"{self.name}: {exc}"
            finally:
                self._connected.clear()
                writer.close()
                try:
                    await writer.wait_closed()
                except (ConnectionError, OSError):
                    pass
            if not self._closed:
                await asyncio.sleep(self.retry_s)

    async def read(self) -> Frame | None:
        self.start()
        return await super().read()

    async def close(self) -> None:
        self.end()
        if self._task is not None:
            self._task.cancel()
            await asyncio.gather(self._task, return_exceptions=True)


# --------------------------------------------------------------------- recording and playback

class FrameRecorder:
    """Writes frames as PNGs plus an index (index.json) that PlaybackSource reads:
    {"format": "scarab-frames-1", "cameras": {name: <wire camera fields>},
     "frames": [{"file": "000000_front.png", "time_boot_ms": 1234, "camera": "front"}, ...]}.
    The index is rewritten (atomically) every `flush_every` frames and on close,
    so a crash loses at most those frames' index lines. Synchronous: call it
    through an executor from asyncio code (RecordingSource does)."""

    def __init__(self, folder: str | os.PathLike, flush_every: int = 10):
        self.folder = Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.flush_every = max(1, flush_every)
        self._cameras: dict[str, dict] = {}
        self._frames: list[dict] = []

    def record(self, frame: Frame) -> None:
        image = check_gray8(frame.image, frame.camera)
        name = frame.camera.name
        wire = frame.camera.to_wire()
        if self._cameras.setdefault(name, wire) != wire:
            raise FrameError(f"camera {name!r} changed its calibration mid-recording")
        safe = re.sub(r"[^A-Za-z0-9_-]", "_", name)
        filename = f"{len(self._frames):06d}_{safe}.png"
        if not cv2.imwrite(str(self.folder / filename), image):
            raise OSError(f"cannot write {self.folder / filename}")
        self._frames.append({"file": filename, "time_boot_ms": int(frame.capture_time_boot_ms), "camera": name})
        if len(self._frames) % self.flush_every == 0:
            self.flush()

    def flush(self) -> None:
        index = {"format": PLAYBACK_FORMAT, "cameras": self._cameras, "frames": self._frames}
        tmp = self.folder / (PLAYBACK_INDEX + ".tmp")
        tmp.write_text(json.dumps(index, indent=0))
        os.replace(tmp, self.folder / PLAYBACK_INDEX)

    def close(self) -> None:
        self.flush()


class PlaybackSource(CameraSource):
    """Replays a FrameRecorder folder in order. With `realtime=True` it waits (wall
    clock) between frames as long as their time stamps differ; by default it is as
    fast as the consumer reads."""

    def __init__(self, folder: str | os.PathLike, realtime: bool = False):
        super().__init__()
        self.folder = Path(folder)
        self.name = f"playback:{self.folder}"
        self.cameras, self._entries = load_playback_index(folder)
        self.realtime = realtime
        self._next = 0
        self._last_time_ms: int | None = None
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="playback")

    def __len__(self) -> int:
        return len(self._entries)

    def _load(self, entry: dict) -> np.ndarray | None:
        return cv2.imread(str(self.folder / entry["file"]), cv2.IMREAD_UNCHANGED)

    async def read(self) -> Frame | None:
        loop = asyncio.get_running_loop()
        while self._next < len(self._entries):
            entry = self._entries[self._next]
            self._next += 1
            if self.realtime and self._last_time_ms is not None:
                await asyncio.sleep(max(0.0, (entry["time_boot_ms"] - self._last_time_ms) / 1000.0))
            self._last_time_ms = entry["time_boot_ms"]
            camera = self.cameras[entry["camera"]]
            image = await loop.run_in_executor(self._executor, self._load, entry)
            try:
                if image is None:
                    raise FrameError(f"cannot read {self.folder / entry['file']}")
                gray = check_gray8(image, camera)
            except FrameError as exc:
                self._bad(str(exc))
                continue
            self.frames += 1
            return Frame(gray, entry["time_boot_ms"], camera)
        return None

    async def close(self) -> None:
        self._executor.shutdown(wait=False)


class RecordingSource(CameraSource):
    """Wraps a source and records every frame it yields (in an executor)."""

    def __init__(self, inner: CameraSource, recorder: FrameRecorder):
        super().__init__()
        self.inner = inner
        self.recorder = recorder
        self.name = inner.name
        self._executor = ThreadPoolExecutor(max_workers=1, thread_name_prefix="recorder")

    async def read(self) -> Frame | None:
        frame = await self.inner.read()
        if frame is not None:
            try:
                await asyncio.get_running_loop().run_in_executor(self._executor, self.recorder.record, frame)
            except (OSError, FrameError) as exc:
                self._bad(f"recording failed: {exc}")
            self.frames += 1
        return frame

    async def close(self) -> None:
        await self.inner.close()
        await asyncio.get_running_loop().run_in_executor(self._executor, self.recorder.close)
        self._executor.shutdown(wait=False)
