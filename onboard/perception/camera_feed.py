"""The boat's own cameras: frames read, stamped on the autopilot clock and run
through the tag detector off the event loop; the control tick takes what is done.

    feed = CameraFeed(cfg.cameras, vision_config, emit, error)
    feed.start(loop)
    feed.observe_autopilot_time(ap_ms)       # every time-stamped autopilot message
    detected = feed.take()                   # at the tick: DetectedFrames, oldest capture first
    await feed.close(); feed.stats()

Threads, and why: a camera read blocks until the next exposure (and an RTSP
reconnect for seconds), and detection takes milliseconds per frame; neither may
delay the control tick. So each camera has a reader thread, and one detector
thread serves them all (pupil-apriltags and OpenCV release the GIL while they
work). Each camera keeps one frame waiting for the detector: a newer frame
replaces it and the replaced one is counted as dropped, so a slow detector
costs frames, never latency; finished detections wait for the tick (at most
`MAX_WAITING_RESULTS`, the oldest dropped and counted beyond that). The
geometry (cube fix, neighbour records) runs at the tick on the event loop with
the IMU attitude at the capture time (VisionFrontEnd.process_detected), as the
simulator's frames do.

Stamping: a live camera's frame is stamped when its read returns, on this
computer's monotonic clock, mapped to autopilot time by CaptureClock
(onboard/perception/capture_clock.py) and moved back by the camera's
`latency_ms`. A file source plays either at its own rate (`realtime`, wall
clock, stamped like a live camera) or by the autopilot's clock (`clock`: frame
k is released when the autopilot's time reaches `start_ms` + its time in the
file, and stamped with exactly that: replay against the simulator).
"""
from __future__ import annotations

import asyncio
import functools
import threading
import time
from collections import deque
from typing import Any, Callable

from onboard.perception.camera_config import CameraSetup
from onboard.perception.camera_model import CameraInfo
from onboard.perception.capture import CameraOpenError, FrameReader, make_reader
from onboard.perception.capture_clock import CaptureClock
from onboard.perception.detector import make_detector
from onboard.perception.frame import Frame, FrameError, check_gray8
from onboard.perception.vision import DetectedFrame, VisionConfig, detect_tags

MAX_WAITING_RESULTS = 64
REOPEN_EVERY_S = 2.0               # a live camera that failed is opened again this often
DROP_REPORT_EVERY_S = 10.0
CLOCK_REPORT_EVERY_S = 60.0      # the offset estimate is logged this often,
CLOCK_REPORT_CHANGE_MS = 5.0     # or when it moved by this much (but at most every
CLOCK_REPORT_MIN_S = 5.0         # this often, and first after this long: the window fills)


class CameraChannel:
    """One camera's reader thread and its counters (the thread writes them, the
    loop reads them: plain integers, each written by one thread only)."""

    def __init__(self, setup: CameraSetup, feed: "CameraFeed"):
        self.setup = setup
        self.name = setup.name
        self.feed = feed
        self.pending: Frame | None = None      # guarded by feed.cond
        self.frames = 0                        # read and stamped
        self.dropped = 0                       # replaced while waiting for the detector
        self.bad_frames = 0                    # wrong size, unreadable image
        self.unstamped = 0                     # no autopilot time yet to stamp with
        self.opens = 0
        self.failures = 0
        self.ended = False
        self.open = False
        self.last_error: str | None = None
        self.thread = threading.Thread(target=self._run, name=f"camera-{self.name}", daemon=True)

    def _reader(self) -> FrameReader:
        s = self.setup
        return make_reader(s.source, s.settings, camera_name=s.name)

    def _run(self) -> None:
        feed = self.feed
        while not feed.stopping.is_set():
            reader = self._reader()
            try:
                reader.open()
            except (CameraOpenError, OSError) as exc:
                self.failures += 1
                self.last_error = str(exc)
                live = self.setup.source.live
                feed.report("camera_open_failed", f"camera {self.name}: {exc}"
                            + (f"; retrying every {REOPEN_EVERY_S:g} s" if live else "; not using it")
                            if self.failures == 1 else None, camera=self.name, error=str(exc),
                            failures=self.failures)
                if not live:
                    self.ended = True
                    return
                feed.stopping.wait(REOPEN_EVERY_S)
                continue
            self.opens += 1
            self.open = True
            feed.report("camera_open", f"camera {self.name}: {reader.description} open"
                        + "".join(f"; {note}" for note in reader.notes),
                        camera=self.name, source=self.setup.source.text, notes=list(reader.notes),
                        calibration=self.setup.calibration_file, reopen=self.opens > 1)
            try:
                finished = self._read_all(reader)
            except (CameraOpenError, OSError) as exc:
                self.failures += 1
                self.last_error = str(exc)
                feed.report("camera_lost", f"camera {self.name}: {exc}; reopening", camera=self.name,
                            error=str(exc))
                finished = False
            finally:
                self.open = False
                reader.close()
            if finished:
                self.ended = True
                feed.report("camera_ended", f"camera {self.name}: end of {reader.description} "
                            f"after {self.frames} frames", camera=self.name, frames=self.frames)
                return
            feed.stopping.wait(REOPEN_EVERY_S)

    def _read_all(self, reader: FrameReader) -> bool:
        """Read until the file ends (True) or the feed stops (False)."""
        feed, s = self.feed, self.setup
        wall_start: float | None = None
        while not feed.stopping.is_set():
            try:
                raw = reader.read()
            except FrameError as exc:
                self.bad_frames += 1
                self.last_error = str(exc)
                continue
            if raw is None:
                return True
            if s.source.live or s.playback == "realtime":
                if not s.source.live and raw.media_ms is not None:     # a file at its own rate
                    if wall_start is None:
                        wall_start = time.monotonic() - raw.media_ms / 1000.0
                    delay = wall_start + raw.media_ms / 1000.0 - time.monotonic()
                    if delay > 0 and feed.stopping.wait(delay):
                        return False
                    mono_s = time.monotonic()
                else:
                    mono_s = raw.mono_s
                stamp = feed.autopilot_ms_at(mono_s * 1000.0)
                if stamp is None:
                    self.unstamped += 1
                    continue
                stamp -= int(round(s.latency_ms))
            else:                                                       # by the autopilot's clock
                stamp = s.start_ms + (raw.media_ms or 0)
                if not feed.wait_for_autopilot_time(stamp):
                    return False
            camera = camera_of(s, raw.camera)
            try:
                image = check_gray8(raw.image, camera)
            except FrameError as exc:
                self.bad_frames += 1
                self.last_error = str(exc)
                continue
            self.frames += 1
            feed.offer(self, Frame(image, int(stamp), camera))
        return False


def camera_of(setup: CameraSetup, recorded: CameraInfo | None) -> CameraInfo:
    """The camera a frame was taken with: the config's calibration and mount, with a
    recording's own where the config gives none."""
    if recorded is None:
        return setup.camera
    intrinsics = setup.camera.intrinsics if setup.camera is not None else recorded.intrinsics
    mount = setup.mount if setup.mount_given else recorded.mount
    return CameraInfo(setup.name, intrinsics, mount)


class CameraFeed:
    def __init__(self, setups: tuple[CameraSetup, ...], vision: VisionConfig | None,
                 emit: Callable[..., None], error: Callable[[str, BaseException], None],
                 clock_window_s: float = 10.0):
        self.vision = vision or VisionConfig()
        self.emit = emit
        self.error = error
        self.stopping = threading.Event()
        self.cond = threading.Condition()
        self.clock = CaptureClock(clock_window_s)
        self._latest_ap_ms: int | None = None
        self.channels = [CameraChannel(s, self) for s in setups]
        self._results: deque[DetectedFrame] = deque()
        self.dropped_results = 0
        self.detected = 0
        self.detect_ms_total = 0.0
        self._loop: asyncio.AbstractEventLoop | None = None
        self._detector_thread = threading.Thread(target=self._detect_loop, name="camera-detector", daemon=True)
        self._last_drop_report = (0, float("-inf"))
        self._last_clock_report: tuple[float, float] | None = None
        self._first_clock_sample_ms: float | None = None

    # ------------------------------------------------------------------ the loop's side
    @property
    def connected(self) -> bool:
        return any(c.open for c in self.channels)

    def start(self, loop: asyncio.AbstractEventLoop) -> None:
        self._loop = loop
        for channel in self.channels:
            channel.thread.start()
        self._detector_thread.start()

    def observe_autopilot_time(self, autopilot_ms: int) -> None:
        """A time-stamped autopilot message has just arrived (on the event loop)."""
        now_ms = time.monotonic() * 1000.0
        with self.cond:
            self.clock.observe(now_ms, autopilot_ms)
            if self._latest_ap_ms is None or autopilot_ms > self._latest_ap_ms:
                self._latest_ap_ms = autopilot_ms
            self.cond.notify_all()
        self._report_clock(now_ms)

    def reset(self) -> None:
        """The autopilot rebooted: its clock restarted, so the offset and every frame
        stamped on the old clock go."""
        with self.cond:
            self.clock.reset()
            self._latest_ap_ms = None
            for channel in self.channels:
                channel.pending = None
            self._results.clear()
        self._last_clock_report = None
        self._first_clock_sample_ms = None

    def take(self) -> list[DetectedFrame]:
        """Every detection finished since the last call, oldest capture first."""
        with self.cond:
            results, self._results = list(self._results), deque()
        results.sort(key=lambda d: d.frame.capture_time_boot_ms if d.frame is not None else -1)
        self._report_drops()
        return results

    async def close(self) -> None:
        self.stopping.set()
        with self.cond:
            self.cond.notify_all()
        loop = asyncio.get_running_loop()
        threads = [c.thread for c in self.channels if c.thread.is_alive()] + [self._detector_thread]
        for thread in threads:
            if thread.is_alive():
                await loop.run_in_executor(None, thread.join, 5.0)

    def stats(self) -> dict[str, Any]:
        """For the shutdown record."""
        per_camera = {c.name: dict(frames=c.frames, dropped=c.dropped, bad=c.bad_frames, unstamped=c.unstamped,
                                   opens=c.opens, failures=c.failures) for c in self.channels}
        return dict(camera_frames=sum(c.frames for c in self.channels),
                    camera_dropped_frames=sum(c.dropped for c in self.channels) + self.dropped_results,
                    camera_detected_frames=self.detected,
                    camera_detect_ms_mean=round(self.detect_ms_total / max(1, self.detected), 2),
                    camera_clock_offset_ms=None if self.clock.offset_ms is None else round(self.clock.offset_ms, 1),
                    cameras=per_camera)

    def report(self, event: str, message: str | None, **fields: Any) -> None:
        """An event from any thread, logged on the event loop."""
        loop = self._loop
        if loop is None or loop.is_closed():
            return
        try:
            loop.call_soon_threadsafe(functools.partial(self.emit, event, message, **fields))
        except RuntimeError:        # the loop is closing: the event is lost with it
            pass

    def _report_drops(self) -> None:
        dropped = sum(c.dropped for c in self.channels) + self.dropped_results
        last_count, last_wall = self._last_drop_report
        now = time.monotonic()
        if dropped > last_count and now - last_wall >= DROP_REPORT_EVERY_S:
            first = last_count == 0
            self._last_drop_report = (dropped, now)
            self.emit("camera_frames_dropped",
                      f"cameras: the detector is behind, dropping frames ({dropped} so far)" if first else None,
                      dropped=dropped, per_camera={c.name: c.dropped for c in self.channels},
                      results_dropped=self.dropped_results)

    def _report_clock(self, now_ms: float) -> None:
        offset = self.clock.offset_ms
        last = self._last_clock_report
        if self._first_clock_sample_ms is None:
            self._first_clock_sample_ms = now_ms
        since_ms = now_ms - (self._first_clock_sample_ms if last is None else last[0])
        if offset is None or since_ms < CLOCK_REPORT_MIN_S * 1000.0:
            return
        if last is not None and since_ms < CLOCK_REPORT_EVERY_S * 1000.0 \
                and abs(offset - last[1]) < CLOCK_REPORT_CHANGE_MS:
            return
        self._last_clock_report = (now_ms, offset)
        spread = self.clock.spread_ms
        self.emit("camera_clock", "cameras: capture times from the autopilot clock, offset estimated from "
                  "telemetry arrival times" if last is None else None,
                  offset_ms=round(offset, 1), spread_ms=None if spread is None else round(spread, 1),
                  samples=self.clock.samples)

    # ------------------------------------------------------------------ the threads' side
    def autopilot_ms_at(self, monotonic_ms: float) -> int | None:
        with self.cond:
            return self.clock.autopilot_ms(monotonic_ms)

    def wait_for_autopilot_time(self, autopilot_ms: int) -> bool:
        """Block until the autopilot's time reaches autopilot_ms (False: stopping)."""
        with self.cond:
            while not self.stopping.is_set():
                if self._latest_ap_ms is not None and self._latest_ap_ms >= autopilot_ms:
                    return True
                self.cond.wait(0.5)
        return False

    def offer(self, channel: CameraChannel, frame: Frame) -> None:
        with self.cond:
            if channel.pending is not None:
                channel.dropped += 1
            channel.pending = frame
            self.cond.notify_all()

    def _next_frame(self) -> Frame | None:
        with self.cond:
            while not self.stopping.is_set():
                waiting = [c for c in self.channels if c.pending is not None]
                if waiting:
                    channel = min(waiting, key=lambda c: c.pending.capture_time_boot_ms)
                    frame, channel.pending = channel.pending, None
                    return frame
                self.cond.wait(0.5)
        return None

    def _detect_loop(self) -> None:
        try:
            detector = make_detector(self.vision.detector)
        except Exception as exc:   # the detector library is broken: say so, keep the boat running
            self.report("camera_detector_failed", f"cameras: cannot make the tag detector: {exc}",
                        error=f"{type(exc).__name__}: {exc}")
            return
        try:
            while True:
                frame = self._next_frame()
                if frame is None:
                    return
                detected = detect_tags(detector, frame)
                with self.cond:
                    self.detected += 1
                    self.detect_ms_total += detected.detect_ms
                    self._results.append(detected)
                    while len(self._results) > MAX_WAITING_RESULTS:
                        self._results.popleft()
                        self.dropped_results += 1
        finally:
            close = getattr(detector, "close", None)
            if close is not None:
                close()
