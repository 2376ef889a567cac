"""dock_figures (hil_sim/metrics_dock.py) on a hand-made run folder whose answers
are known exactly."""
from __future__ import annotations

import json
import math

import pytest

from hil_sim.metrics_dock import dock_figures
from hil_sim.scenario import load_scenario

SCENARIO = """
name: dock-metrics-test
duration_s: 20
cube: {north_m: 0.0, east_m: 0.0, heading_deg: 180.0}
boats:
  - id: 1
    gps: false
    start: {north_m: -20.0, east_m: 0.0, heading_deg: 0.0}
sensing:
  fidelity: camera
  cameras:
    - {name: front, yaw_deg: 0, hfov_deg: 60, rate_hz: 10}
boat_config:
  mission: {type: dock, standoff_cube_m: [5.0, 0.0], hold_s: 2.0}
end: {when: station_held, radius_m: 1.0, hold_s: 2.0}
metrics: {kind: dock}
"""


def _write_run(tmp_path, gps: bool):
    path = tmp_path / "dock.yaml"
    path.write_text(SCENARIO)
    scenario = load_scenario(str(path))
    out = tmp_path / "run"
    out.mkdir()
    sim, ticks = [], []
    for k in range(101):                       # 0.0 .. 10.0 s
        t = round(k * 0.1, 3)
        near = t >= 5.0
        n = -5.2 if near else -20.0            # near: 0.2 m short of the stand-off point (-5, 0)
        sim.append({"t": t, "boat": 1, "north_m": n, "east_m": 0.0, "heading_rad": 0.0})
        tick = {"type": "tick", "t_s": t, "est_north_m": n + (0.0 if near else 0.3),
                "est_east_m": 0.1 if near else 0.0, "est_heading_rad": 0.01,
                "cube_fixes": [[t, "bearing", "front", 5.0]] if near else [],
                "ewma_north_m": n + 0.2 if near and k % 2 == 0 else None, "ewma_east_m": 0.0}
        if gps:
            tick.update(gps_only_north_m=n + 0.5, gps_only_east_m=0.0,
                        gps_time_s=round(t - t % 0.2, 3), gps_north_m=n + 1.0, gps_east_m=0.0)
        ticks.append(tick)
    (out / "sim.jsonl").write_text("\n".join(json.dumps(r) for r in sim) + "\n")
    lines = [{"type": "start", "boat_id": 1}, {"type": "tick", "t_s": 99.0, "est_north_m": 1e3}]   # an earlier run
    lines += [{"type": "start", "boat_id": 1}] + ticks
    (out / "boat-1.jsonl").write_text("\n".join(json.dumps(r) for r in lines) + "\n{torn")
    return scenario, out


def test_dock_figures_gps_off(tmp_path):
    scenario, out = _write_run(tmp_path, gps=False)
    f = dock_figures(scenario, out)
    assert f["position_rmse_m"] == pytest.approx(0.1)                      # near the cube: 0.1 east
    assert f["position_samples"] == 51
    assert f["position_rmse_all_m"] == pytest.approx(math.sqrt((50 * 0.09 + 51 * 0.01) / 101), abs=1e-4)
    assert f["heading_rmse_deg"] == pytest.approx(math.degrees(0.01), abs=1e-3)
    assert f["hold_rms_m"] == pytest.approx(0.2) and f["hold_window_s"] == 2.0
    assert f["tag_fixes"] == 51
    assert f["cube_in_view_s"] == pytest.approx(10.1)                     # 101 steps of 0.1 s
    assert f["tag_fix_rate_hz"] == pytest.approx(51 / 10.1, abs=1e-3)
    assert f["tag_fix_fraction"] == pytest.approx(51 / 101, abs=1e-4)     # one frame per 0.1 s in view
    assert f["ewma_position_rmse_m"] == pytest.approx(0.2) and f["ewma_coverage"] == pytest.approx(26 / 51, abs=1e-4)
    assert "gps_only_position_rmse_m" not in f


def test_dock_figures_gps_on(tmp_path):
    scenario, out = _write_run(tmp_path, gps=True)
    f = dock_figures(scenario, out)
    assert f["gps_only_position_rmse_m"] == pytest.approx(0.5)
    assert f["gps_raw_position_rmse_m"] == pytest.approx(1.0)
    assert f["gps_only_position_rmse_in_view_m"] == pytest.approx(0.5)
    assert f["position_rmse_in_view_m"] == pytest.approx(f["position_rmse_all_m"])    # in view all along
