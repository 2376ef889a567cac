"""An independent MAVLink implementation (MAVSDK 4.x, its C++ core through the
`mavsdk.asyncio` ctypes binding) accepts the emulator as an ArduPilot autopilot.

MAVSDK 4.x has no separate mavsdk_server: the library is loaded in-process and
connects with `udpout://HOST:PORT` (it sends first, the emulator answers the peer).
"""
import asyncio
import json
import math
import time

import pytest

from hil_sim.autopilot.geo import ned_to_latlon
from udp_harness import Harness

mavsdk = pytest.importorskip("mavsdk")

HOME_LAT, HOME_LON, HOME_ALT = 47.3977, 8.5456, 400.0
START_N, START_E, START_HDG = 12.0, -7.0, 30.0


def read_truth(path):
    rows = [json.loads(line) for line in path.read_text().splitlines() if line.strip()]
    assert rows, "harness wrote no truth"
    return rows


async def first(agen, timeout=5.0):
    async def _get():
        async for item in agen:
            return item
    return await asyncio.wait_for(_get(), timeout)


@pytest.mark.timeout(90)
def test_mavsdk_sees_ardupilot_reads_truth_arms_and_sets_guided(tmp_path):
    from mavsdk.asyncio import Autopilot, ComponentType, Configuration, Mavsdk
    from mavsdk.asyncio.plugins.action.action import ActionAsync
    from mavsdk.asyncio.plugins.info.info import InfoAsync
    from mavsdk.asyncio.plugins.mavlink_direct.mavlink_direct import MavlinkDirectAsync
    from mavsdk.asyncio.plugins.param.param import ParamAsync
    from mavsdk.asyncio.plugins.telemetry.telemetry import TelemetryAsync
    from mavsdk.plugins.mavlink_direct import MavlinkMessage
    from mavsdk.plugins.telemetry import FlightMode

    truth_path = tmp_path / "truth.jsonl"
    h = Harness("--lat", str(HOME_LAT), "--lon", str(HOME_LON), "--alt", str(HOME_ALT),
                "--north", str(START_N), "--east", str(START_E), "--heading-deg", str(START_HDG),
                truth_out=truth_path)

    async def scenario():
        cfg = Configuration.create_with_component_type(ComponentType.GROUND_STATION)
        async with Mavsdk(cfg) as m:
            await m.add_any_connection(f"udpout://127.0.0.1:{h.port}")
            system = await m.first_autopilot(timeout_s=10.0)
            assert system is not None, "mavsdk found no autopilot"
            assert await system.autopilot_type() == Autopilot.ARDUPILOT
            assert await system.get_system_id() == 1

            version = await InfoAsync(system).get_version()
            assert (version.flight_sw_major, version.flight_sw_minor) == (4, 5)

            tel = TelemetryAsync(system)
            pos = await first(tel.subscribe_position())
            att = await first(tel.subscribe_attitude_euler())
            truth = read_truth(truth_path)[-1]
            lat, lon = ned_to_latlon(HOME_LAT, HOME_LON, truth["north_m"], truth["east_m"])
            assert (truth["north_m"], truth["east_m"]) == pytest.approx((START_N, START_E), abs=0.01)
            # 1e-5 deg ~ 1 m
            assert pos.latitude_deg == pytest.approx(lat, abs=5e-6)
            assert pos.longitude_deg == pytest.approx(lon, abs=5e-6)
            assert pos.absolute_altitude_m == pytest.approx(HOME_ALT, abs=0.1)
            assert att.yaw_deg == pytest.approx(math.degrees(truth["heading_rad"]), abs=1.0)
            assert abs(att.roll_deg) < 0.5 and abs(att.pitch_deg) < 0.5

            param = ParamAsync(system)
            assert await param.get_param_float("CRUISE_SPEED") == pytest.approx(1.5)
            assert await param.get_param_int("FRAME_CLASS") == 2

            assert await first(tel.subscribe_flight_mode()) == FlightMode.MANUAL
            await ActionAsync(system).arm()
            assert await first(tel.subscribe_armed()) is True

            direct = MavlinkDirectAsync(system)
            fields = {"target_system": 1, "target_component": 1, "command": 176, "confirmation": 0,
                      "param1": 1, "param2": 15, "param3": 0, "param4": 0, "param5": 0,
                      "param6": 0, "param7": 0}
            ack = await direct.send_command(MavlinkMessage("COMMAND_LONG", 245, 190, 1, 1,
                                                           json.dumps(fields)))
            assert json.loads(ack.fields_json)["result"] == 0      # MAV_RESULT_ACCEPTED
            deadline = time.monotonic() + 5
            mode = None
            while time.monotonic() < deadline:
                mode = await first(tel.subscribe_flight_mode())
                if mode == FlightMode.OFFBOARD:                     # MAVSDK's name for GUIDED
                    break
            assert mode == FlightMode.OFFBOARD

    try:
        asyncio.run(scenario())
        time.sleep(0.3)
        last = read_truth(truth_path)[-1]
        assert last["mode"] == "GUIDED" and last["armed"] is True
    finally:
        h.close()
