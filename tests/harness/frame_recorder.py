"""A second client of a boat's perception stream that records every frame it
carries (FrameRecorder: PNGs + index.json) until SIGTERM: the frames the
simulator's camera path gave the boat, for tests that replay them.

    python tests/harness/frame_recorder.py --port 14551 --out DIR
"""
from __future__ import annotations

import argparse
import asyncio
import signal

from onboard.perception.sources import FrameRecorder, RecordingSource, SimStreamSource


async def record(port: int, out: str) -> None:
    stream = SimStreamSource("127.0.0.1", port, max_queue=100000, retry_s=0.05)
    source = RecordingSource(stream, FrameRecorder(out))
    stop = asyncio.Event()
    loop = asyncio.get_running_loop()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    if await stream.wait_connected(20.0):
        print("connected", flush=True)

    async def pump():
        async for _ in source:
            pass
    task = asyncio.create_task(pump())
    await stop.wait()
    await asyncio.sleep(0.3)            # what is still in the socket
    task.cancel()
    await asyncio.gather(task, return_exceptions=True)
    await source.close()
    print(f"recorded {source.frames} frames", flush=True)


if __name__ == "__main__":
    parser = argparse.ArgumentParser()
    parser.add_argument("--port", type=int, required=True)
    parser.add_argument("--out", required=True)
    args = parser.parse_args()
    asyncio.run(record(args.port, args.out))
