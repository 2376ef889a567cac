"""`scarab sim SCENARIO`: the simulator alone, as its own process."""
from __future__ import annotations

import argparse
import json
import signal
import sys
from pathlib import Path

from onboard.progress import ProgressLine
from hil_sim.scenario import ScenarioError, autopilot_port, load_scenario, with_fidelity


def _windows(specs) -> dict[int, list[tuple[float, float]]]:
    """[(boat, start_s, end_s), ...] -> {boat: [(start_s, end_s), ...]}."""
    windows: dict[int, list[tuple[float, float]]] = {}
    for boat, start, end in specs or []:
        windows.setdefault(boat, []).append((start, end))
    return windows


def sim_command(args: argparse.Namespace) -> int:
    from hil_sim.runner import SimRunner
    from hil_sim.run_log import RunLog

    try:
        scenario = with_fidelity(load_scenario(args.scenario, seed=args.seed), args.fidelity)
    except ScenarioError as exc:
        print(f"scarab sim: {exc}", file=sys.stderr)
        return 2
    outages = _windows(getattr(args, "link_outage", None))
    faults = tuple(getattr(args, "fault", None) or ())
    try:
        from hil_sim.faults import FaultError, check_boats
        check_boats(faults, [b.boat_id for b in scenario.boats], "--fault", scenario.control_period_s)
    except FaultError as exc:
        print(f"scarab sim: {exc}", file=sys.stderr)
        return 2
    serial_outages = _windows(getattr(args, "serial_outage", None))
    serial_dir = getattr(args, "serial", None)
    if serial_outages and serial_dir is None:
        print("scarab sim: --serial-outage needs --serial DIR (the boats' serial ports)", file=sys.stderr)
        return 2
    if serial_dir is not None:
        try:
            Path(serial_dir).mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            print(f"scarab sim: cannot make the --serial folder {serial_dir} ({exc.strerror})", file=sys.stderr)
            return 2
    signing_key = None
    if getattr(args, "signing_key", None):
        from onboard.link.signing import SigningKeyError, read_key_file
        try:
            signing_key = read_key_file(args.signing_key)
        except SigningKeyError as exc:
            print(f"scarab sim: --signing-key {exc}", file=sys.stderr)
            return 2
    out_dir = Path(args.out) if args.out else None
    log = RunLog(out_dir / "sim.jsonl") if out_dir else None
    progress = ProgressLine(enabled=not args.quiet)
    try:
        runner = SimRunner(scenario, speed_factor=args.speed, port_base=args.port_base, log=log,
                           wait_for_boats=args.wait_for_boats, link_outages=outages,
                           serial_dir=serial_dir, serial_outages=serial_outages, signing_key=signing_key,
                           faults=faults)
    except OSError as exc:
        print(f"scarab sim: cannot open the autopilot ports ({exc}); is another simulator "
              f"running? try --port-base", file=sys.stderr)
        return 2
    except Exception as exc:  # a bad boat model, params file, environment field
        print(f"scarab sim: {exc}", file=sys.stderr)
        return 2

    def request_stop(signum, _frame):
        runner.stop_requested = True
    signal.signal(signal.SIGINT, request_stop)
    signal.signal(signal.SIGTERM, request_stop)

    speed_text = "max (lockstep)" if args.speed is None else f"{args.speed:g}x real time"
    print(f"scarab sim: scenario {scenario.name}, seed {scenario.seed}, speed {speed_text}"
          + (", MAVLink 2 signing on" if signing_key else ""), flush=True)
    for boat in runner.boats:
        print(f"boat {boat.boat_id} autopilot listening on udp 127.0.0.1:"
              f"{autopilot_port(args.port_base, boat.boat_id)}", flush=True)
        if boat.autopilot.serial is not None:
            port = boat.autopilot.serial
            print(f"boat {boat.boat_id} autopilot on serial {port.link_path} ({port.device_name})", flush=True)
    if log:
        log.event("start", 0.0, scenario=scenario.name, source=scenario.source_path,
                  seed=scenario.seed, speed=args.speed, control_period_s=scenario.control_period_s,
                  physics_rate_hz=scenario.physics_rate_hz,
                  boats=[{"id": b.boat_id, "model": b.model, "gps": b.gps_enabled} for b in scenario.boats],
                  environment=scenario.environment,
                  **({"faults": [f.describe() for f in runner.faults.faults]} if runner.faults else {}),
                  **({"signing": True} if signing_key else {}))

    duration_s = args.duration if args.duration else scenario.duration_s

    def on_progress(note):
        if note:
            progress.note(f"scarab sim: {note}")
            return
        attached = sum(1 for b in runner.boats if b.attached)
        progress.update(f"sim {runner.sim_time_s:7.1f}/{duration_s:.0f} s  RTF {runner.rtf_so_far:6.1f}  "
                        f"boats attached {attached}/{len(runner.boats)}")

    try:
        summary = runner.run(duration_s, on_progress=on_progress)
    finally:
        runner.close()
    progress.finish()
    result = {
        "scenario": scenario.name, "seed": scenario.seed, "ended_by": summary.ended_by,
        "sim_time_s": round(summary.sim_time_s, 3), "wall_time_s": round(summary.wall_time_s, 3),
        "rtf": round(summary.rtf, 2), "startup_wall_s": round(summary.startup_wall_s, 3),
        "lockstep_timeouts": summary.lockstep_timeouts,
        "unconfirmed_sends": summary.unconfirmed_sends,
        # lockstep only: boundary telemetry out -> each boat's command in (wall ms)
        "step_latency_p50_ms": None if summary.step_latency_p50_ms is None else round(summary.step_latency_p50_ms, 3),
        "step_latency_p99_ms": None if summary.step_latency_p99_ms is None else round(summary.step_latency_p99_ms, 3),
        "sim_cpu_pct": None if summary.sim_cpu_pct is None else round(summary.sim_cpu_pct, 1),
    }
    if log:
        log.event("end", summary.sim_time_s, **result)
        log.close()
        (out_dir / "sim-summary.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"scarab sim: {summary.ended_by} at sim {summary.sim_time_s:.1f} s, wall "
          f"{summary.wall_time_s:.1f} s, RTF {summary.rtf:.1f}", flush=True)
    return 1 if summary.ended_by == "startup_timeout" else 0
