"""The `camera` fidelity's neighbour records measured against the truth, to set
the `sensor` fidelity's model (hil_sim/sensing/relative_sensor.py, docs/sensing.md).
Run it:

    python tools/sensing_calibration.py [--trials 20] [--out DIR]

A neighbouring bay (0.4 m tags on a 1.2 x 0.5 x 0.5 m box, random heading) is
rendered in one camera of the swarm's all-round rig (four 1280 x 720 cameras,
90 deg wide, on the hull's edge: hil_sim/scenario.py ALL_ROUND_CAMERAS,
hil_sim/camera/rig_config.py) at ranges and bearings off the camera's axis, with
daylight sensor noise; the frame goes through the boat's VisionPipeline, and its
record (x_fwd_m, y_stbd_m of the neighbour's hull centre in our body frame) is
compared with the truth. Per cell: detection rate, range error (mean, sd) and
bearing error sd, from our body origin as the sensor model defines them, and the
model's own sigma at that range for comparison. tests/onboard/localisation/
test_loc_sensing_calibration.py runs two cells of it.
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

from hil_sim.camera.renderer import CameraEffects, CameraRenderer
from hil_sim.camera.rig_config import camera_rig_spec
from hil_sim.camera.scene import boat_object, body_pose
from hil_sim.scenario import ALL_ROUND_CAMERAS
from hil_sim.sensing.relative_sensor import RelativeSensorConfig, detection_probability
from hil_sim.truth import VehicleTruth
from onboard.perception.frame import Frame
from onboard.perception.pose import Attitude
from onboard.perception.vision import VisionPipeline, vision_config_from_dict

RANGES_M = (2.0, 4.0, 6.0, 8.0, 10.0, 12.0, 15.0, 18.0, 21.0, 25.0, 30.0)
OFF_AXIS_DEG = (0.0, 25.0, 40.0)


def _truth(north: float, east: float, heading: float) -> VehicleTruth:
    return VehicleTruth(0.0, north, east, heading, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def measure_cell(range_m: float, off_axis_deg: float, trials: int, seed: int = 0,
                 pipeline: VisionPipeline | None = None, effects: CameraEffects | None = None) -> dict:
    """One (range, off-axis angle) cell with the rig's forward camera (daylight
    sensor effects unless `effects` are given: fog, for instance)."""
    camera = camera_rig_spec({"fidelity": "camera", "cameras": ALL_ROUND_CAMERAS}).cameras[0].camera
    pipeline = pipeline or VisionPipeline(vision_config_from_dict({"cube": {"enabled": False}}), own_boat_id=1)
    renderer = CameraRenderer(camera, effects if effects is not None else CameraEffects(), seed=seed)
    rng = np.random.default_rng(seed)
    observer = body_pose(0.0, 0.0, 0.0)              # boat 1 at the origin, looking north
    m = camera.mount
    detected, range_err, bearing_err, predicted_sd = 0, [], [], []
    for _ in range(trials):
        # the neighbour's centre at range_m from the camera, off_axis_deg off its axis
        # (+-, random side), facing anywhere
        off = math.radians(off_axis_deg) * (1 if rng.random() < 0.5 else -1)
        cam_n, cam_e = m.x_m, m.y_m
        north = cam_n + range_m * math.cos(off)
        east = cam_e + range_m * math.sin(off)
        neighbour = boat_object(2, _truth(north, east, rng.uniform(-math.pi, math.pi)))
        image = renderer.render(observer, [neighbour], 0.0, 1, rng)
        result = pipeline.process(Frame(image, 0, camera), Attitude(0.0, 0.0, 0.0))
        records = [r for r in result.neighbours if r.neighbour_id == 2]
        if not records:
            continue
        detected += 1
        r = records[0]
        true_range, true_bearing = math.hypot(north, east), math.atan2(east, north)
        range_err.append(math.hypot(r.x_fwd_m, r.y_stbd_m) - true_range)
        bearing_err.append(math.degrees(math.remainder(math.atan2(r.y_stbd_m, r.x_fwd_m) - true_bearing,
                                                       math.tau)))
        predicted_sd.append(math.sqrt(r.cov_m2[0] + r.cov_m2[2]))
    model = RelativeSensorConfig()
    body_range = math.hypot(m.x_m + range_m, 0.0)
    return {
        "range_m": range_m, "off_axis_deg": off_axis_deg, "trials": trials,
        "detection_rate": round(detected / trials, 3),
        "range_err_mean_m": round(float(np.mean(range_err)), 4) if range_err else None,
        "range_err_sd_m": round(float(np.std(range_err)), 4) if len(range_err) > 1 else None,
        "range_err_rms_m": round(float(np.sqrt(np.mean(np.square(range_err)))), 4) if range_err else None,
        "bearing_err_sd_deg": round(float(np.std(bearing_err)), 4) if len(bearing_err) > 1 else None,
        "bearing_err_rms_deg": round(float(np.sqrt(np.mean(np.square(bearing_err)))), 4) if bearing_err else None,
        "record_sd_m_median": round(float(np.median(predicted_sd)), 4) if predicted_sd else None,
        "model_range_sd_m": round(model.range_sigma_floor_m + model.range_sigma_per_m2 * body_range ** 2, 4),
        "model_bearing_sd_deg": round(math.degrees(model.bearing_sigma_rad + model.bearing_sigma_per_m_rad * body_range), 3),
        "model_detection": round(float(detection_probability(np.array(body_range), model)), 3),
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--out", default=None)
    parser.add_argument("--fog-visibility", type=float, default=None, metavar="M",
                        help="render in fog of this meteorological visibility (the fog fault's calibration)")
    parser.add_argument("--off-axis", default=None, metavar="DEG,...", help="off-axis angles (default 0,25,40)")
    args = parser.parse_args(argv)
    effects = None if args.fog_visibility is None else CameraEffects(fog_visibility_m=args.fog_visibility)
    off_axis = OFF_AXIS_DEG if args.off_axis is None else tuple(float(v) for v in args.off_axis.split(","))
    pipeline = VisionPipeline(vision_config_from_dict({"cube": {"enabled": False}}), own_boat_id=1)
    rows = []
    start = time.perf_counter()
    print("| range m | off axis deg | detection | range err mean m | range err sd m | model range sd m "
          "| bearing err sd deg | model bearing sd deg |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for k, (range_m, off) in enumerate((r, o) for r in RANGES_M for o in off_axis):
        row = measure_cell(range_m, off, args.trials, seed=k, pipeline=pipeline, effects=effects)
        rows.append(row)
        print(f"| {range_m:g} | {off:g} | {row['detection_rate']:.2f} | {row['range_err_mean_m']} | "
              f"{row['range_err_sd_m']} | {row['model_range_sd_m']} | {row['bearing_err_sd_deg']} | "
              f"{row['model_bearing_sd_deg']} |", flush=True)
    print(f"({time.perf_counter() - start:.0f} s)", file=sys.stderr)
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        (out / "sensing_calibration.json").write_text(json.dumps(rows, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
