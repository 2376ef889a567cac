"""Dock figures for metrics.json: how well the boat knew where
it was (its EKF estimate from its own log against the simulator's truth) and how
well it held the stand-off point (truth alone). Computed from the run folder
and the scenario, so any dock run can be re-scored.

    dock_figures(scenario, out_dir) -> dict

Definitions (docs/docking.md):

- `position_rmse_m`: RMS of |EKF estimate - truth| over the control ticks at
  which the boat was within `near_cube_m` (15 m) of the cube centre (truth), matched
  by time (tick time on the boat clock = simulator time; the log's `t` and the
  tick's `t_s` are both whole milliseconds). `position_rmse_all_m`: every tick
  with an estimate.
- `hold_rms_m`: RMS of the true distance to the stand-off point over the last
  `end.hold_s` of the run (the hold window of the `station_held` end condition).
- `tag_fix_rate_hz`: cube fixes (frames that gave a fix, counted at their
  capture time) per second of the time the cube was in view - its centre inside
  the horizontal field of view of at least one camera and within `view_range_m`
  (50 m) of it, from truth and the scenario's camera rig. `tag_fix_fraction`:
  fixes per frame captured with the cube in that camera's view.
  `tag_fix_rate_run_hz`: fixes per second of the whole run.
- `ewma_position_rmse_m`: the paper's EWMA baseline, over the same near-cube
  ticks at which it had an estimate (it has none more than max_age_s after the
  last fix; `ewma_coverage` is the fraction of those ticks it covered).
- with GPS: `gps_only_position_rmse_m` (the same EKF fed IMU + GPS only, run
  beside the fused one on the boat) over the same near-cube ticks,
  `gps_raw_position_rmse_m` (each raw GNSS fix against the truth at its time),
  and both fused and GPS-only over the ticks with the cube in view
  (`position_rmse_in_view_m`, `gps_only_position_rmse_in_view_m`).
"""
from __future__ import annotations

import math
from pathlib import Path
from typing import Any

from hil_sim.run_log import read_run_log
from onboard.boat_log import read_records
from hil_sim.scenario import Scenario, standoff_point_ned

NEAR_CUBE_M = 15.0
VIEW_RANGE_M = 50.0


def _rms(values: list[float]) -> float | None:
    return round(math.sqrt(sum(v * v for v in values) / len(values)), 4) if values else None


def _percentile(values: list[float], q: float) -> float | None:
    if not values:
        return None
    ordered = sorted(values)
    return round(ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))], 4)


def read_boat_log(path: Path) -> tuple[dict[str, Any] | None, list[dict[str, Any]]]:
    """(start record, ticks) after the last `start` of a boat's JSON-lines log."""
    start, ticks = None, []
    if not path.exists():
        return None, []
    for record in read_records(path):
        if record.get("type") == "start":
            start, ticks = record, []
        elif record.get("type") == "tick":
            ticks.append(record)
    return start, ticks


def _cameras(scenario: Scenario):
    """(name, body x, body y, mount yaw, half hfov, rate_hz, phase_s) of the rig."""
    from hil_sim.camera.rig_config import camera_rig_spec
    if scenario.sensing.get("fidelity") != "camera":
        return []
    out = []
    for rig_camera in camera_rig_spec(scenario.sensing).cameras:
        cam = rig_camera.camera
        k = cam.intrinsics
        half = math.atan2(k.width_px / 2.0, k.fx_px)
        out.append((cam.name, cam.mount.x_m, cam.mount.y_m, cam.mount.yaw_rad, half, rig_camera.rate_hz,
                    rig_camera.phase_s))
    return out


def _in_view(camera, truth: dict[str, Any], cube_ne: tuple[float, float]) -> bool:
    _, x, y, yaw, half, _, _ = camera
    h = truth["heading_rad"]
    c, s = math.cos(h), math.sin(h)
    cam_n = truth["north_m"] + c * x - s * y
    cam_e = truth["east_m"] + s * x + c * y
    dn, de = cube_ne[0] - cam_n, cube_ne[1] - cam_e
    if math.hypot(dn, de) > VIEW_RANGE_M:
        return False
    relative = math.atan2(de, dn) - (h + yaw)
    return abs(math.atan2(math.sin(relative), math.cos(relative))) <= half


def _boat_figures(scenario: Scenario, spec, steps: list[dict], ticks: list[dict]) -> dict[str, Any]:
    cube = scenario.cube
    cube_ne = (float(cube.get("north_m", 0.0)), float(cube.get("east_m", 0.0)))
    truth = {int(round(s["t"] * 1000)): s for s in steps if s["boat"] == spec.boat_id}
    times = sorted(truth)
    if not times:
        return {"position_rmse_m": None, "hold_rms_m": None, "tag_fix_rate_hz": None}
    cameras = _cameras(scenario)

    def truth_at(t_s: float) -> dict | None:
        return truth.get(int(round(t_s * 1000)))

    def near_cube(tr) -> bool:
        return math.hypot(tr["north_m"] - cube_ne[0], tr["east_m"] - cube_ne[1]) <= NEAR_CUBE_M

    def in_view_any(tr) -> bool:
        return any(_in_view(c, tr, cube_ne) for c in cameras)

    err_near, err_all, err_view = [], [], []
    gps_near, gps_view, ewma_near = [], [], []
    heading_err_near = []
    near_ticks = 0
    first_estimate_s = None
    for tick in ticks:
        tr = truth_at(tick["t_s"])
        if tr is None or tick.get("est_north_m") is None:
            continue
        if first_estimate_s is None:
            first_estimate_s = tick["t_s"]
        err = math.hypot(tick["est_north_m"] - tr["north_m"], tick["est_east_m"] - tr["east_m"])
        err_all.append(err)
        near = near_cube(tr)
        view = bool(cameras) and in_view_any(tr)
        if near:
            near_ticks += 1
            err_near.append(err)
            if tick.get("est_heading_rad") is not None:
                d = tick["est_heading_rad"] - tr["heading_rad"]
                heading_err_near.append(math.degrees(math.atan2(math.sin(d), math.cos(d))))
            if tick.get("ewma_north_m") is not None:
                ewma_near.append(math.hypot(tick["ewma_north_m"] - tr["north_m"],
                                            tick["ewma_east_m"] - tr["east_m"]))
        if tick.get("gps_only_north_m") is not None:
            gerr = math.hypot(tick["gps_only_north_m"] - tr["north_m"], tick["gps_only_east_m"] - tr["east_m"])
            if near:
                gps_near.append(gerr)
            if view:
                gps_view.append(gerr)
                err_view.append(err)
    # raw GNSS fixes, once each, against the truth at their time
    raw_gps, seen = [], set()
    for tick in ticks:
        t = tick.get("gps_time_s")
        if t is None or t in seen:
            continue
        seen.add(t)
        tr = truth_at(t)
        if tr is not None:
            raw_gps.append(math.hypot(tick["gps_north_m"] - tr["north_m"], tick["gps_east_m"] - tr["east_m"]))

    # hold: truth only, over the last end.hold_s of the run
    end_ms = times[-1]
    hold_window_ms = int(round(scenario.end.hold_s * 1000))
    standoff = spec.boat_config.get("mission", {}).get("standoff_cube_m")
    hold = []
    if standoff is not None:
        sn, se = standoff_point_ned(cube, standoff)
        hold = [math.hypot(truth[t]["north_m"] - sn, truth[t]["east_m"] - se)
                for t in times if t >= end_ms - hold_window_ms]

    # tag fixes: per camera, at their capture instants
    fixes = [f for tick in ticks for f in (tick.get("cube_fixes") or [])]
    run_s = (times[-1] - times[0]) / 1000.0
    step_s = scenario.control_period_s
    in_view_s = sum(step_s for t in times if in_view_any(truth[t])) if cameras else None
    frames_in_view = fixes_in_view = 0
    for camera in cameras:
        name, *_, rate_hz, phase_s = camera
        k = 0
        while True:
            capture_s = phase_s + k / rate_hz
            k += 1
            if capture_s * 1000 > end_ms:
                break
            tr = truth_at(capture_s)
            if tr is not None and _in_view(camera, tr, cube_ne):
                frames_in_view += 1
        fixes_in_view += sum(1 for f in fixes if f[2] == name and truth_at(f[0]) is not None
                             and _in_view(camera, truth_at(f[0]), cube_ne))
    figures = {
        "position_rmse_m": _rms(err_near),
        "position_p95_m": _percentile(err_near, 0.95),
        "position_max_m": round(max(err_near), 4) if err_near else None,
        "position_samples": len(err_near),
        "position_rmse_all_m": _rms(err_all),
        "heading_rmse_deg": _rms(heading_err_near),
        "first_estimate_s": first_estimate_s,
        "near_cube_m": NEAR_CUBE_M,
        "hold_rms_m": _rms(hold),
        "hold_max_m": round(max(hold), 4) if hold else None,
        "hold_window_s": scenario.end.hold_s,
        "tag_fixes": len(fixes),
        "tag_fix_rate_hz": round(len(fixes) / in_view_s, 3) if in_view_s else None,
        "tag_fix_rate_run_hz": round(len(fixes) / run_s, 3) if run_s > 0 else None,
        "tag_fix_fraction": round(fixes_in_view / frames_in_view, 4) if frames_in_view else None,
        "cube_in_view_s": None if in_view_s is None else round(in_view_s, 1),
        "ewma_position_rmse_m": _rms(ewma_near),
        "ewma_coverage": round(len(ewma_near) / near_ticks, 4) if near_ticks else None,
    }
    if raw_gps or gps_near or gps_view:
        figures.update({
            "gps_only_position_rmse_m": _rms(gps_near),
            "gps_raw_position_rmse_m": _rms(raw_gps),
            "position_rmse_in_view_m": _rms(err_view),
            "gps_only_position_rmse_in_view_m": _rms(gps_view),
            "in_view_samples": len(err_view),
        })
    return figures


def dock_figures(scenario: Scenario, out_dir: Path) -> dict[str, Any]:
    """The dock figures of a run folder (module doc). One dock boat: its figures at
    the top level; several: the worst of each under the same keys and `per_boat`."""
    out_dir = Path(out_dir)
    steps, _ = read_run_log(out_dir / "sim.jsonl")
    per_boat = {}
    for spec in scenario.boats:
        if spec.boat_config.get("mission", {}).get("type") != "dock":
            continue
        _, ticks = read_boat_log(out_dir / f"boat-{spec.boat_id}.jsonl")
        per_boat[spec.boat_id] = _boat_figures(scenario, spec, steps, ticks)
    if not per_boat:
        return {"position_rmse_m": None, "hold_rms_m": None, "tag_fix_rate_hz": None}
    if len(per_boat) == 1:
        return next(iter(per_boat.values()))
    worst: dict[str, Any] = {}
    for key in ("position_rmse_m", "position_rmse_all_m", "hold_rms_m", "ewma_position_rmse_m",
                "gps_only_position_rmse_m"):
        values = [f[key] for f in per_boat.values() if f.get(key) is not None]
        worst[key] = max(values) if values else None
    rates = [f["tag_fix_rate_hz"] for f in per_boat.values() if f.get("tag_fix_rate_hz") is not None]
    worst["tag_fix_rate_hz"] = min(rates) if rates else None
    worst["per_boat"] = {str(k): v for k, v in per_boat.items()}
    return worst
