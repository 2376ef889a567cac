"""`scarab swarm SCENARIO --out DIR`: the SITL swarm launch.

Starts the simulator and one boat process per boat as separate OS processes
(the boat processes are the exact onboard code, talking MAVLink over UDP to
the emulated autopilots), waits for the run to end or for Ctrl-C, stops every
process cleanly, then writes DIR/metrics.json and the plots from the logs.
`--kill-boat BOAT:AT_S` SIGKILLs a boat's process once the simulator's log has
reached AT_S and starts it again at once with the same config, as systemd's
Restart= would (its log appends a new run; metrics.json lists the kills). A
`disable` fault (the scenario's or `--fault disable:BOAT:START_S`) SIGKILLs the
boat's process at START_S and does not start it again (metrics.json lists it under
`boats_disabled`).

Files in DIR:
  boat-<i>.yaml      the config each boat process was started with
  boat-<i>.jsonl     each boat's own structured log
  boat-<i>.out       each boat's stdout/stderr
  sim.jsonl          the simulator's log (truth per boat per control step, events)
  shore-rf.yaml      with --rf: the bus settings for `scarab monitor --rf-config`
  sim-summary.json   the simulator's timing summary
  metrics.json       the run's figures
  *.png              plots
"""
from __future__ import annotations

import argparse
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from dataclasses import replace

import yaml

from hil_sim.faults import FaultError, check_boats, disabled_bays, fault_text
from hil_sim.scenario import (Scenario, ScenarioError, autopilot_port, deep_merge, load_scenario,
                              with_fidelity)
from onboard.cli import require_extra
from onboard.perception.wire import perception_port

BOAT_STOP_GRACE_S = 5.0
GAINS_FILE = "gains.json"


def bus_port(port_base: int, boat_id: int) -> int:
    """Boat i's Zenoh listener with --rf: TCP on its autopilot port + 2."""
    return autopilot_port(port_base, boat_id) + 2


def rf_fleet(port_base: int) -> str:
    """The simulated crew's fleet name: one per port block, so two runs never mix."""
    return f"sim{port_base}"


def bus_endpoint(port_base: int, boat_id: int) -> str:
    return f"tcp/127.0.0.1:{bus_port(port_base, boat_id)}"


def boat_rf_section(scenario: Scenario, boat_id: int, port_base: int) -> dict[str, Any]:
    """--rf: every boat a Zenoh peer on loopback, listening on its own port and
    connecting to every other boat's (no scouting: nothing leaves the machine)."""
    return {"allowed": True, "fleet": rf_fleet(port_base), "mode": "peer",
            "listen": [bus_endpoint(port_base, boat_id)],
            "connect": [bus_endpoint(port_base, b.boat_id) for b in scenario.boats if b.boat_id != boat_id],
            "multicast_scouting": False}


def shore_rf_section(scenario: Scenario, port_base: int) -> dict[str, Any]:
    """The monitor's side of --rf: a peer connecting to every boat."""
    return {"allowed": True, "fleet": rf_fleet(port_base), "mode": "peer", "listen": [],
            "connect": [bus_endpoint(port_base, b.boat_id) for b in scenario.boats],
            "multicast_scouting": False}


def boat_config_for(scenario: Scenario, boat_index: int, out_dir: Path, port_base: int,
                    output_mode: str | None, rf: bool = False, signing_key: str | None = None) -> dict[str, Any]:
    spec = scenario.boats[boat_index]
    fixed: dict[str, Any] = {
        "boat_id": spec.boat_id,
        "autopilot": {"url": f"udpout:127.0.0.1:{autopilot_port(port_base, spec.boat_id)}"},
        "log": {"path": str(out_dir / f"boat-{spec.boat_id}.jsonl")},
    }
    if output_mode:
        fixed["output_mode"] = output_mode
    if scenario.fleet is not None:
        fixed["mission"] = {"formation": {"gains_file": str(out_dir / GAINS_FILE)}}
    if spec.boat_config.get("mission", {}).get("type") == "dock" and scenario.cube:
        fixed["mission"] = {"cube": dict(scenario.cube)}    # the cube's known world pose
    if scenario.sensing.get("fidelity", "none") != "none":
        fixed["perception"] = {"url": f"tcp:127.0.0.1:{perception_port(autopilot_port(port_base, spec.boat_id))}"}
    if rf:
        fixed["rf"] = boat_rf_section(scenario, spec.boat_id, port_base)
    if signing_key:
        fixed["autopilot"]["signing_key"] = str(Path(signing_key).resolve())
    return deep_merge(spec.boat_config, fixed)


def design_fleet_gains(scenario: Scenario, out_dir: Path) -> Path:
    """The formation gains every boat loads, designed once per run off the boats."""
    from onboard.formation.gain_design import design_gains
    from onboard.formation.gains_file import save_gains
    from onboard.formation.shapes import load_shape

    return save_gains(out_dir / GAINS_FILE, design_gains(load_shape(scenario.fleet.shape)))


def with_faults(scenario: Scenario, faults) -> Scenario:
    """The scenario with the command line's faults added to its own: the metrics
    then score the faults the run had."""
    if not faults:
        return scenario
    check_boats(faults, [b.boat_id for b in scenario.boats], "--fault", scenario.control_period_s)
    return replace(scenario, faults=scenario.faults + tuple(faults))


def _python_command(*args: str) -> list[str]:
    return [sys.executable, "-m", "onboard.cli", *args]


def _scenario_started(sim_log: Path) -> bool:
    """Whether the simulator has logged its scenario start (every boat attached):
    it is among the log's first lines."""
    try:
        with sim_log.open("rb") as f:
            return b'"event":"scenario_start"' in f.read(65536)
    except OSError:
        return False


def parse_kills(texts: list[str] | None) -> list[tuple[int, float]]:
    """`--kill-boat BOAT:AT_S` values as (boat id, sim seconds), in time order."""
    kills = []
    for text in texts or []:
        try:
            boat, at = text.split(":")
            kills.append((int(boat), float(at)))
        except ValueError:
            raise ValueError(f"--kill-boat: expected BOAT:AT_S (e.g. 3:40), got {text!r}") from None
    return sorted(kills, key=lambda k: k[1])


def _sim_time_s(sim_log: Path) -> float | None:
    """Sim time of the last whole record of the simulator's log (flushed every wall second)."""
    try:
        with sim_log.open("rb") as f:
            size = f.seek(0, 2)
            f.seek(max(0, size - 8192))
            tail = f.read().split(b"\n")[:-1]
    except OSError:
        return None
    for line in reversed(tail):
        try:
            t = json.loads(line).get("t")
        except ValueError:
            continue
        if isinstance(t, (int, float)):
            return float(t)
    return None


def _cpu_seconds(pid: int) -> float | None:
    """User + system CPU time of a live process (Linux /proc); None elsewhere."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
    except (OSError, IndexError, ValueError):
        return None


def _stop(process: subprocess.Popen, grace_s: float) -> None:
    """SIGINT (clean shutdown), then SIGTERM, then SIGKILL."""
    for sig in (signal.SIGINT, signal.SIGTERM):
        if process.poll() is not None:
            return
        process.send_signal(sig)
        try:
            process.wait(timeout=grace_s)
            return
        except subprocess.TimeoutExpired:
            continue
    if process.poll() is None:
        process.kill()
        process.wait()


def _yield_to_simulator(pid: int) -> None:
    """In lockstep, run a boat process as SCHED_BATCH: its wake-up on telemetry
    then does not preempt the simulator, which is sending the other boats
    theirs. On a machine with fewer cores than processes the simulator is the
    one serial part of every step, and being preempted by each boat it woke
    cost a tenth of the real-time factor. Only scheduling changes: the lockstep
    makes the run the same. Unprivileged, and skipped where unsupported."""
    try:
        os.sched_setscheduler(pid, os.SCHED_BATCH, os.sched_param(0))
    except (AttributeError, OSError):
        pass


def _has_terminal() -> bool:
    """Whether this process has a controlling terminal (whose Ctrl-C reaches
    every process of the foreground group)."""
    try:
        os.close(os.open("/dev/tty", os.O_RDONLY | os.O_NOCTTY))
        return True
    except OSError:
        return False


def _interrupt(signum, _frame):
    raise KeyboardInterrupt


def swarm_command(args: argparse.Namespace) -> int:
    # explicit, so a launcher started in the background (where SIGINT may be
    # ignored) or stopped by SIGTERM (systemd, CI) still shuts down in order
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    if not args.no_plots:
        require_extra("sim")      # the plots: find it missing before the run, not after
    try:
        scenario = with_fidelity(load_scenario(args.scenario, seed=args.seed), args.fidelity)
        scenario = with_faults(scenario, getattr(args, "fault", None) or ())
    except (ScenarioError, FaultError) as exc:
        print(f"scarab swarm: {exc}", file=sys.stderr)
        return 2
    try:
        kills_wanted = parse_kills(getattr(args, "kill_boat", None))
    except ValueError as exc:
        print(f"scarab swarm: {exc}", file=sys.stderr)
        return 2
    unknown = sorted({b for b, _ in kills_wanted} - {spec.boat_id for spec in scenario.boats})
    if unknown:
        print(f"scarab swarm: --kill-boat: scenario {scenario.name} has no boat {unknown[0]}", file=sys.stderr)
        return 2
    out_dir = Path(args.out)
    out_dir.mkdir(parents=True, exist_ok=True)
    rf = getattr(args, "rf", False) or scenario.rf_bus
    if rf:
        require_extra("rf")
    for stale in ("metrics.json", "sim.jsonl", "sim-summary.json", "shore-rf.yaml"):
        (out_dir / stale).unlink(missing_ok=True)
    for stale in out_dir.glob("boat-*.jsonl"):
        stale.unlink()

    if scenario.fleet is not None:
        require_extra("design")
        from onboard.formation.gain_design import GainDesignError
        try:
            gains_path = design_fleet_gains(scenario, out_dir)
        except GainDesignError as exc:
            print(f"scarab swarm: shape {scenario.fleet.shape}: {exc}", file=sys.stderr)
            return 2
        print(f"scarab swarm: formation gains for {scenario.fleet.shape} in {gains_path}", flush=True)
    config_paths = []
    for index, spec in enumerate(scenario.boats):
        config = boat_config_for(scenario, index, out_dir, args.port_base, args.output_mode, rf=rf,
                                 signing_key=getattr(args, "signing_key", None))
        path = out_dir / f"boat-{spec.boat_id}.yaml"
        path.write_text(yaml.safe_dump(config, sort_keys=False))
        config_paths.append(path)
    # Fail before starting anything if a boat config would be refused.
    from onboard.config import ConfigError, load_config
    for path in config_paths:
        try:
            load_config(str(path))
        except ConfigError as exc:
            print(f"scarab swarm: scenario {scenario.name} makes a bad boat config: {exc}", file=sys.stderr)
            return 2

    if rf:
        shore = out_dir / "shore-rf.yaml"
        shore.write_text(yaml.safe_dump({"rf": shore_rf_section(scenario, args.port_base)}, sort_keys=False))
        print(f"scarab swarm: RF bus on (fleet {rf_fleet(args.port_base)}, loopback only); watch it with "
              f"scarab monitor --rf-config {shore}", flush=True)
    speed = "max" if args.speed is None else f"{args.speed:g}"
    sim_args = ["sim", scenario.source_path, "--speed", speed, "--seed", str(scenario.seed),
                "--out", str(out_dir), "--wait-for-boats", "--port-base", str(args.port_base)]
    if args.duration:
        sim_args += ["--duration", str(args.duration)]
    if args.fidelity:
        sim_args += ["--fidelity", args.fidelity]
    if getattr(args, "signing_key", None):
        sim_args += ["--signing-key", args.signing_key]
    for fault in getattr(args, "fault", None) or []:
        sim_args += ["--fault", fault_text(fault)]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    print(f"scarab swarm: {scenario.name} with {len(scenario.boats)} boat(s), seed {scenario.seed}, "
          f"speed {speed}; output in {out_dir}", flush=True)
    # On a terminal the children get sessions of their own, out of reach of its
    # Ctrl-C: this process stops them in order, simulator first, so every log is
    # closed properly. Without one (a campaign's run) they stay in this process's
    # group, so the whole run is one group that its owner can end at once.
    own_sessions = _has_terminal()
    sim = subprocess.Popen(_python_command(*sim_args), env=env, start_new_session=own_sessions)
    boats: list[tuple[int, subprocess.Popen]] = []
    boat_cpu_s: dict[int, float] = {}
    boat_cpu_before: dict[int, float] = {}     # CPU of a boat's killed processes
    boat_cpu_at_start: dict[int, float] = {}
    boats_started_wall = last_sample_wall = time.monotonic()
    interrupted = False
    config_of = {spec.boat_id: path for spec, path in zip(scenario.boats, config_paths)}

    def start_boat(boat_id: int, mode: str) -> subprocess.Popen:
        with (out_dir / f"boat-{boat_id}.out").open(mode) as out_file:
            process = subprocess.Popen(_python_command("boat", "--config", str(config_of[boat_id])),
                                       stdout=out_file, stderr=subprocess.STDOUT, env=env,
                                       start_new_session=own_sessions)
        if args.speed is None:
            _yield_to_simulator(process.pid)
        return process

    # (sim time, boat id, started again?): the kills, and the disabled bays' stops
    stops_wanted = [(at_s, boat_id, True) for boat_id, at_s in kills_wanted]
    stops_wanted += [(at_s, boat_id, False) for boat_id, at_s in disabled_bays(scenario.faults).items()]
    kills = sorted(stops_wanted, key=lambda k: k[0])
    killed: list[dict[str, Any]] = []
    disabled: list[dict[str, Any]] = []
    try:
        for spec in scenario.boats:
            boats.append((spec.boat_id, start_boat(spec.boat_id, "w")))
        reported_dead: set[int] = set()
        boats_started_wall = last_sample_wall = time.monotonic()
        while sim.poll() is None:
            now_sim_s = _sim_time_s(out_dir / "sim.jsonl") if kills else None
            while kills and now_sim_s is not None and now_sim_s >= kills[0][0]:
                # SIGKILL, then (a kill, not a disabled bay) start it again at once, as
                # systemd's Restart= would
                _, boat_id, restart = kills.pop(0)
                index = [b for b, _ in boats].index(boat_id)
                process = boats[index][1]
                if process.poll() is not None:
                    continue             # already stopped for good
                boat_cpu_before[boat_id] = boat_cpu_s.get(boat_id, 0.0)
                process.kill()
                process.wait()
                (killed if restart else disabled).append({"boat": boat_id, "at_sim_s": now_sim_s,
                                                          "wall_s": round(time.time(), 3)})
                if not restart:
                    reported_dead.add(boat_id)      # its exit is the fault's, not news
                print(f"\nscarab swarm: killed boat {boat_id} (SIGKILL) at sim {now_sim_s:.1f} s; "
                      + ("restarting it" if restart else "disabled: not restarting it"),
                      file=sys.stderr, flush=True)
                if restart:
                    boats[index] = (boat_id, start_boat(boat_id, "a"))
            # once the scenario has started, the boats' CPU is their control work,
            # not their start-up: the baseline is the first sample after that
            taking_baseline = not boat_cpu_at_start and _scenario_started(out_dir / "sim.jsonl")
            for boat_id, process in boats:
                # sampled while alive: /proc forgets a process once it is reaped
                cpu = _cpu_seconds(process.pid) if process.poll() is None else None
                if cpu is not None:
                    boat_cpu_s[boat_id] = boat_cpu_before.get(boat_id, 0.0) + cpu
                    last_sample_wall = time.monotonic()
            if taking_baseline:
                boat_cpu_at_start = dict(boat_cpu_s)
                boats_started_wall = last_sample_wall
            for boat_id, process in boats:
                if process.poll() is not None and boat_id not in reported_dead:
                    reported_dead.add(boat_id)
                    print(f"\nscarab swarm: boat {boat_id} process exited with code {process.returncode}; "
                          f"see {out_dir / f'boat-{boat_id}.out'}", file=sys.stderr, flush=True)
            time.sleep(0.2)
    except KeyboardInterrupt:
        interrupted = True
        print("\nscarab swarm: interrupted, stopping the simulator and the boats", file=sys.stderr, flush=True)
        _stop(sim, BOAT_STOP_GRACE_S)
    finally:
        if sim.poll() is None:
            _stop(sim, BOAT_STOP_GRACE_S)
        for _, process in boats:
            _stop(process, BOAT_STOP_GRACE_S)

    if sim.returncode not in (0, None) and not (out_dir / "sim.jsonl").exists():
        print(f"scarab swarm: the simulator failed (exit code {sim.returncode})", file=sys.stderr)
        return 1
    boats_wall_s = last_sample_wall - boats_started_wall
    used_s = [cpu - boat_cpu_at_start.get(boat_id, 0.0) for boat_id, cpu in boat_cpu_s.items()]
    cpu_per_boat_pct = (round(100.0 * sum(used_s) / len(used_s) / boats_wall_s, 1)
                        if used_s and boats_wall_s > 0 else None)
    from hil_sim.metrics import write_metrics
    try:
        extra: dict[str, Any] = {"cpu_per_boat_pct": cpu_per_boat_pct}
        if kills_wanted:
            extra["boats_killed"] = killed
        if disabled:
            extra["boats_disabled"] = disabled
        metrics = write_metrics(scenario, out_dir, completed=not interrupted, extra=extra)
    except Exception as exc:
        print(f"scarab swarm: could not compute metrics: {exc}", file=sys.stderr)
        return 1
    if not args.no_plots:
        from hil_sim.plots import write_plots
        for path in write_plots(scenario, out_dir):
            print(f"scarab swarm: plot {path}")
    print(f"scarab swarm: metrics {out_dir / 'metrics.json'}")
    print(json.dumps(metrics, indent=2))
    if interrupted:
        return 130
    return 0 if sim.returncode == 0 else 1
