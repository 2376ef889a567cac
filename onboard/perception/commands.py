"""The camera commands: `scarab vision run` (check a camera and the detector on
real frames) and `scarab camera calibrate` (intrinsics from a board). Registered
in pyproject.toml's `scarab.commands`; the handlers import their modules when
they run."""
from __future__ import annotations

import argparse
import sys

from onboard.cli import add_command, add_group

SOURCE_HELP = ("v4l2:///dev/video0, gst:PIPELINE, rtsp://..., http(s)://..., file:VIDEO, file:FOLDER "
               "(a bare path to a video or a folder of images also works)")


def add_vision_commands(subparsers) -> None:
    actions = add_group(subparsers, "vision", help="check a camera and the tag detector on real frames")
    run = add_command(actions, "run", _run_vision, help="detect tags in every frame of a source",
                      description="Runs the boat's vision pipeline (AprilTag 36h11 detector, cube fix, neighbour "
                      "records) over every frame of a camera or a recording and writes DIR/vision.jsonl "
                      "(per frame), DIR/summary.json and annotated images of a sample in DIR/annotated/.",
                      examples=[("scarab vision run --source v4l2:///dev/video0 --calibration front.yaml --out check",
                                 "check a camera on the bench (300 frames)"),
                                ("scarab vision run --source photos/ --out check",
                                 "detections on a folder of photographs, camera assumed")])
    run.add_argument("--source", required=True, help=SOURCE_HELP)
    run.add_argument("--calibration", default=None,
                     help="OpenCV FileStorage or ROS camera_info file (default: a pinhole camera is assumed)")
    run.add_argument("--out", required=True, help="output folder")
    run.add_argument("--config", default=None, help="a boat config whose vision: section to use (tag sizes, cube)")
    run.add_argument("--hfov-deg", type=float, default=60.0,
                     help="without --calibration: the assumed horizontal field of view (default 60)")
    run.add_argument("--rate-hz", type=float, default=0.0, help="a folder of images: their frame rate (times in the log)")
    run.add_argument("--max-frames", type=int, default=None, help="stop after this many frames (live default 300)")
    run.add_argument("--annotate", type=int, default=12, help="how many annotated frames to write (default 12)")


def _run_vision(args: argparse.Namespace) -> int:
    from onboard.perception.vision_run import VisionRunError, run_vision
    vision = None
    if args.config:
        vision = _vision_section(args.config)
        if vision is None:
            return 2
    if not 1.0 <= args.hfov_deg <= 179.0:
        print("scarab vision run: --hfov-deg: expected degrees in [1, 179]", file=sys.stderr)
        return 2
    try:
        run_vision(args.source, args.out, args.calibration, vision=vision, hfov_deg=args.hfov_deg,
                   rate_hz=args.rate_hz, max_frames=args.max_frames, annotate_n=args.annotate)
    except VisionRunError as exc:
        print(f"scarab vision run: {exc}", file=sys.stderr)
        return 2
    return 0


def _vision_section(path: str):
    from onboard.config_reader import ConfigError, read_yaml_file
    from onboard.perception.vision import VisionConfigError, vision_config_from_dict
    try:
        data = read_yaml_file(path, what="a boat config with a vision: section")
        section = data.get("vision") if isinstance(data, dict) else None
        return vision_config_from_dict(section)
    except (ConfigError, VisionConfigError) as exc:
        print(f"scarab vision run: --config: {exc}", file=sys.stderr)
        return None


def add_camera_commands(subparsers) -> None:
    actions = add_group(subparsers, "camera", help="camera calibration")
    cal = add_command(actions, "calibrate", _run_calibrate,
                      help="calibrate a camera with a chessboard or ChArUco board",
                      description="Finds the board in the frames of a source (or a folder of images), calibrates "
                      "the camera (OpenCV: k1, k2, p1, p2, k3), shows the reprojection error and writes an OpenCV "
                      "FileStorage file that the boat config's cameras[].calibration takes.",
                      examples=[("scarab camera calibrate --source v4l2:///dev/video0 --board chessboard:9x6:0.025 "
                                 "--out front.yaml", "calibrate a camera live (move the board)"),
                                ("scarab camera calibrate --source shots/ --board charuco:7x5:0.04:0.03 "
                                 "--out front.yaml", "calibrate from a folder of photographs")])
    cal.add_argument("--source", required=True, help=SOURCE_HELP)
    cal.add_argument("--board", required=True,
                     help="chessboard:COLSxROWS:SQUARE_M (inner corners) or charuco:COLSxROWS:SQUARE_M:MARKER_M[:DICT]")
    cal.add_argument("--out", required=True, help="calibration file to write (.yaml or .xml)")
    cal.add_argument("--max-frames", type=int, default=200, help="frames to read at most (default 200)")
    cal.add_argument("--min-views", type=int, default=8, help="views of the board needed (default 8)")


def _run_calibrate(args: argparse.Namespace) -> int:
    from onboard.perception.calibrate import CalibrateError, calibrate_command
    try:
        return calibrate_command(args.source, args.board, args.out, max_frames=args.max_frames,
                                 min_views=args.min_views)
    except CalibrateError as exc:
        print(f"scarab camera calibrate: {exc}", file=sys.stderr)
        return 2
