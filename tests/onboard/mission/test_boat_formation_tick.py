"""The formation tick of the real boat process (BoatProcess, in this test's event
loop) against a scripted autopilot on a real UDP socket and a scripted
perception stream on a real TCP socket, stepped like the simulator's lockstep:
each step writes the observation packet, then the autopilot's telemetry (no
LOCAL_POSITION_NED ever: no GPS), then waits for the boat's command.

Checks: ticks run on ATTITUDE alone; every tick uses the packet written before
its telemetry (drain at tick start); records are turned by the boat's own turn
since capture; a compass offset changes no command; neighbours that vanish
give `no_neighbours` and the neutral command; the log's formation fields."""
from __future__ import annotations

import asyncio
import json
import math

import pytest

from boat_formation_helpers import formation_config, triangle_gains
from scripted_autopilot import ScriptedAutopilot as _ScriptedAutopilot, boat_on_loopback
from onboard.perception.wire import encode_packet

pytestmark = pytest.mark.timeout(60)

BOAT = 2
# Where boats 1 and 3 are relative to boat 2, world NED (north_m, east_m): not the
# triangle, so the law wants to move.
NEIGHBOURS_NE = {1: (3.5, 1.0), 3: (-1.0, 4.0)}


def body(dn, de, heading):
    return (math.cos(heading) * dn + math.sin(heading) * de, -math.sin(heading) * dn + math.cos(heading) * de)


def true_heading(k: int) -> float:
    """The boat turns to starboard at 0.3 rad/s: records need the turn compensation."""
    return math.remainder(0.4 + 0.03 * k, math.tau)


class ScriptedAutopilot(_ScriptedAutopilot):
    """sysid 2 / compid 1 over UDP: HEARTBEAT (MANUAL, armed) and ATTITUDE only."""

    def __init__(self):
        super().__init__(BOAT)

    def telemetry(self, t_ms: int, yaw: float, yaw_rate: float) -> bytes:
        return self.heartbeat() + self.attitude(t_ms, yaw, yaw_rate)


async def run_boat(tmp_path, gains, compass_offset_rad: float, steps: int, silent_from: int | None = None):
    loop = asyncio.get_running_loop()
    autopilot = ScriptedAutopilot()
    log_path = tmp_path / f"boat-{compass_offset_rad:+.2f}.jsonl"

    def config(autopilot_url, perception_url):
        return formation_config(gains, boat_id=BOAT,
                                autopilot={"url": autopilot_url, "manage_mode": False, "auto_arm": False},
                                perception={"url": perception_url}, log={"path": str(log_path)})

    commands = []
    async with boat_on_loopback(config, log_path, autopilot) as conn:
        for k in range(steps):
            t_ms = 1000 + 100 * k
            if k > 0 and (silent_from is None or k < silent_from):
                # captured one step ago, delivered now (the simulator's 0.1 s latency)
                then = true_heading(k - 1)
                records = [{"neighbour_id": j, "tag_id": 10 * j, "x_fwd_m": x, "y_stbd_m": y,
                            "cov_m2": [1e-4, 0.0, 1e-4]}
                           for j, (x, y) in ((j, body(*ne, then)) for j, ne in NEIGHBOURS_NE.items())]
                conn.sendall(encode_packet({"type": "observations", "time_boot_ms": t_ms - 100,
                                            "records": records}))
            # ... and straight after, without yielding to the loop, the telemetry
            yaw = math.remainder(true_heading(k) + compass_offset_rad, math.tau)
            autopilot.sock.sendto(autopilot.telemetry(t_ms, yaw, 0.3), autopilot.boat_addr)
            rc = await autopilot.receive(loop, "RC_CHANNELS_OVERRIDE")
            commands.append((rc.chan1_raw, rc.chan3_raw))
    ticks = [json.loads(line) for line in log_path.read_text().splitlines() if '"tick"' in line]
    return commands, ticks


@pytest.fixture(scope="module")
def gains(tmp_path_factory):
    return triangle_gains(tmp_path_factory.mktemp("gains"))


def test_ticks_on_attitude_alone_use_the_packet_sent_before_and_compensate_the_turn(tmp_path, gains):
    steps = 30
    commands, ticks = asyncio.run(run_boat(tmp_path, gains, 0.0, steps))
    assert [round(t["t_s"] * 1000) for t in ticks] == [1000 + 100 * k for k in range(steps)]
    assert all(t["ready"] and t["mission_type"] == "formation" for t in ticks)
    assert ticks[0]["neighbours"] == [] and ticks[0]["formation_mode"] == "no_neighbours"
    for k, tick in enumerate(ticks[1:], start=1):
        # the packet written just before this tick's telemetry is in this tick
        assert tick["neighbours"] == [1, 3], k
        assert tick["obs_age_s"] == pytest.approx(0.1)
        # records captured at heading(k-1), turned to heading(k): the truth now
        for j, (x, y) in zip(tick["neighbours"], tick["neighbour_body_m"]):
            want = body(*NEIGHBOURS_NE[j], true_heading(k))
            assert (x, y) == pytest.approx(want, abs=2e-3), (k, j)
        assert tick["formation_mode"] in ("formation", "deflected", "hold")
        assert tick["heading_cmd_rad"] == pytest.approx(
            math.remainder(tick["heading_rad"] + tick["heading_rel_rad"], math.tau), abs=1e-4)
        # steering turns towards heading_rel (steer_throttle, starboard positive)
        if abs(tick["heading_rel_rad"]) > 0.2:
            assert math.copysign(1, tick["steering"]) == math.copysign(1, tick["heading_rel_rad"])
        assert not {"north_m", "east_m", "vel_north_mps", "vel_east_mps"} & set(tick)   # no position used
        assert tick["perception"] == "connected"
    assert commands[0] == (1500, 1500)                   # nobody seen yet: neutral
    assert any(c != (1500, 1500) for c in commands[1:])


def test_a_rotated_compass_changes_no_command(tmp_path, gains):
    """The boat's heading reference rotated by 2.1 rad: every command identical."""
    plain, _ = asyncio.run(run_boat(tmp_path, gains, 0.0, 15))
    rotated, ticks = asyncio.run(run_boat(tmp_path, gains, 2.1, 15))
    assert plain == rotated
    assert any(abs(t["heading_rad"] - math.remainder(true_heading(k) + 2.1, math.tau)) < 1e-4
               for k, t in enumerate(ticks))


def test_neighbours_that_vanish_give_no_neighbours_and_the_neutral_command(tmp_path, gains):
    commands, ticks = asyncio.run(run_boat(tmp_path, gains, 0.0, 20, silent_from=8))
    # last packet at step 7 (captured at step 6): kept while at most 0.5 s old
    by_step = {round((t["t_s"] * 1000 - 1000) / 100): t for t in ticks}
    assert by_step[11]["neighbours"] == [1, 3]           # 0.5 s old: still used
    assert by_step[12]["neighbours"] == []               # 0.6 s: gone
    for k in range(12, 20):
        assert by_step[k]["neighbours"] == []
        # the law may still steer clear of where it last saw them for a moment
        # (ControlParams.obstacle_hold_s), then the boat holds still
        assert by_step[k]["formation_mode"] in ("join", "no_neighbours")
    for k in range(16, 20):
        assert by_step[k]["formation_mode"] == "no_neighbours"
        assert by_step[k]["speed_cmd_mps"] == 0.0 and by_step[k]["heading_cmd_rad"] is None
        assert commands[k] == (1500, 1500)
