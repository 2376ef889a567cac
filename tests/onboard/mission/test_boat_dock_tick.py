"""The dock tick of the real boat process (BoatProcess, in this test's event loop)
against a scripted autopilot on a real UDP socket and a scripted perception
stream of rendered camera frames on a real TCP socket, stepped like the
simulator's lockstep: each step writes the frame captured one step earlier,
then the autopilot's telemetry (ATTITUDE only: no GPS), then waits for the
boat's command.

Checks: every tick processes exactly the frames written before its telemetry
(drain, then every frame, synchronously), stamped with their capture time; the
EKF is fed by them and the IMU and localises the boat; the mission leaves the
search; the log carries the dock fields; a corrupt frame costs a fix, not the
process."""
from __future__ import annotations

import asyncio
import json
import math

import numpy as np
import pytest

from scripted_autopilot import ScriptedAutopilot as _ScriptedAutopilot, boat_on_loopback
from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, cube_object
from onboard.perception.camera_model import default_camera
from onboard.perception.frame import Frame, frame_to_packet_parts
from onboard.perception.tag_layout import CubePlacement
from onboard.perception.wire import encode_packet

pytestmark = pytest.mark.timeout(90)

BOAT = 1
CUBE = CubePlacement(north_m=0.0, east_m=0.0, yaw_rad=math.pi)
TRUTH = (-11.0, 3.0)                       # the boat, still, 11 m south of the cube
HEADING = math.atan2(-TRUTH[1], -TRUTH[0]) + 0.1
CAMERA = default_camera()


class ScriptedAutopilot(_ScriptedAutopilot):
    """HEARTBEAT (MANUAL, armed) and ATTITUDE at 20 Hz, the boat holding its heading."""

    def __init__(self):
        super().__init__(BOAT)

    def telemetry(self, t_ms: int) -> bytes:
        return self.heartbeat() + self.attitude(t_ms - 50, HEADING) + self.attitude(t_ms, HEADING)


def _frame_packet(renderer, rng, capture_ms: int, corrupt: bool = False) -> bytes:
    image = renderer.render(body_pose(TRUTH[0], TRUTH[1], HEADING), [cube_object(CUBE)], 0.0, None, rng)
    header, payload = frame_to_packet_parts(Frame(image, capture_ms, CAMERA))
    if corrupt:
        payload = payload[:1000]               # a truncated image: a bad frame, not a bad stream
    return encode_packet(header, payload)


async def run_boat(tmp_path, steps: int, corrupt_at: int):
    loop = asyncio.get_running_loop()
    autopilot = ScriptedAutopilot()
    log_path = tmp_path / "boat.jsonl"

    def config(autopilot_url, perception_url):
        return {"boat_id": BOAT,
                "autopilot": {"url": autopilot_url, "manage_mode": False, "auto_arm": False},
                "perception": {"url": perception_url},
                "mission": {"type": "dock", "standoff_cube_m": [5.0, 0.0],
                            "cube": {"north_m": 0.0, "east_m": 0.0, "heading_deg": 180.0}},
                "log": {"path": str(log_path)}}

    renderer = CameraRenderer(CAMERA, CameraEffects(), seed=4)
    rng = np.random.default_rng(4)
    async with boat_on_loopback(config, log_path, autopilot) as conn:
        for k in range(steps):
            t_ms = 1000 + 100 * k
            if k > 0:
                # captured one step ago, delivered now, then at once the telemetry
                conn.sendall(_frame_packet(renderer, rng, t_ms - 100, corrupt=(k == corrupt_at)))
            autopilot.sock.sendto(autopilot.telemetry(t_ms), autopilot.boat_addr)
            await autopilot.receive(loop, "RC_CHANNELS_OVERRIDE")
    records = [json.loads(line) for line in log_path.read_text().splitlines()]
    return [r for r in records if r["type"] == "tick"], records


def test_dock_ticks_process_the_frames_sent_before_them_and_localise(tmp_path):
    steps, corrupt_at = 16, 5
    ticks, records = asyncio.run(run_boat(tmp_path, steps, corrupt_at))
    assert [round(t["t_s"] * 1000) for t in ticks] == [1000 + 100 * k for k in range(steps)]
    assert all(t["mission_type"] == "dock" and t["ready"] for t in ticks)
    assert ticks[0]["frames"] == 0 and ticks[0]["phase"] == "search" and ticks[0]["est_north_m"] is None
    for k, tick in enumerate(ticks[1:], start=1):
        assert tick["frames"] == 1, k                        # the frame written before this telemetry
        if k == corrupt_at:
            assert tick["cube_fixes"] == []
        else:
            (capture_s, method, camera, range_m), = tick["cube_fixes"]
            assert capture_s == pytest.approx(tick["t_s"] - 0.1)   # stamped at capture, not arrival
            assert camera == "front" and 10.0 < range_m < 12.0
    last = ticks[-1]
    assert math.hypot(last["est_north_m"] - TRUTH[0], last["est_east_m"] - TRUTH[1]) < 0.15
    assert last["est_sigma_m"] < 0.3
    assert last["cube_fix_total"] == steps - 2
    assert last["phase"] in ("approach", "reacquire") and "search" not in [t["phase"] for t in ticks[2:]]
    assert last["gps_fixes"] == 0 and last["gps_only_north_m"] is None
    assert last["ewma_north_m"] == pytest.approx(TRUTH[0], abs=0.3)
    start = next(r for r in records if r["type"] == "start")
    assert start["mission_type"] == "dock" and start["standoff_ned_m"] == pytest.approx([-5.0, 0.0])
    shutdown = next(r for r in records if r.get("event") == "shutdown")
    assert shutdown["frames"] == steps - 1 and shutdown["bad_frames"] == 1 and shutdown["cube_fixes"] == steps - 2
