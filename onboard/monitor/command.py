"""`scarab monitor`: the shore's web page over the bus, or a finished run's replay.

Where it lives: a shore program is neither the boat process nor the simulator.
It sits in onboard/ beside the other field tools (`scarab params`, onboard/field/)
because it ships with the boat's own install (a crew's laptop needs `pip install
'scarab[rf]'`, not the simulator) and it speaks the boats' own bus schema and log
format (onboard/comms/); it imports nothing of hil_sim, and no boat imports it.
"""
from __future__ import annotations

import argparse
import signal
import sys
import threading

from onboard.cli import add_command, require_extra
from onboard.endpoints import split_host_port

DEFAULT_LISTEN = "127.0.0.1:8080"


def listen_address(text: str) -> tuple[str, int]:
    """`HOST:PORT` -> (host, port) for --listen."""
    try:
        _, host, port = split_host_port(f"http:{text}", ("http",), "HOST:PORT")
    except ValueError as exc:
        raise argparse.ArgumentTypeError(f"{exc}, got {text!r}") from None
    return host, port


def register(subparsers) -> None:
    monitor = add_command(
        subparsers, "monitor", _run,
        help="shore web page over the RF bus (live), or a finished run's replay",
        description="Joins the fleet's Zenoh bus (only where RF is allowed) and serves a page: the boats "
        "on a map made from their own estimates and what they see of each other, a tile per boat "
        "(mode, health, battery; coloured on trouble), the formation error over time, and buttons for "
        "the swarm commands (hold, resume, change shape, return), each asking for a confirmation. "
        "With --replay it shows a finished run from its logs instead, with a time slider.",
        examples=[("scarab monitor --rf-config runs/raft/shore-rf.yaml", "watch and command a live swarm "
                   "(scarab swarm ... --rf)"),
                  ("scarab monitor --replay runs/raft --listen 127.0.0.1:8081", "replay a finished run")])
    source = monitor.add_mutually_exclusive_group(required=True)
    source.add_argument("--rf-config", metavar="FILE",
                        help="YAML with the fleet's rf: section (a boat's config, or the shore-rf.yaml "
                        "scarab swarm --rf writes)")
    source.add_argument("--replay", nargs="+", metavar="PATH",
                        help="a run folder (boat-<i>.jsonl) or boat log files")
    monitor.add_argument("--listen", type=listen_address, default=DEFAULT_LISTEN, metavar="HOST:PORT",
                         help=f"where the page is served (default {DEFAULT_LISTEN}: this computer only)")
    monitor.add_argument("--shape", action="append", default=[], metavar="FILE",
                         help="a shape or gains file to fit, besides the shipped shapes (repeatable)")


def _run(args: argparse.Namespace) -> int:
    from onboard.config_reader import ConfigError
    from onboard.monitor.replay import Replay, ReplayError
    from onboard.monitor.server import MonitorServer
    from onboard.monitor.shapes import ShapeBook
    from onboard.monitor.sources import LiveSource, ReplaySource

    try:
        shapes = ShapeBook(args.shape)
    except (OSError, ValueError) as exc:
        print(f"scarab monitor: --shape: {exc}", file=sys.stderr)
        return 2
    if args.replay:
        try:
            source = ReplaySource(Replay(args.replay, shapes))
        except ReplayError as exc:
            print(f"scarab monitor: {exc}", file=sys.stderr)
            return 2
        what = f"replay of {', '.join(args.replay)}"
    else:
        require_extra("rf")
        from onboard.comms.bus import BusUnavailable
        from onboard.comms.config import load_rf_file
        from onboard.monitor.shore_link import ShoreLink
        try:
            rf = load_rf_file(args.rf_config)
        except ConfigError as exc:
            print(f"scarab monitor: {exc}", file=sys.stderr)
            return 2
        source = LiveSource(ShoreLink(rf), shapes)
        try:
            source.start()
        except BusUnavailable as exc:
            print(f"scarab monitor: {exc}", file=sys.stderr)
            return 1
        what = f"live, fleet {rf.fleet}"
    host, port = args.listen
    try:
        server = MonitorServer(source, host, port)
    except OSError as exc:
        source.close()
        print(f"scarab monitor: cannot serve on {host}:{port}: {exc.strerror or exc}", file=sys.stderr)
        return 1
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    server.start()
    bound_host, bound_port = server.address
    print(f"scarab monitor: http://{bound_host}:{bound_port}/ ({what}); Ctrl-C to stop", flush=True)
    try:
        stop.wait()
    finally:
        server.close()
        source.close()
    return 0
