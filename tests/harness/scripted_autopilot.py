"""A scripted autopilot for in-process boat tests: a real UDP socket on loopback
that speaks MAVLink 2 as system `boat_id`, component 1. The test decides what
telemetry to send and when; `receive` waits for the boat's next message of a kind."""
from __future__ import annotations

import asyncio
import contextlib
import socket

from pymavlink.dialects.v20 import ardupilotmega as mavlink2


class ScriptedAutopilot:
    def __init__(self, boat_id: int):
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.mav = mavlink2.MAVLink(None, srcSystem=boat_id, srcComponent=1)
        self.parser = mavlink2.MAVLink(None)
        self.parser.robust_parsing = True
        self.boat_addr = None

    def heartbeat(self) -> bytes:
        """An armed ArduPilot boat in MANUAL, packed."""
        return mavlink2.MAVLink_heartbeat_message(
            mavlink2.MAV_TYPE_SURFACE_BOAT, mavlink2.MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavlink2.MAV_MODE_FLAG_SAFETY_ARMED | mavlink2.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED,
            mavlink2.ROVER_MODE_MANUAL, mavlink2.MAV_STATE_ACTIVE, 3).pack(self.mav)

    def attitude(self, t_ms: int, yaw_rad: float, yaw_rate_radps: float = 0.0) -> bytes:
        return mavlink2.MAVLink_attitude_message(t_ms, 0.0, 0.0, yaw_rad, 0.0, 0.0,
                                                 yaw_rate_radps).pack(self.mav)

    async def receive(self, loop, kind: str, timeout_s: float = 5.0):
        async def wait():
            while True:
                data, addr = await loop.sock_recvfrom(self.sock, 65535)
                self.boat_addr = addr
                for msg in self.parser.parse_buffer(data) or []:
                    if msg.get_type() == kind:
                        return msg
        return await asyncio.wait_for(wait(), timeout_s)


@contextlib.asynccontextmanager
async def boat_on_loopback(make_config, log_path, autopilot: ScriptedAutopilot):
    """The real BoatProcess in this event loop, talking to `autopilot` over UDP and to a
    perception server (TCP) on loopback. make_config(autopilot_url, perception_url)
    gives the boat's config mapping. Yields the accepted perception connection once
    the boat has announced itself with a HEARTBEAT; stops the boat and closes every
    socket on the way out."""
    from onboard.app import BoatProcess, JsonLinesLog
    from onboard.config import config_from_mapping
    loop = asyncio.get_running_loop()
    server = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    server.bind(("127.0.0.1", 0))
    server.listen(1)
    server.setblocking(False)
    cfg = config_from_mapping(make_config(f"udpout:127.0.0.1:{autopilot.port}",
                                          f"tcp:127.0.0.1:{server.getsockname()[1]}"), "test")
    log = JsonLinesLog(log_path)
    boat = BoatProcess(cfg, log, loop)
    task = asyncio.create_task(boat.run())
    conn = None
    try:
        conn, _ = await asyncio.wait_for(loop.sock_accept(server), 5.0)
        conn.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
        await autopilot.receive(loop, "HEARTBEAT")          # the boat announced itself
        yield conn
    finally:
        boat.stopping.set()
        await asyncio.wait_for(task, 10.0)
        log.close()
        if conn is not None:
            conn.close()
        server.close()
        autopilot.sock.close()
