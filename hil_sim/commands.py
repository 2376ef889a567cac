"""The simulator's `scarab` commands: `sim`, `swarm`, `bench swarm`, `bench tags`.

Each `add_*` function is one line of pyproject.toml's `scarab.commands` group
(onboard/cli.py says how commands are registered). Handlers import their
modules when they run.
"""
from __future__ import annotations

import argparse

from onboard.cli import add_command, add_group


def speed_factor(text: str) -> float | None:
    """`max` -> None (lockstep, as fast as possible); a number -> real-time factor."""
    if text == "max":
        return None
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected 'max' or a positive number, got {text!r}") from None
    if value <= 0:
        raise argparse.ArgumentTypeError(f"expected 'max' or a positive number, got {text!r}")
    return value


def link_outage(text: str) -> tuple[int, float, float]:
    """`BOAT:START_S:END_S` -> (boat, start, end); scenario seconds."""
    try:
        boat, start, end = text.split(":")
        parsed = int(boat), float(start), float(end)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected BOAT:START_S:END_S, got {text!r}") from None
    if parsed[2] <= parsed[1]:
        raise argparse.ArgumentTypeError(f"outage must end after it starts, got {text!r}")
    return parsed


def fault_argument(text: str):
    """`KIND:BOAT:START_S:END_S[:KEY=VALUE,...]` -> a Fault (hil_sim/faults.py)."""
    from hil_sim.faults import FaultError, fault_from_text
    try:
        return fault_from_text(text)
    except FaultError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


FAULT_HELP = ("inject a fault over a window of scenario time (repeatable): KIND:BOAT:START_S:END_S"
              "[:KEY=VALUE,...] with KIND link_drop, link_delay (delay_ms=N), gps_loss, camera_blackout, "
              "fog (visibility_m=M), sensor_noise (sigma_dn=N), low_light (light_level=L), "
              "glare (intensity=I,sun_azimuth_deg=A[,sun_elevation_deg=E]), dirty_lens (coverage=C), gust "
              "(speed_mps=V[,direction_deg=D]) or thruster "
              "(pod=N, mode=dead|stuck|weak, value=X); END_S empty or 'end' = until the run ends; "
              "disable:BOAT:START_S stops a bay for good (docs/faults.md)")


def swarm_sizes(text: str) -> list[int]:
    """`1,6,9,25` -> [1, 6, 9, 25]."""
    try:
        return [int(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected numbers like 1,6,9,25, got {text!r}") from None


def add_sim_command(subparsers) -> None:
    sim = add_command(subparsers, "sim", _run_sim, help="run the simulator alone (water, autopilots)",
                      description="The simulator: hydrodynamics, wind, waves, current and one "
                      "emulated ArduPilot Rover autopilot per boat on UDP 127.0.0.1:14550+10*(i-1).",
                      examples=[("scarab sim line --speed 1", "the simulator alone (hand-started boats / HIL)"),
                                ("scarab sim line --serial /tmp/scarab-tty",
                                 "each autopilot also on a pty, /tmp/scarab-tty/boat1, ...")])
    sim.add_argument("scenario", help="scenario name (e.g. line) or path to a scenario YAML")
    sim.add_argument("--speed", type=speed_factor, default=1.0,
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
                     type=link_outage, help="drop all MAVLink traffic of a boat's autopilot over a "
                     "window of scenario time (repeatable; the same as --fault link_drop:BOAT:START_S:END_S)")
    sim.add_argument("--fault", action="append", default=[], metavar="KIND:BOAT:START_S:END_S[:K=V,...]",
                     type=fault_argument, help=FAULT_HELP)
    sim.add_argument("--signing-key", default=None, metavar="FILE",
                     help="MAVLink 2 signing on in every emulated autopilot with this key (as after "
                     "SETUP_SIGNING): unsigned or wrongly signed commands are refused")
    sim.add_argument("--serial", default=None, metavar="DIR",
                     help="also give each boat's autopilot a serial port: a pseudo-terminal at "
                     "DIR/boat<id>, which a boat names as it would /dev/ttyACM0 "
                     "(autopilot.url: serial:///.../DIR/boat1:115200)")
    sim.add_argument("--serial-outage", action="append", default=[], metavar="BOAT:START_S:END_S",
                     type=link_outage, help="unplug a boat's serial port (the device vanishes) over a "
                     "window of scenario time; it comes back as a new pty behind the same path "
                     "(repeatable; needs --serial)")


def _run_sim(args: argparse.Namespace) -> int:
    from hil_sim.sim_command import sim_command
    return sim_command(args)


def add_swarm_command(subparsers) -> None:
    swarm = add_command(subparsers, "swarm", _run_swarm,
                        help="simulator plus one boat process per boat; metrics and plots",
                        description="Starts `scarab sim` and one `scarab boat` per boat as separate "
                        "processes, shows progress, stops everything at the end or on Ctrl-C, and "
                        "writes DIR/metrics.json, the logs and plots. Plots need the [sim] extra, "
                        "formation scenarios the [design] extra.",
                        examples=[("scarab swarm line --out runs/line",
                                   "simulator + boat processes, metrics and plots")])
    swarm.add_argument("scenario", help="scenario name (e.g. line) or path to a scenario YAML")
    swarm.add_argument("--out", required=True, help="output folder")
    swarm.add_argument("--speed", type=speed_factor, default=None, help="'max' (default) or a real-time factor")
    swarm.add_argument("--seed", type=int, default=None, help="random seed (default: the scenario's)")
    swarm.add_argument("--output-mode", choices=["steer_throttle", "guided"], default=None,
                       help="override every boat's output mode")
    swarm.add_argument("--duration", type=float, default=None, help="sim seconds to run at most")
    swarm.add_argument("--port-base", type=int, default=14550, help="UDP port of boat 1 (default 14550)")
    swarm.add_argument("--no-plots", action="store_true", help="skip the plots")
    swarm.add_argument("--fidelity", choices=["sensor", "camera"], default=None,
                       help="relative sensing: records made from truth (sensor, fast) or rendered "
                       "frames through the real detector (camera); default: the scenario's")
    swarm.add_argument("--signing-key", default=None, metavar="FILE",
                       help="MAVLink 2 signing on the autopilot links: the emulated autopilots and "
                       "every boat (autopilot.signing_key) use this key")
    swarm.add_argument("--kill-boat", action="append", default=[], metavar="BOAT:AT_S",
                       help="SIGKILL boat BOAT's process at sim time AT_S and restart it at once, as "
                       "systemd would (a crash test; repeatable)")
    swarm.add_argument("--fault", action="append", default=[], metavar="KIND:BOAT:START_S:END_S[:K=V,...]",
                       type=fault_argument, help=FAULT_HELP + "; added to the scenario's own faults")
    swarm.add_argument("--rf", action="store_true",
                       help="the boats on the Zenoh bus (loopback only; needs the [rf] extra), so "
                       "`scarab monitor --rf-config DIR/shore-rf.yaml` can watch and command them")


def _run_swarm(args: argparse.Namespace) -> int:
    from hil_sim.swarm import swarm_command
    return swarm_command(args)


def add_bench_commands(subparsers) -> None:
    benchmarks = add_group(subparsers, "bench", help="benchmarks (tables and JSON)", metavar="BENCHMARK")
    swarm = add_command(benchmarks, "swarm", _run_bench_swarm,
                        help="RTF, control step latency and CPU per boat as the swarm grows",
                        description="Runs `scarab swarm` at --speed max for 1, 6, 9 and 25 boats "
                        "and writes DIR/swarm.json.",
                        examples=[("scarab bench swarm --out runs/bench",
                                   "RTF, step latency and CPU as the swarm grows")])
    swarm.add_argument("--out", required=True, help="output folder")
    swarm.add_argument("--sizes", type=swarm_sizes, default="1,6,9,25", help="swarm sizes (default 1,6,9,25)")
    swarm.add_argument("--duration", type=float, default=60.0, help="sim seconds per size (default 60)")
    swarm.add_argument("--port-base", type=int, default=14550, help="UDP port of boat 1")
    tags = add_command(benchmarks, "tags", _run_bench_tags,
                       help="AprilTag detection and pose accuracy against range and angle",
                       description="Renders the docking cube's tags at 2-40 m and 0/45 degrees on "
                       "the default camera, runs both detectors and writes DIR/tags.json.",
                       examples=[("scarab bench tags --out runs/tags --quick",
                                  "tag detection and pose error against range (smoke run)")])
    tags.add_argument("--out", required=True, help="output folder")
    tags.add_argument("--quick", action="store_true", help="few frames per cell (a smoke run)")


def _run_bench_swarm(args: argparse.Namespace) -> int:
    from hil_sim.bench_swarm import bench_swarm_command
    return bench_swarm_command(args.out, args.sizes, args.duration, args.port_base)


def _run_bench_tags(args: argparse.Namespace) -> int:
    from hil_sim.bench_tags import bench_tags_command
    return bench_tags_command(args.out, quick=args.quick)
