"""What the boat process reads from its perception stream, as a mission needs it.

The stream (onboard/perception/stream_client.py: the simulator, or a camera
service on the boat) carries `observations` packets, neighbour records made from
what the cameras see, and `frame` packets, images for the boat's own camera
pipeline. This module turns them into what a mission takes: records (their
capture time moved onto the boat clock) handed on at once, and frames queued
for the next control tick (onboard/perception/frame_queue.py). Bad records are
counted and reported, never raised."""
from __future__ import annotations

import asyncio
from typing import Any, Callable

from onboard.perception.frame_queue import FrameQueue
from onboard.perception.hazard import hazards_from_packet
from onboard.perception.record import records_from_packet
from onboard.perception.stream_client import PerceptionStreamClient

# Log at most this many bad-record events (then only count them).
_BAD_RECORD_EVENTS_MAX = 50


class PerceptionInput:
    """emit(event, message, **fields) and error(where, exc) are the boat process's;
    on_records(records) gets the neighbour records of every `observations` packet;
    on_hazards(hazards) the obstacles' hazard records of those that carry any;
    offset_ms() is the boat clock's reboot offset now."""

    def __init__(self, url: str, packet_kinds: tuple[str, ...], emit: Callable[..., None],
                 error: Callable[[str, BaseException], None], offset_ms: Callable[[], int],
                 on_records: Callable[[list], None] | None = None,
                 on_hazards: Callable[[list], None] | None = None):
        self.url = url
        self.emit = emit
        self.offset_ms = offset_ms
        self.on_records = on_records
        self.on_hazards = on_hazards
        self.stream = PerceptionStreamClient(url, emit, error)
        self.frames = FrameQueue()
        self.bad_records = 0
        self._bad_record_events = 0
        if "observations" in packet_kinds:
            self.stream.subscribe("observations", self._on_observations)
        if "frame" in packet_kinds:
            self.stream.subscribe("frame", self.frames.add)

    @property
    def connected(self) -> bool:
        return self.stream.connected

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self.stream.start(loop)

    async def close(self) -> None:
        await self.stream.close()

    def drain(self) -> None:
        """Everything already in the stream, dispatched (the start of every tick)."""
        self.stream.drain()

    def _on_observations(self, packet: Any) -> None:
        """Its capture time is on the autopilot clock; the boat clock adds the reboot offset."""
        records, problems = records_from_packet(packet.header, self.offset_ms())
        if self.on_records is not None:
            self.on_records(records)
        if "hazards" in packet.header:
            hazards, hazard_problems = hazards_from_packet(packet.header, self.offset_ms())
            problems += hazard_problems
            if self.on_hazards is not None and hazards:
                self.on_hazards(hazards)
        if problems:
            self.bad_records += len(problems)
            if self._bad_record_events < _BAD_RECORD_EVENTS_MAX:
                self._bad_record_events += 1
                first = self._bad_record_events == 1
                self.emit("perception_bad_records",
                          f"ignoring bad neighbour records from the perception stream: {problems[0]}"
                          if first else None, problems=problems[:5], count=len(problems))

    def stats(self) -> dict[str, Any]:
        s = self.stream
        return dict(perception_packets=s.packets, perception_connects=s.connects, perception_resets=s.resets,
                    bad_neighbour_records=self.bad_records, dropped_frames=self.frames.dropped)
