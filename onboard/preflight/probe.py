"""What `scarab preflight` measures: the autopilot over the boat's own link (as a
ground station, with the parameter reader `scarab params` uses), and the camera
frames the boat's perception stream delivers. Blocking on purpose: a command-line
tool run before the boat process starts, not the boat process.

Cameras. Today a boat's frames come over its perception stream (the simulator,
or a camera service on the boat), so that is what is probed: every `frame` packet
is decoded as the boat process decodes it (the calibration travels with the
frame), counted per camera, and run through the boat's vision pipeline to look
for a cube fix. When the boat config names camera sources itself
(onboard/perception/sources.py), `probe_cameras` is the one place to open each
of them instead and fill the same `PerceptionSample`.
"""
from __future__ import annotations

import socket
import time
from dataclasses import dataclass, field
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink2

from onboard.perception.config import parse_tcp_url
from onboard.perception.frame import FrameError, frame_from_packet
from onboard.perception.wire import PacketDecoder, WireError
from onboard.preflight.checks import CameraSample, PerceptionSample

SETTLE_S = 0.5                  # streams take this long to come at the asked rate
FRAMES_TO_DETECT_PER_CAMERA = 3


@dataclass
class LinkSample:
    sysid: int | None = None
    heartbeat: Any = None
    counts: dict[str, int] = field(default_factory=dict)
    window_s: float = 0.0
    latest: dict[str, Any] = field(default_factory=dict)    # newest message of each type
    utc_offset_s: float | None = None     # autopilot UTC - boat computer UTC, when it has GPS time

    def rate_hz(self, kind: str) -> float:
        return self.counts.get(kind, 0) / self.window_s if self.window_s > 0 else 0.0


def ask_streams(link, rates_hz: dict[str, float]) -> None:
    """MAV_CMD_SET_MESSAGE_INTERVAL for each message, as the boat process asks."""
    for name, rate in rates_hz.items():
        msg_id = getattr(mavlink2, f"MAVLINK_MSG_ID_{name}")
        link.conn.mav.command_long_send(link.target_system, link.target_component,
                                        mavlink2.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msg_id,
                                        int(round(1e6 / rate)), 0, 0, 0, 0, 0)


def sample_link(link, rates_hz: dict[str, float], sample_s: float) -> LinkSample:
    """Ask for the streams, let them settle, then count what arrives for sample_s."""
    out = LinkSample(sysid=link.target_system)
    ask_streams(link, rates_hz)
    for msg in link.messages(link.clock() + SETTLE_S):
        out.latest[msg.get_type()] = msg
    start = link.clock()
    for msg in link.messages(start + sample_s):
        kind = msg.get_type()
        if msg.get_srcComponent() != link.target_component and kind != "HEARTBEAT":
            continue
        out.counts[kind] = out.counts.get(kind, 0) + 1
        out.latest[kind] = msg
        if kind == "HEARTBEAT" and msg.get_srcComponent() == link.target_component:
            out.heartbeat = msg
        if kind == "SYSTEM_TIME" and msg.time_unix_usec > 0:
            out.utc_offset_s = msg.time_unix_usec / 1e6 - time.time()
    out.window_s = link.clock() - start
    return out


def probe_cameras(url: str, sample_s: float, vision_config: Any = None, own_boat_id: int | None = None,
                  detect_cube: bool = False) -> PerceptionSample:
    """Listen to the perception stream for sample_s: frames per camera, observation packets."""
    try:
        host, port = parse_tcp_url(url)
        sock = socket.create_connection((host, port), timeout=3.0)
    except (OSError, ValueError) as exc:
        return PerceptionSample(connected=False, error=getattr(exc, "strerror", None) or str(exc))
    sample = PerceptionSample(connected=True)
    decoder = PacketDecoder()
    to_detect: dict[str, list] = {}
    start = time.monotonic()
    try:
        while (left := start + sample_s - time.monotonic()) > 0:
            sock.settimeout(min(left, 0.2))
            try:
                data = sock.recv(1 << 20)
            except socket.timeout:
                continue
            if not data:
                sample.error = "closed by the other end"
                break
            for packet in decoder.feed(data):
                if packet.kind == "observations":
                    sample.observations += 1
                elif packet.kind == "frame":
                    _count_frame(sample, packet, to_detect)
    except (OSError, WireError) as exc:
        sample.error = str(exc)
    finally:
        sock.close()
    sample.window_s = time.monotonic() - start
    if detect_cube and to_detect:
        _look_for_the_cube(sample, to_detect, vision_config, own_boat_id)
    return sample


def _count_frame(sample: PerceptionSample, packet, to_detect: dict[str, list]) -> None:
    name = str(packet.header.get("camera", "?"))
    cam = sample.cameras.setdefault(name, CameraSample())
    cam.frames += 1
    try:
        frame = frame_from_packet(packet)
    except FrameError as exc:
        cam.bad_frames += 1
        cam.last_error = str(exc)
        return
    k = frame.camera.intrinsics
    cam.calibration = f"{k.width_px}x{k.height_px} fx {k.fx_px:.0f}"
    frames = to_detect.setdefault(name, [])
    frames.append(frame)
    del frames[:-FRAMES_TO_DETECT_PER_CAMERA]


def _look_for_the_cube(sample: PerceptionSample, frames: dict[str, list], vision_config: Any,
                       own_boat_id: int | None) -> None:
    from onboard.perception.pose import Attitude
    from onboard.perception.vision import VisionConfig, VisionPipeline
    pipeline = VisionPipeline(vision_config or VisionConfig(), own_boat_id=own_boat_id)
    try:
        for name, recent in frames.items():
            for frame in recent:
                if pipeline.process(frame, Attitude(0.0, 0.0, 0.0)).cube_fix is not None:
                    sample.cameras[name].cube_fixes += 1
    finally:
        pipeline.close()
