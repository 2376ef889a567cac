"""End to end, boat side of the swarm: `scarab swarm` on a small formation
scenario (tests/data/formation-triangle.yaml: three bays from random
starts, GPS off, every compass rotated by its own random angle, the world frame
shifted by hundreds of metres, light wind and current, neighbours only through
the sensor-fidelity perception stream). The boats must form the triangle; the
result is checked from the simulator's truth with onboard.formation.metrics,
not only from metrics.json."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest

from boat_formation_helpers import TRIANGLE_SCENARIO, TRIANGLE_SHAPE
from onboard.formation.metrics import SeparationTracker, convergence_time_s, formation_error
from onboard.formation.shapes import load_shape

pytestmark = pytest.mark.timeout(300)
PORT_BASE = 18550
TOLERANCE_M = 0.1


def _swarm(out, port_base: int, *extra: str, timeout_s: float) -> list[str]:
    """One `scarab swarm` run of the triangle: its sim.jsonl lines but those with a wall-clock field."""
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", str(TRIANGLE_SCENARIO), "--out", str(out),
         "--port-base", str(port_base), "--no-plots", *extra],
        capture_output=True, text=True, timeout=timeout_s)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "Traceback" not in result.stderr
    return [line for line in (out / "sim.jsonl").read_text().splitlines() if "wall" not in line]


@pytest.fixture(scope="module")
def triangle(tmp_path_factory):
    """The triangle run to convergence, which both tests below read."""
    out = tmp_path_factory.mktemp("triangle") / "run"
    return out, _swarm(out, PORT_BASE, timeout_s=280)


def test_three_blind_boats_form_the_triangle(triangle):
    out, _ = triangle

    # --- the truth, scored here from sim.jsonl
    shape = load_shape(TRIANGLE_SHAPE)
    frames: dict[float, dict[int, tuple[float, float]]] = {}
    start = None
    for line in (out / "sim.jsonl").read_text().splitlines():
        record = json.loads(line)
        if record.get("event") == "start":
            start = record
        if "boat" in record and "north_m" in record:
            frames.setdefault(record["t"], {})[record["boat"]] = (record["north_m"], record["east_m"])
    assert start is not None and all(b["gps"] is False for b in start["boats"])
    times = sorted(t for t, f in frames.items() if len(f) == shape.n)
    e_f = [formation_error([frames[t][b] for b in shape.ids], shape).e_f_m for t in times]
    tracker = SeparationTracker(hull_radius_m=0.6)
    for t in times:
        tracker.update([frames[t][b] for b in shape.ids])
    e_t = convergence_time_s(times, e_f, TOLERANCE_M)
    first = frames[times[0]]
    assert min(math.dist(first[1], p) for p in first.values() if p != first[1]) > 4.0  # really spread out
    assert e_f[0] > 3.0                                  # far from the shape at the start
    assert e_t is not None and e_t < 90.0, (e_t, e_f[::50])
    assert e_f[-1] < TOLERANCE_M
    assert tracker.collisions == 0 and tracker.min_separation_m > 0.0
    # the world is shifted by (250, -130) m: the swarm formed out there, not at the origin
    assert all(math.hypot(n - 250.0, e + 130.0) < 30.0 for n, e in frames[times[-1]].values())

    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["converged"] is True and metrics["ended_by"] == "converged", metrics
    assert metrics["collisions"] == 0 and metrics["e_f_final_m"] < TOLERANCE_M

    # --- the boats: formation ticks, no position ever, neighbours from the stream
    for boat_id in shape.ids:
        records = [json.loads(line) for line in (out / f"boat-{boat_id}.jsonl").read_text().splitlines()]
        ticks = [r for r in records if r["type"] == "tick"]
        active = [t for t in ticks if t["phase"] == "formation"]
        assert len(active) > 100
        assert all(t["mission_type"] == "formation" and "north_m" not in t for t in ticks)
        # (the simulator closes the stream as it stops, a tick or two before the boat stops)
        assert all(t["perception"] == "connected" for t in active[:-3])
        others = sorted(set(shape.ids) - {boat_id})
        assert sum(t["neighbours"] == others for t in active) > 0.8 * len(active)
        assert {t["formation_mode"] for t in active} <= {"formation", "join", "search", "deflected",
                                                         "hold", "blocked", "escape", "separating",
                                                         "no_neighbours"}
        events = [r["event"] for r in records if r["type"] == "event"]
        assert "perception_connected" in events and "perception_corrupt" not in events


def test_two_runs_of_the_same_seed_are_identical(triangle, tmp_path):
    """The determinism contract end to end: the records each tick uses do not depend
    on how the event loop happened to serve the TCP and UDP sockets, so two runs
    give the same truth, step for step. The second run is the first 15 s of the
    same seed (on other ports): the converged run's first 15 s, line for line."""
    _, full = triangle
    short = _swarm(tmp_path / "short", PORT_BASE + 300, "--duration", "15", timeout_s=200)
    assert len(short) > 3 * 140
    assert short == full[:len(short)]
