"""`scarab bench swarm --out DIR`: how fast the SITL swarm runs as it grows.

For each swarm size it runs the real thing (`scarab swarm` at --speed max: the
simulator and one boat process per boat, all over UDP/TCP on loopback) for a
fixed stretch of sim time and reports the real-time factor, the control step
latency per boat (measured by the simulator: from a boundary's telemetry leaving
it to that boat's command arriving, so decoding, estimation, control and both
socket hops) and the CPU one boat process uses. In the same run it measures
the lockstep floor for that size (hil_sim/lockstep_floor.py: as many processes
exchanging the same MAVLink traffic per step, with no physics, sensing or
control) and reports the real-time factor as a share of it. Prints a table and
writes DIR/swarm.json.
"""
from __future__ import annotations

import json
import subprocess
import sys
import time
from pathlib import Path

from hil_sim.lockstep_floor import measure_floor

# boats -> scenario; a single boat runs the line crossing
SIZES = {1: "line", 6: "raft-2x3", 9: "grid-3x3", 25: "grid-5x5"}
PAPER_RTF = 0.15   # the paper's Gazebo run of six boats (section 4)


def run_size(boats: int, scenario: str, out_dir: Path, duration_s: float, port_base: int) -> dict:
    run_dir = out_dir / f"swarm-{boats}"
    started = time.monotonic()
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", scenario, "--out", str(run_dir), "--speed", "max",
         "--duration", str(duration_s), "--no-plots", "--port-base", str(port_base)],
        capture_output=True, text=True)
    if result.returncode != 0:
        tail = (result.stderr or result.stdout).strip().splitlines()[-1:] or ["no output"]
        raise RuntimeError(f"{scenario} with {boats} boats failed: {tail[0]}")
    metrics = json.loads((run_dir / "metrics.json").read_text())
    timing = json.loads((run_dir / "sim-summary.json").read_text())
    return {
        "boats": boats,
        "scenario": scenario,
        "sim_time_s": metrics["sim_time_s"],
        "wall_time_s": metrics["wall_time_s"],
        "rtf": metrics["rtf"],
        "step_latency_p50_ms": timing.get("step_latency_p50_ms"),
        "step_latency_p99_ms": timing.get("step_latency_p99_ms"),
        "cpu_per_boat_pct": metrics.get("cpu_per_boat_pct"),
        "sim_cpu_pct": timing.get("sim_cpu_pct"),
        "lockstep_timeouts": metrics.get("lockstep_timeouts"),
        "run_wall_s": round(time.monotonic() - started, 1),
    }


def with_floor(row: dict, duration_s: float, port_base: int) -> dict:
    """The row with the lockstep floor of its size and its RTF as a share of it."""
    floor = measure_floor(row["boats"], duration_s, port_base)
    share = 100.0 * row["rtf"] / floor["rtf"] if row.get("rtf") and floor["rtf"] else None
    return row | {"floor_rtf": floor["rtf"], "floor_sim_cpu_pct": floor["sim_cpu_pct"],
                  "rtf_share_of_floor_pct": None if share is None else round(share, 1)}


def _table(rows: list[dict]) -> str:
    head = (f"{'boats':>5} {'scenario':<10} {'RTF':>7} {'floor RTF':>9} {'% of floor':>10} {'step p50 ms':>11} "
            f"{'step p99 ms':>11} {'CPU/boat %':>10} {'sim CPU %':>9}")
    lines = [head, "-" * len(head)]
    for r in rows:
        fmt = lambda v, spec: format(v, spec) if v is not None else "-"   # noqa: E731
        lines.append(f"{r['boats']:>5} {r['scenario']:<10} {fmt(r['rtf'], '7.1f')} {fmt(r.get('floor_rtf'), '9.1f')} "
                     f"{fmt(r.get('rtf_share_of_floor_pct'), '10.1f')} "
                     f"{fmt(r['step_latency_p50_ms'], '11.2f')} {fmt(r['step_latency_p99_ms'], '11.2f')} "
                     f"{fmt(r['cpu_per_boat_pct'], '10.1f')} {fmt(r.get('sim_cpu_pct'), '9.1f')}")
    lines.append(f"(the paper's six-boat Gazebo run: RTF {PAPER_RTF})")
    return "\n".join(lines)


def bench_swarm_command(out_dir: str, sizes: list[int] | None = None, duration_s: float = 60.0,
                        port_base: int = 14550) -> int:
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    sizes = sizes or sorted(SIZES)
    unknown = [n for n in sizes if n not in SIZES]
    if unknown:
        print(f"scarab bench swarm: no scenario for {unknown} boats; sizes: "
              f"{', '.join(map(str, sorted(SIZES)))}", file=sys.stderr)
        return 2
    rows = []
    for index, boats in enumerate(sizes):
        print(f"scarab bench swarm: [{index + 1}/{len(sizes)}] {boats} boat(s), {SIZES[boats]}, "
              f"{duration_s:g} s of sim time ...", flush=True)
        try:
            row = with_floor(run_size(boats, SIZES[boats], out, duration_s, port_base), duration_s, port_base)
        except RuntimeError as exc:
            print(f"scarab bench swarm: {exc}", file=sys.stderr)
            return 1
        print(f"scarab bench swarm:   RTF {row['rtf']}, {row['run_wall_s']} s wall; lockstep floor RTF "
              f"{row['floor_rtf']} ({row['rtf_share_of_floor_pct']} % of it)", flush=True)
        rows.append(row)
    (out / "swarm.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(_table(rows))
    print(f"scarab bench swarm: wrote {out / 'swarm.json'}")
    return 0
