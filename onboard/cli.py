"""`scarab`: the one console script. Subcommands import their modules lazily so
that `scarab --help` and the boat process start fast on a small computer."""
from __future__ import annotations

import argparse
import sys

_EPILOG = """\
examples:
  scarab swarm line --out runs/line          simulator + boat processes, metrics and plots
  scarab sim line --speed 1                  the simulator alone (hand-started boats / HIL)
  scarab boat --config boat.yaml             the onboard process (what systemd runs)
  scarab formation design raft-2x3           gains for a shape, written to a file boats load
  scarab bench swarm --out runs/bench        RTF, step latency and CPU as the swarm grows
"""


def _speed(text: str) -> float | None:
    """`max` -> None (lockstep, as fast as possible); a number -> real-time factor."""
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'max' or a positive number, got {text!r}")
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected 'max' or a positive number, got {text!r}")
    return value


def _link_outage(text: str):
    from hil_sim.sim_command import parse_link_outage
    return parse_link_outage(text)


def _build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="scarab",
        description="SCARAB: onboard autonomy and software-in-the-loop simulation for boat swarms.",
        epilog=_EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    boat = sub.add_parser("boat", help="run the onboard process of one boat",
                          description="The onboard process: autopilot link, estimation, "
                          "formation/mission, heading and speed control.")
    boat.add_argument("--config", required=True, help="boat configuration YAML")
    boat.add_argument("--log", default=None, help="structured log (JSON lines); overrides log.path")

    sim = sub.add_parser("sim", help="run the simulator alone (water, autopilots)",
                         description="The simulator: hydrodynamics, wind, waves, current and one "
                         "emulated ArduPilot Rover autopilot per boat on UDP 127.0.0.1:14550+10*(i-1).")
    sim.add_argument("scenario", help="scenario name (e.g. line) or path to a scenario YAML")
    sim.add_argument("--speed", type=_speed, default=1.0,
                     help="'max' = lockstep with the boats, as fast as possible; a number = "
                     "real-time factor, never waits for boats (default 1)")
    sim.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    sim.add_argument("--out", default=None, help="folder for the simulator log (default: none)")
    sim.add_argument("--duration", type=float, default=None, help="sim seconds to run (default: scenario)")
    sim.add_argument("--wait-for-boats", action="store_true",
                     help="hold time at 0 until every boat's companion has connected")
    sim.add_argument("--port-base", type=int, default=14550, help="UDP port of boat 1 (default 14550)")
    sim.add_argument("--quiet", action="store_true", help="no progress line")
    sim.add_argument("--fidelity", choices=["sensor", "camera"], default=None,
                     help="relative sensing: records from truth (sensor) or rendered frames (camera)")
    sim.add_argument("--link-outage", action="append", default=[], metavar="BOAT:START_S:END_S",
                     type=_link_outage, help="drop all MAVLink traffic of a boat's autopilot over a "
                     "window of scenario time (repeatable; for link-loss tests)")

    swarm = sub.add_parser("swarm", help="simulator plus one boat process per boat; metrics and plots",
                           description="Starts `scarab sim` and one `scarab boat` per boat as separate "
                           "processes, shows progress, stops everything at the end or on Ctrl-C, and "
                           "writes DIR/metrics.json, the logs and plots.")
    swarm.add_argument("scenario", help="scenario name (e.g. line) or path to a scenario YAML")
    swarm.add_argument("--out", required=True, help="output folder")
    swarm.add_argument("--speed", type=_speed, default=None, help="'max' (default) or a real-time factor")
    swarm.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    swarm.add_argument("--output-mode", choices=["steer_throttle", "guided"], default=None,
                       help="override every boat's output mode")
    swarm.add_argument("--duration", type=float, default=None, help="sim seconds to run at most")
    swarm.add_argument("--port-base", type=int, default=14550, help="UDP port of boat 1 (default 14550)")
    swarm.add_argument("--no-plots", action="store_true", help="skip the plots")
    swarm.add_argument("--fidelity", choices=["sensor", "camera"], default=None,
                       help="relative sensing: records made from truth (sensor, fast) or rendered "
                       "frames through the real detector (camera); default: the scenario's")

    bench = sub.add_parser("bench", help="benchmarks (tables and JSON)")
    bsub = bench.add_subparsers(dest="bench_command", metavar="BENCHMARK")
    bench_swarm = bsub.add_parser("swarm", help="RTF, control step latency and CPU per boat as the swarm grows",
                                  description="Runs `scarab swarm` at --speed max for 1, 6, 9 and 25 boats "
                                  "and writes DIR/swarm.json.")
    bench_swarm.add_argument("--out", required=True, help="output folder")
    bench_swarm.add_argument("--sizes", default="1,6,9,25", help="swarm sizes (default 1,6,9,25)")
    bench_swarm.add_argument("--duration", type=float, default=60.0, help="sim seconds per size (default 60)")
    bench_swarm.add_argument("--port-base", type=int, default=14550, help="UDP port of boat 1")
    bench_tags = bsub.add_parser("tags", help="AprilTag detection and pose accuracy against range and angle",
                                 description="Renders the docking cube's tags at 2-40 m and 0/45 degrees on "
                                 "the default camera, runs both detectors and writes DIR/tags.json.")
    bench_tags.add_argument("--out", required=True, help="output folder")
    bench_tags.add_argument("--quick", action="store_true", help="few frames per cell (a smoke run)")

    formation = sub.add_parser("formation", help="formation tools")
    fsub = formation.add_subparsers(dest="formation_command", metavar="ACTION")
    design = fsub.add_parser("design", help="design the gains of a shape and sensing graph")
    design.add_argument("shape", help="shape name (e.g. raft-2x3) or path to a shape YAML")
    design.add_argument("--out", default=None, help="gains file to write")
    __import__("onboard.field.params_command", fromlist=["register"]).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = _build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    try:
        if hasattr(args, "handler"):
            return args.handler(args)
        if args.command == "boat":
            from onboard.app import main as boat_main
            return boat_main(args.config, args.log)
        if args.command == "sim":
            from hil_sim.sim_command import sim_command
            return sim_command(args)
        if args.command == "swarm":
            from hil_sim.swarm import swarm_command
            return swarm_command(args)
        if args.command == "bench":
            if args.bench_command == "swarm":
                from hil_sim.bench_swarm import bench_swarm_command
                try:
                    sizes = [int(v) for v in args.sizes.split(",") if v.strip()]
                except ValueError:
                    parser.error(f"--sizes: expected numbers like 1,6,9,25, got {args.sizes!r}")
                return bench_swarm_command(args.out, sizes, args.duration, args.port_base)
            if args.bench_command == "tags":
                from hil_sim.bench_tags import bench_tags_command
                return bench_tags_command(args.out, quick=args.quick)
            parser.parse_args(["bench", "--help"])
            return 2
        if args.command == "formation":
            if args.formation_command != "design":
                parser.parse_args(["formation", "--help"])
                return 2
            from onboard.formation.gain_design import design_command
            return design_command(args.shape, args.out)
    except KeyboardInterrupt:
        print("scarab: interrupted", file=sys.stderr)
        return 130
    parser.print_help()
    return 2


if __name__ == "__main__":
    sys.exit(main())
