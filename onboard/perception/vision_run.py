"""`scarab vision run --source SRC [--calibration FILE] --out DIR`: what a field
crew runs to check a camera. Every frame of the source goes through the boat's
VisionPipeline; the detections (ids and corners), cube fixes and neighbour
records of each frame go to DIR/vision.jsonl, the totals to DIR/summary.json,
and a sample of frames, drawn over (tag outlines, ids, the first corner, each
tag's axes), to DIR/annotated/.

Without a calibration the camera is assumed to be a pinhole of `hfov_deg`
horizontal field of view, principal point at the image centre, no distortion,
and the summary says so: detections and corners do not depend on it, ranges
and fixes scale with the guess. The attitude is taken as level with no compass
(the tags' pose then decides the ambiguity by gravity), since a bench or a
folder of photographs has no IMU.
"""
from __future__ import annotations

import json
import math
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TextIO

import cv2
import numpy as np

from onboard.perception.calibration import CalibrationError, load_calibration
from onboard.perception.camera_model import CameraInfo, CameraIntrinsics, MountPose
from onboard.perception.capture import (CameraOpenError, CaptureReader, CaptureSettings, FolderReader, RawFrame,
                                        make_reader, parse_source)
from onboard.perception.frame import Frame, FrameError
from onboard.perception.pose import Attitude, solve_tag_pose_candidates
from onboard.perception.tag_layout import boat_id_of_tag
from onboard.perception.vision import VisionConfig, VisionPipeline, VisionResult

DEFAULT_HFOV_DEG = 60.0
LIVE_FRAMES_DEFAULT = 300
ANNOTATED_DEFAULT = 12
LEVEL_NO_COMPASS = Attitude(0.0, 0.0, None)


class VisionRunError(RuntimeError):
    """What stops a run before it starts (source, calibration, folder); one line."""


@dataclass
class RunTotals:
    frames: int = 0
    bad_frames: int = 0
    frames_with_detections: int = 0
    detections: int = 0
    cube_fixes: int = 0
    neighbour_records: int = 0
    ms_per_frame: list[float] = field(default_factory=list)
    tag_ids: dict[int, int] = field(default_factory=dict)
    annotated: list[str] = field(default_factory=list)

    def summary(self) -> dict[str, Any]:
        good = self.frames - self.bad_frames
        return dict(frames=self.frames, bad_frames=self.bad_frames,
                    frames_with_detections=self.frames_with_detections, detections=self.detections,
                    detection_rate=round(self.frames_with_detections / good, 4) if good else 0.0,
                    ms_per_frame_median=round(statistics.median(self.ms_per_frame), 2) if self.ms_per_frame else None,
                    cube_fixes=self.cube_fixes, neighbour_records=self.neighbour_records,
                    tag_ids={str(k): v for k, v in sorted(self.tag_ids.items())}, annotated=self.annotated)


def assumed_intrinsics(width_px: int, height_px: int, hfov_deg: float) -> CameraIntrinsics:
    return CameraIntrinsics.from_hfov(width_px, height_px, math.radians(hfov_deg))


def detection_records(result: VisionResult) -> list[dict[str, Any]]:
    """Corners TL, TR, BR, BL of the upright tag, OpenCV pixel convention."""
    return [{"tag_id": d.tag_id, "corners_px": [[round(float(x), 3), round(float(y), 3)] for x, y in d.corners_px],
             "hamming": d.hamming, "decision_margin": None if math.isnan(d.decision_margin)
             else round(d.decision_margin, 2), "side_px": round(d.side_px, 2)} for d in result.detections]


def frame_record(index: int, raw: RawFrame, result: VisionResult) -> dict[str, Any]:
    return {"frame": index, "name": raw.name, "time_ms": raw.media_ms,
            "width": int(raw.image.shape[1]), "height": int(raw.image.shape[0]),
            "error": result.error, "detect_ms": round(result.detect_ms, 2), "total_ms": round(result.total_ms, 2),
            "detections": detection_records(result),
            "cube_fix": None if result.cube_fix is None else result.cube_fix.to_record(),
            "neighbours": [r.to_wire() | {"capture_ms": r.capture_ms} for r in result.neighbours]}


def annotate(image: np.ndarray, result: VisionResult, camera: CameraInfo, config: VisionConfig) -> np.ndarray:
    """The frame in colour with each tag's outline, id, first (TL) corner and axes
    (x red, y green, z blue out of the face; OpenCV's tag frame)."""
    out = cv2.cvtColor(image, cv2.COLOR_GRAY2BGR)
    k = camera.intrinsics
    scale = max(1, int(round(max(image.shape) / 800)))
    for d in result.detections:
        corners = d.corners_px.astype(np.float32)
        cv2.polylines(out, [np.round(corners).astype(np.int32).reshape(-1, 1, 2)], True, (0, 255, 255), scale)
        cv2.circle(out, tuple(int(round(v)) for v in corners[0]), 2 + 2 * scale, (0, 0, 255), -1)
        size_m = config.boats.tag_size_m if boat_id_of_tag(d.tag_id) is not None else config.cube.tag_size_m
        candidates = solve_tag_pose_candidates(d.corners_px, size_m, k)
        if candidates:
            T = candidates[0].T_cam_tag
            rvec, _ = cv2.Rodrigues(T.R)
            cv2.drawFrameAxes(out, k.K, k.dist_coeffs, rvec, T.t.reshape(3, 1), size_m * 0.5, scale)
        centre = tuple(int(round(v)) for v in d.centre_px)
        cv2.putText(out, str(d.tag_id), (centre[0] + 4, centre[1] - 4), cv2.FONT_HERSHEY_SIMPLEX,
                    0.5 * scale, (255, 0, 255), scale, cv2.LINE_AA)
    return out


class Progress:
    """One line that redraws on a terminal, a line every few seconds elsewhere."""

    def __init__(self, stream: TextIO = sys.stderr, every_s: float = 5.0):
        self.stream = stream
        self.tty = stream.isatty()
        self.every_s = 0.2 if self.tty else every_s
        self._last = 0.0

    def update(self, text: str, force: bool = False) -> None:
        now = time.monotonic()
        if not force and now - self._last < self.every_s:
            return
        self._last = now
        self.stream.write(("\r" + text + "\033[K") if self.tty else text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self.tty:
            self.stream.write("\n")


def _sample_every(total: int | None, annotate_n: int) -> int:
    if annotate_n <= 0:
        return 0
    if total is None:
        return 30
    return max(1, math.ceil(total / annotate_n))


def _known_length(reader) -> int | None:
    if isinstance(reader, FolderReader):
        return len(reader)
    if isinstance(reader, CaptureReader):
        return reader.frame_count
    return None


def run_vision(source: str, out_dir: str | Path, calibration: str | None = None, *,
               vision: VisionConfig | None = None, hfov_deg: float = DEFAULT_HFOV_DEG,
               rate_hz: float = 0.0, max_frames: int | None = None, annotate_n: int = ANNOTATED_DEFAULT,
               camera_name: str = "camera", progress: Progress | None = None,
               say=print) -> dict[str, Any]:
    """Run the pipeline over a source; returns the summary (also in DIR/summary.json)."""
    try:
        spec = parse_source(source, allow_bare_path=True)
    except ValueError as exc:
        raise VisionRunError(f"--source: {exc}") from None
    intrinsics = None
    if calibration is not None:
        try:
            intrinsics = load_calibration(calibration)
        except CalibrationError as exc:
            raise VisionRunError(f"--calibration: {exc}") from None
    vision = vision or VisionConfig()
    out = Path(out_dir)
    try:
        (out / "annotated").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise VisionRunError(f"--out: cannot make {out}: {exc.strerror or exc}") from None
    reader = make_reader(spec, CaptureSettings(rate_hz=rate_hz), camera_name=None)
    try:
        reader.open()
    except CameraOpenError as exc:
        raise VisionRunError(f"--source: {exc}") from None
    if max_frames is None and spec.live:
        max_frames = LIVE_FRAMES_DEFAULT
    every = _sample_every(_known_length(reader) if max_frames is None else
                          min(max_frames, _known_length(reader) or max_frames), annotate_n)
    pipeline = VisionPipeline(vision, own_boat_id=None)
    totals = RunTotals()
    cameras: dict[tuple[int, int], CameraInfo] = {}
    assumption = None
    progress = progress or Progress()
    say(f"scarab vision run: {reader.description}, detector {vision.detector.kind}"
        + (f", calibration {calibration}" if calibration else ""))
    try:
        with open(out / "vision.jsonl", "w") as log:
            index = -1
            while max_frames is None or totals.frames < max_frames:
                try:
                    raw = reader.read()
                except FrameError as exc:
                    totals.frames += 1
                    totals.bad_frames += 1
                    log.write(json.dumps({"frame": index + 1, "error": str(exc)}) + "\n")
                    index += 1
                    continue
                except CameraOpenError as exc:
                    say(f"scarab vision run: {exc}; stopping")
                    break
                if raw is None:
                    break
                index += 1
                height, width = raw.image.shape
                camera = raw.camera
                if camera is None:
                    if (width, height) not in cameras:
                        k = intrinsics
                        if k is None:
                            k = assumed_intrinsics(width, height, hfov_deg)
                            assumption = (f"no calibration: assumed a pinhole camera of {hfov_deg:g} deg horizontal "
                                          f"field of view (fx = fy = {k.fx_px:.1f} px for {width} px), principal "
                                          "point at the image centre, no distortion; detections and corners do "
                                          "not depend on it, ranges and fixes scale with it")
                            if len(cameras) == 0:
                                say(f"scarab vision run: {assumption}")
                        elif (k.width_px, k.height_px) != (width, height):
                            raise VisionRunError(f"--calibration: {calibration} is for {k.width_px}x{k.height_px}, "
                                                 f"but frame {index} is {width}x{height}")
                        cameras[(width, height)] = CameraInfo(camera_name, k, MountPose())
                    camera = cameras[(width, height)]
                result = pipeline.process(Frame(raw.image, raw.media_ms or 0, camera), LEVEL_NO_COMPASS)
                _count(totals, result)
                log.write(json.dumps(frame_record(index, raw, result)) + "\n")
                if every and (index % every == 0 or (result.detections and len(totals.annotated) < 3)) \
                        and len(totals.annotated) < max(annotate_n, 1) and result.error is None:
                    name = f"{index:06d}" + (f"_{Path(raw.name).stem}" if raw.name else "") + ".png"
                    cv2.imwrite(str(out / "annotated" / name), annotate(raw.image, result, camera, vision))
                    totals.annotated.append(f"annotated/{name}")
                ms = statistics.median(totals.ms_per_frame) if totals.ms_per_frame else 0.0
                progress.update(f"vision run: {totals.frames} frames, {totals.frames_with_detections} with tags, "
                                f"{totals.detections} detections, {ms:.1f} ms/frame")
    except KeyboardInterrupt:
        say("scarab vision run: interrupted; writing the summary of what was read")
    finally:
        reader.close()
        pipeline.close()
        progress.finish()
    summary = {"source": source, "calibration": calibration, "assumed_camera": assumption,
               "detector": vision.detector.kind, **totals.summary()}
    (out / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    say(f"scarab vision run: {summary['frames']} frames, {summary['frames_with_detections']} with tags "
        f"({summary['detection_rate']:.0%}), {summary['detections']} detections, {summary['cube_fixes']} cube fixes, "
        f"{summary['neighbour_records']} neighbour records, median {summary['ms_per_frame_median']} ms/frame; "
        f"{out / 'vision.jsonl'}, {out / 'summary.json'}")
    return summary


def _count(totals: RunTotals, result: VisionResult) -> None:
    totals.frames += 1
    if result.error is not None:
        totals.bad_frames += 1
        return
    totals.ms_per_frame.append(result.total_ms)
    if result.detections:
        totals.frames_with_detections += 1
    totals.detections += len(result.detections)
    for d in result.detections:
        totals.tag_ids[d.tag_id] = totals.tag_ids.get(d.tag_id, 0) + 1
    totals.cube_fixes += result.cube_fix is not None
    totals.neighbour_records += len(result.neighbours)
