"""`scarab bench tags --out DIR`: AprilTag detection and pose accuracy against
range and view angle, on the default camera (1280 x 720, 60 deg horizontal
field of view, 0.6 m tags on the docking cube).

For each detector (apriltag3, aruco), range (2..40 m) and view angle (0 and 45
deg between the line of sight and tag 0's normal) it renders N frames with
seeded sensor noise and a little jitter of the boat's pose (so sub-pixel phases
differ), runs the detector and the cube localiser exactly as the boat does, and
compares with the truth:
- detection_rate: frames in which tag 0 (the tag at that range) was found;
- range_error_*_pct: | |t_cam_tag0| - true range | / true range;
- boat_position_error_*_m: the cube fix (the boat's body origin, with the
  localiser's own switch between its `pose` and `bearing` methods) against truth;
  *_pose_* and *_bearing_* give each method's error on the same frames;
- heading_error_pose_median_deg: the heading the tags give (pose method);
- ms_per_frame: the detector's wall time per frame on this process (one thread).
The compass the bearing method leans on is simulated as truth + N(0, 1 deg).
Writes DIR/tags.json (one row per cell) and DIR/tags_decimate.json (AprilTag 3's
quad_decimate trade-off), and prints both tables.
"""
from __future__ import annotations

import json
import math
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.scene import body_pose, cube_object
from onboard.progress import ProgressLine
from onboard.perception.camera_model import CameraInfo, default_camera
from onboard.perception.cube import CORNER_SD_PX_BY_DETECTOR, CubeLocaliser, FixNoiseModel
from onboard.perception.detector import DetectorConfig, make_detector
from onboard.angles import wrap_pi
from onboard.perception.geometry import Pose
from onboard.perception.pose import Attitude
from onboard.perception.tag_layout import CubePlacement, cube_layout

RANGES_M = (2.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0)
VIEW_ANGLES_DEG = (0.0, 45.0)
DETECTORS = ("apriltag3", "aruco")
FRAMES_PER_CELL = 30
QUICK_FRAMES_PER_CELL = 3
COMPASS_SD_RAD = math.radians(1.0)
POSITION_JITTER_M = 0.05
AIM_JITTER_RAD = math.radians(3.0)
DECIMATE_VALUES = (1.0, 1.5, 2.0, 3.0)
DECIMATE_RANGES_M = (10.0, 20.0, 30.0, 40.0)


@dataclass(frozen=True)
class BenchSetup:
    camera: CameraInfo
    placement: CubePlacement
    effects: CameraEffects
    seed: int = 1


def default_setup(seed: int = 1) -> BenchSetup:
    return BenchSetup(default_camera(), CubePlacement(), CameraEffects(), seed)


def boat_pose_for_view(setup: BenchSetup, range_m: float, view_deg: float, rng: np.random.Generator) -> Pose:
    """T_world_body with the camera range_m from tag 0's centre, on a line at view_deg
    from the tag's normal, aimed at it (with jitter)."""
    layout = cube_layout()
    T_world_cube = setup.placement.T_world_cube
    tag = layout.tag_by_id[0]
    p_tag = T_world_cube.apply(tag.T_obj_tag.t)
    normal = T_world_cube.R @ tag.T_obj_tag.R[:, 2]
    normal_yaw = math.atan2(normal[1], normal[0])
    line_yaw = normal_yaw + math.radians(view_deg)
    mount = setup.camera.mount
    # camera at the tag's height is the mount's height; place it horizontally
    p_cam = p_tag[:2] + range_m * np.array([math.cos(line_yaw), math.sin(line_yaw)])
    p_cam = p_cam + rng.uniform(-POSITION_JITTER_M, POSITION_JITTER_M, 2)
    look = p_tag[:2] - p_cam
    heading = wrap_pi(math.atan2(look[1], look[0]) - mount.yaw_rad + float(rng.normal(0.0, AIM_JITTER_RAD)))
    # body origin from the camera position: p_cam = p_body + R(heading) [x, y]
    c, s = math.cos(heading), math.sin(heading)
    p_body = p_cam - np.array([c * mount.x_m - s * mount.y_m, s * mount.x_m + c * mount.y_m])
    return body_pose(float(p_body[0]), float(p_body[1]), heading)


def _percentile(values: list[float], q: float) -> float | None:
    return float(np.percentile(values, q)) if values else None


def run_cell(detector, setup: BenchSetup, range_m: float, view_deg: float, frames: int,
             cell_seed: int, renderer: CameraRenderer | None = None,
             localiser: CubeLocaliser | None = None) -> dict:
    rng = np.random.default_rng(cell_seed)
    renderer = renderer or CameraRenderer(setup.camera, setup.effects, seed=setup.seed)
    localiser = localiser or CubeLocaliser(setup.placement)
    cube = cube_object(setup.placement)
    layout = cube_layout()
    detected = 0
    range_err, pos_err, pos_err_pose, pos_err_bearing, heading_err, predicted_sd = [], [], [], [], [], []
    methods: dict[str, int] = {}
    detect_ms, render_ms = [], []
    for i in range(frames):
        T_world_body = boat_pose_for_view(setup, range_m, view_deg, rng)
        start = time.perf_counter()
        image = renderer.render(T_world_body, [cube], rng=rng)
        render_ms.append((time.perf_counter() - start) * 1000.0)
        detections = detector.detect(image)
        detect_ms.append(detector.last_detect_ms)
        tag0 = [d for d in detections if d.tag_id == 0]
        if not tag0:
            continue
        detected += 1
        T_world_cam = renderer.camera_pose(T_world_body)
        true_range = float(np.linalg.norm(setup.placement.T_world_cube.apply(layout.tag_by_id[0].T_obj_tag.t)
                                          - T_world_cam.t))
        true_heading = math.atan2(T_world_body.R[1, 0], T_world_body.R[0, 0])
        attitude = Attitude(0.0, 0.0, wrap_pi(true_heading + float(rng.normal(0.0, COMPASS_SD_RAD))))
        fix = localiser.locate(detections, setup.camera, attitude, i * 100)
        obs = localiser.last_observation
        if obs is not None:
            for tp in obs.tag_poses:
                if tp.tag_id == 0:
                    range_err.append(abs(tp.range_m - true_range) / true_range * 100.0)
        if fix is None:
            continue
        methods[fix.method] = methods.get(fix.method, 0) + 1
        truth_ne = T_world_body.t[:2]
        pos_err.append(float(np.hypot(fix.north_m - truth_ne[0], fix.east_m - truth_ne[1])))
        # both methods on the same frame, for the switch-over
        cands = localiser.last_candidates
        pose_c, bearing_c = cands["pose"], cands["bearing"]
        pos_err_pose.append(float(np.hypot(pose_c.north_m - truth_ne[0], pose_c.east_m - truth_ne[1])))
        pos_err_bearing.append(float(np.hypot(bearing_c.north_m - truth_ne[0], bearing_c.east_m - truth_ne[1])))
        predicted_sd.append(fix.position_sd_m)
        heading_err.append(abs(math.degrees(wrap_pi(pose_c.heading_rad - true_heading))))
    def r(x, n=3):
        return None if x is None else round(x, n)
    return {
        "detector": detector.kind, "range_m": range_m, "view_angle_deg": view_deg, "frames": frames,
        "detection_rate": round(detected / frames, 3),
        "range_error_median_pct": r(_percentile(range_err, 50)),
        "range_error_p90_pct": r(_percentile(range_err, 90)),
        "boat_position_error_median_m": r(_percentile(pos_err, 50)),
        "boat_position_error_p90_m": r(_percentile(pos_err, 90)),
        "ms_per_frame": round(float(np.mean(detect_ms)), 2),
        "fix_methods": methods,
        "boat_position_error_pose_median_m": r(_percentile(pos_err_pose, 50)),
        "boat_position_error_pose_p90_m": r(_percentile(pos_err_pose, 90)),
        "boat_position_error_bearing_median_m": r(_percentile(pos_err_bearing, 50)),
        "boat_position_error_bearing_p90_m": r(_percentile(pos_err_bearing, 90)),
        "heading_error_pose_median_deg": r(_percentile(heading_err, 50)),
        "heading_error_pose_p90_deg": r(_percentile(heading_err, 90)),
        "predicted_position_sd_median_m": r(_percentile(predicted_sd, 50)),
        "ms_per_frame_p90": round(float(np.percentile(detect_ms, 90)), 2),
        "render_ms_per_frame": round(float(np.mean(render_ms)), 2),
    }


def _fmt(value, width: int, digits: int = 2) -> str:
    if value is None:
        return "-".rjust(width)
    if isinstance(value, float):
        return f"{value:.{digits}f}".rjust(width)
    return str(value).rjust(width)


def format_table(rows: list[dict]) -> str:
    head = (f"{'detector':>9} {'range':>6} {'view':>5} {'det':>6} {'rng%med':>8} {'rng%p90':>8} "
            f"{'pos_med':>8} {'pos_p90':>8} {'pose_med':>8} {'brg_med':>8} {'hdg_med':>7} {'ms':>6}")
    lines = [head, "-" * len(head)]
    for row in rows:
        lines.append(" ".join([
            _fmt(row["detector"], 9), _fmt(row["range_m"], 6, 0), _fmt(row["view_angle_deg"], 5, 0),
            _fmt(row["detection_rate"], 6, 2), _fmt(row["range_error_median_pct"], 8, 3),
            _fmt(row["range_error_p90_pct"], 8, 3), _fmt(row["boat_position_error_median_m"], 8, 3),
            _fmt(row["boat_position_error_p90_m"], 8, 3), _fmt(row["boat_position_error_pose_median_m"], 8, 3),
            _fmt(row["boat_position_error_bearing_median_m"], 8, 3),
            _fmt(row["heading_error_pose_median_deg"], 7, 2), _fmt(row["ms_per_frame"], 6, 1)]))
    return "\n".join(lines)


def run_benchmark(frames: int, ranges=RANGES_M, views=VIEW_ANGLES_DEG, detectors=DETECTORS,
                  progress: ProgressLine | None = None, seed: int = 1) -> list[dict]:
    setup = default_setup(seed)
    renderer = CameraRenderer(setup.camera, setup.effects, seed=seed)
    rows = []
    total = len(detectors) * len(ranges) * len(views)
    done = 0
    for d_index, kind in enumerate(detectors):
        detector = make_detector(DetectorConfig(kind=kind))
        localiser = CubeLocaliser(setup.placement, noise=FixNoiseModel(corner_sd_px=CORNER_SD_PX_BY_DETECTOR[kind]))
        for r_index, range_m in enumerate(ranges):
            for v_index, view in enumerate(views):
                if progress:
                    progress.update(f"bench tags: {kind} {range_m:g} m {view:g} deg ({done + 1}/{total})", force=True)
                cell_seed = seed * 100003 + r_index * 101 + v_index * 7    # the same scenes for both detectors
                rows.append(run_cell(detector, setup, range_m, view, frames, cell_seed, renderer, localiser))
                done += 1
    return rows


def run_decimate_tradeoff(frames: int, progress: ProgressLine | None = None, seed: int = 1) -> list[dict]:
    """AprilTag 3's quad_decimate against detection, range error and time, with our
    noise-adaptive contrast threshold and with the library's fixed default (5)."""
    setup = default_setup(seed)
    renderer = CameraRenderer(setup.camera, setup.effects, seed=seed)
    rows = []
    for threshold, factor in (("adaptive", DetectorConfig().noise_contrast_factor), ("library", 0.0)):
        for decimate in DECIMATE_VALUES:
            detector = make_detector(DetectorConfig(kind="apriltag3", quad_decimate=decimate,
                                                    noise_contrast_factor=factor))
            for r_index, range_m in enumerate(DECIMATE_RANGES_M):
                if progress:
                    progress.update(f"bench tags: apriltag3 quad_decimate {decimate:g}, {threshold} contrast "
                                    f"threshold, {range_m:g} m", force=True)
                row = run_cell(detector, setup, range_m, 0.0, frames, seed * 7919 + r_index, renderer)
                rows.append({"quad_decimate": decimate, "contrast_threshold": threshold, "range_m": range_m,
                             "detection_rate": row["detection_rate"],
                             "range_error_median_pct": row["range_error_median_pct"],
                             "ms_per_frame": row["ms_per_frame"]})
    return rows


def bench_tags_command(out_dir: str, quick: bool = False) -> int:
    """Entry point of `scarab bench tags --out DIR [--quick]`; returns the exit code."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        print(f"scarab bench tags: cannot create {out}: {exc}", file=sys.stderr)
        return 1
    cv2.setNumThreads(1)       # the figures are for one core
    frames = QUICK_FRAMES_PER_CELL if quick else FRAMES_PER_CELL
    progress = ProgressLine()
    start = time.monotonic()
    rows = run_benchmark(frames, progress=progress)
    decimate_rows = run_decimate_tradeoff(max(2, frames // 3), progress=progress)
    progress.finish()
    (out / "tags.json").write_text(json.dumps(rows, indent=1) + "\n")
    (out / "tags_decimate.json").write_text(json.dumps(decimate_rows, indent=1) + "\n")
    print(format_table(rows))
    print()
    print("AprilTag 3 quad_decimate trade-off (view 0 deg; contrast threshold: ours, noise-adaptive, "
          "or the library's fixed 5):")
    print(f"{'threshold':>9} {'decimate':>8} {'range':>6} {'det':>6} {'rng%med':>8} {'ms':>6}")
    for row in decimate_rows:
        print(f"{row['contrast_threshold']:>9} {row['quad_decimate']:>8g} {row['range_m']:>6g} "
              f"{_fmt(row['detection_rate'], 6)} {_fmt(row['range_error_median_pct'], 8, 3)} "
              f"{_fmt(row['ms_per_frame'], 6, 1)}")
    print(f"\n{frames} frames per cell, {time.monotonic() - start:.0f} s; wrote {out / 'tags.json'} "
          f"and {out / 'tags_decimate.json'}")
    return 0


if __name__ == "__main__":
    import argparse
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--out", required=True)
    parser.add_argument("--quick", action="store_true")
    a = parser.parse_args()
    raise SystemExit(bench_tags_command(a.out, a.quick))
