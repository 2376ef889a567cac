"""The four camera degradations in one short swarm run: a boat whose cameras are
heavily degraded loses its neighbours, slows and holds, and takes them up again
when the degradation ends; glare takes only what lies near the sun."""
import json
import math

import pytest
from swarm_runs import run_swarm

from hil_sim.sensing.degraded_sight import glare_blinds

pytestmark = pytest.mark.timeout(600)

START_S, END_S = 30.0, 37.0
SUN_AZIMUTH_DEG = 295.0        # where boat 2 has a neighbour at 30 s (seed 1)


def _ticks(out, boat_id):
    return [json.loads(line) for line in (out / f"boat-{boat_id}.jsonl").read_text().splitlines()
            if line.startswith('{"type":"tick"')]


def _in_the_glare(tick):
    return [n for n, (x, y) in zip(tick["neighbours"], tick["neighbour_body_m"])
            if glare_blinds(10.0, tick["heading_rad"] + math.atan2(y, x) - math.radians(SUN_AZIMUTH_DEG),
                            math.radians(10.0))]


def test_heavy_camera_degradations_blind_a_boat_until_they_end(tmp_path):
    # camera-blackout's world: at 30 s its boats have neighbours a few metres off
    window = f"{START_S:g}:{END_S:g}"
    metrics = run_swarm("camera-blackout", tmp_path, 21450, "--no-plots", "--duration", "40",
                        "--fault", f"sensor_noise:4:{window}:sigma_dn=100",
                        "--fault", f"low_light:5:{window}:light_level=0.02",
                        "--fault", f"dirty_lens:6:{window}:coverage=1",
                        "--fault", f"glare:2:{window}:intensity=10,sun_azimuth_deg={SUN_AZIMUTH_DEG:g}")
    by_kind = {f["kind"]: f for f in metrics["faults"]}
    for kind in ("sensor_noise", "low_light", "dirty_lens"):
        fault = by_kind[kind]
        assert fault["reaction"] == "sight_lost", fault
        assert fault["time_to_react_s"] <= 2.0                  # records' freshness + slow_after_s
        assert END_S - START_S <= fault["time_to_recover_s"] <= END_S - START_S + 1.0, fault
        events = (tmp_path / f"boat-{fault['boat']}.jsonl").read_text()
        assert '"event":"sight_hold"' in events
    # glare: boat 2 keeps what lies away from the sun, loses what lies near it
    ticks = _ticks(tmp_path, 2)
    before = [t for t in ticks if START_S - 2.0 <= t["t_s"] < START_S]
    during = [t for t in ticks if START_S + 1.0 <= t["t_s"] < END_S]
    assert any(_in_the_glare(t) for t in before)
    assert during and not any(_in_the_glare(t) for t in during)
    assert all(t["neighbours"] for t in during)
