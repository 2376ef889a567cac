"""Camera frames waiting for the next control tick.

A frame packet is not processed when it arrives but at the start of the next
tick, with every other frame received since the last one, in arrival order:
under the simulator's lockstep the frames of an instant are all in before that
instant's telemetry, so what a tick computes never depends on how the sockets
were served. If a tick ever finds more than `max_frames` waiting (a stalled
process), the oldest are dropped and counted rather than processed late."""
from __future__ import annotations

from typing import Any, Callable

MAX_QUEUED_FRAMES = 64


def process_frames(frames: list, process: Callable[[Any], Any],
                   on_error: Callable[[str, BaseException], None]) -> tuple[list, float]:
    """Each frame through `process` (the camera pipeline), in order: the results
    that hold a detector result, and the detection time they took (ms). A frame
    that raises is reported and skipped: a frame must never stop the tick."""
    results = []
    detect_ms = 0.0
    for packet in frames:
        try:
            out = process(packet)
        except Exception as exc:
            on_error("camera frame", exc)
            continue
        if out.result is not None:
            detect_ms += out.result.detect_ms
            results.append(out)
    return results, detect_ms


class FrameQueue:
    def __init__(self, max_frames: int = MAX_QUEUED_FRAMES):
        self.max_frames = max_frames
        self._frames: list[Any] = []
        self.dropped = 0

    def add(self, packet: Any) -> None:
        self._frames.append(packet)
        if len(self._frames) > self.max_frames:
            del self._frames[0]
            self.dropped += 1

    def take(self) -> list[Any]:
        """Every frame waiting, oldest first; the queue is then empty."""
        frames, self._frames = self._frames, []
        return frames

    def clear(self) -> None:
        self._frames.clear()
