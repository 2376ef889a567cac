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

The camera faults' calibrations (hil_sim/sensing/fog.py, hil_sim/sensing/
degraded_sight.py, docs/faults.md) scan one degradation at a time, a bay straight
ahead of the forward camera unless said otherwise:

    --fog-visibility V --off-axis 0     the cells above in fog
    --edges noise|light                 how far the tags are still found (detection
                                        >= 0.5, interpolated between ranges) for each
                                        sensor noise sigma or light level in --values
    --edges glare                       detection at 6 m against the sun's angle off
                                        the bay's bearing (elevation 10 deg), per
                                        glare intensity in --values
    --edges dirt                        detection over random smudge layouts (a new
                                        lens each trial) and places in view (3-15 m,
                                        up to 40 deg off axis), per lens coverage
"""
from __future__ import annotations

import argparse
import json
import math
import sys
import time
from dataclasses import replace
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


EDGE_RANGES_M = (2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 18.0, 21.0, 25.0, 30.0)
GLARE_OFFSETS_DEG = (0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0, 40.0, 45.0, 60.0)
GLARE_RANGE_M = 6.0
DEFAULT_VALUES = {"noise": (10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 80.0),
                  "light": (0.1, 0.06, 0.04, 0.03, 0.025, 0.02),
                  "glare": (1.5, 2.0, 3.0, 5.0, 7.0, 10.0),
                  "dirt": (0.1, 0.25, 0.5, 0.75, 0.9)}


def degraded_effects(kind: str, value: float, sun_azimuth_deg: float = 0.0) -> CameraEffects:
    """Daylight effects with one degradation, as the camera faults set them (hil_sim/faults.py)."""
    daylight = CameraEffects()
    if kind == "noise":
        return replace(daylight, read_noise_dn=value)
    if kind == "light":
        return daylight.dimmed(value)
    if kind == "glare":
        return replace(daylight, glare_intensity=value, sun_azimuth_deg=sun_azimuth_deg, sun_elevation_deg=10.0)
    if kind == "dirt":
        return replace(daylight, dirt_coverage=value)
    raise ValueError(f"unknown degradation {kind!r}; expected noise, light, glare or dirt")


def half_crossing(rates: list[tuple[float, float]], falling: bool = True) -> float:
    """Where detection over (point, rate), points increasing, first falls below one
    half (falling) or first reaches it (rising), interpolated between the two points
    around it; when it never does, the last point (falling: found all the way out;
    0 when it is not found even at the first) or the first (rising)."""
    for (r0, p0), (r1, p1) in zip(rates, rates[1:]):
        if (p1 < 0.5 <= p0) if falling else (p0 < 0.5 <= p1):
            return round(r0 + (0.5 - p0) / (p1 - p0) * (r1 - r0), 2)
    if falling:          # lost from the nearest range on: found nowhere
        return 0.0 if rates[0][1] < 0.5 else rates[-1][0]
    return rates[0][0] if rates[0][1] >= 0.5 else rates[-1][0]


def _scan(points: tuple[float, ...], rate_at, stop_after: float) -> list[tuple[float, float]]:
    """(point, rate) along points, stopping after two rates in a row equal to
    stop_after (0: the tags are gone for good; 1: they are back for good)."""
    rates: list[tuple[float, float]] = []
    for k, point in enumerate(points):
        rates.append((point, rate_at(k, point)))
        if len(rates) >= 2 and rates[-1][1] == rates[-2][1] == stop_after:
            break
    return rates


def scan_edges(kind: str, value: float, trials: int, pipeline: VisionPipeline) -> dict:
    """Detection by range straight ahead with one degradation, and its edge."""
    effects = degraded_effects(kind, value)
    rates = _scan(EDGE_RANGES_M, lambda k, r: measure_cell(r, 0.0, trials, seed=k, pipeline=pipeline,
                                                             effects=effects)["detection_rate"], 0.0)
    return {"kind": kind, "value": value, "rates": rates, "edge_m": half_crossing(rates)}


def scan_glare(intensity: float, trials: int, pipeline: VisionPipeline) -> dict:
    """Detection at GLARE_RANGE_M against the sun's azimuth off the bay's bearing,
    and the angle from the sun (the elevation counted) inside which the tags are lost."""
    rates = _scan(GLARE_OFFSETS_DEG, lambda k, off: measure_cell(
        GLARE_RANGE_M, 0.0, trials, seed=k, pipeline=pipeline,
        effects=degraded_effects("glare", intensity, sun_azimuth_deg=off))["detection_rate"], 1.0)
    # azimuth offset -> angle from the sun for a bay on the horizon, sun 10 deg up
    blind_az = half_crossing(rates, falling=False)
    blind = math.degrees(math.acos(math.cos(math.radians(10.0)) * math.cos(math.radians(blind_az))))
    return {"kind": "glare", "value": intensity, "rates": rates, "blind_azimuth_deg": blind_az,
            "blind_angle_deg": round(blind, 2)}


def scan_dirt(coverage: float, trials: int, pipeline: VisionPipeline) -> dict:
    """Detection over `trials` lenses (each its own smudge layout) with the bay
    somewhere in view, 3-15 m off, up to 40 deg off axis."""
    rng = np.random.default_rng(int(coverage * 1000))
    found = 0
    for k in range(trials):
        cell = measure_cell(float(rng.uniform(3.0, 15.0)), float(rng.uniform(0.0, 40.0)), 1, seed=1000 + k,
                            pipeline=pipeline, effects=degraded_effects("dirt", coverage))
        found += cell["detection_rate"] > 0
    return {"kind": "dirt", "value": coverage, "trials": trials, "detection_rate": round(found / trials, 3)}


def run_edges(kind: str, values: tuple[float, ...], trials: int) -> list[dict]:
    pipeline = VisionPipeline(vision_config_from_dict({"cube": {"enabled": False}}), own_boat_id=1)
    rows = []
    for value in values:
        if kind == "glare":
            row = scan_glare(value, trials, pipeline)
            print(f"| {value:g} | {row['blind_azimuth_deg']} | {row['blind_angle_deg']} | "
                  + " ".join(f"{o:g}:{p:.2f}" for o, p in row["rates"]) + " |", flush=True)
        elif kind == "dirt":
            row = scan_dirt(value, trials, pipeline)
            print(f"| {value:g} | {row['detection_rate']:.2f} |", flush=True)
        else:
            row = scan_edges(kind, value, trials, pipeline)
            print(f"| {value:g} | {row['edge_m']} | " + " ".join(f"{r:g}:{p:.2f}" for r, p in row["rates"]) + " |",
                  flush=True)
        rows.append(row)
    return rows


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--trials", type=int, default=20)
    parser.add_argument("--out", default=None)
    parser.add_argument("--fog-visibility", type=float, default=None, metavar="M",
                        help="render in fog of this meteorological visibility (the fog fault's calibration)")
    parser.add_argument("--off-axis", default=None, metavar="DEG,...", help="off-axis angles (default 0,25,40)")
    parser.add_argument("--edges", choices=("noise", "light", "glare", "dirt"), default=None,
                        help="scan one camera degradation instead (see the module's docstring)")
    parser.add_argument("--values", default=None, metavar="X,...",
                        help="the degradation's values: sigma in grey levels, light level, glare intensity "
                             "or lens coverage")
    args = parser.parse_args(argv)
    if args.edges is not None:
        try:
            values = (DEFAULT_VALUES[args.edges] if args.values is None
                      else tuple(float(v) for v in args.values.split(",")))
        except ValueError:
            parser.error(f"--values: expected numbers like 10,20,30, got {args.values!r}")
        start = time.perf_counter()
        rows = run_edges(args.edges, values, args.trials)
        print(f"({time.perf_counter() - start:.0f} s)", file=sys.stderr)
        if args.out:
            out = Path(args.out)
            out.mkdir(parents=True, exist_ok=True)
            (out / f"camera_{args.edges}.json").write_text(json.dumps(rows, indent=1) + "\n")
        return 0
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
