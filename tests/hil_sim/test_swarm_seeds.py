"""Every formation scenario forms and holds over many seeds, on the full
simulator (slow: `pytest -m slow tests/hil_sim/test_swarm_seeds.py`, about 15-30
minutes on two cores): raft-2x3 and x-5 over seeds 1..20 each, grid-3x3 and
grid-5x5 over a few (grid-5x5's include the two where boats are cut off and must
search), every run to `e_f` < 0.1 m held for the scenario's 20 s, with no collision.

Each run is a real `scarab swarm` (simulator + one boat process per boat, MAVLink
over UDP, neighbour records over TCP), one after the other. The table of every
run is written to $SCARAB_SEED_TABLE_DIR (default: pytest's tmp dir) as
`<shape>.md` and `<shape>.json`, and printed.

    python -m tests.hil_sim.test_swarm_seeds raft-2x3 1-20 [--port-base 22550] [--out DIR]
runs the same sweep outside pytest.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

COLUMNS = ("seed", "converged", "ended_by", "e_t_s", "e_f_final_m", "min_separation_m", "collisions",
           "sim_time_s", "wall_time_s")


def run_seed(shape: str, seed: int, out: Path, port_base: int, timeout_s: float = 1800.0) -> dict:
    result = subprocess.run(
        [sys.executable, "-m", "onboard.cli", "swarm", shape, "--out", str(out), "--speed", "max",
         "--seed", str(seed), "--port-base", str(port_base)],
        capture_output=True, text=True, timeout=timeout_s)
    metrics_path = out / "metrics.json"
    if result.returncode != 0 or not metrics_path.exists():
        return {"seed": seed, "converged": False, "ended_by": f"exit {result.returncode}",
                "error": (result.stdout[-1500:] + result.stderr[-1500:])}
    metrics = json.loads(metrics_path.read_text())
    return {key: metrics.get(key) for key in COLUMNS if key != "seed"} | {"seed": seed}


def passed(row: dict) -> bool:
    """Whether one run passed: converged (e_f below the tolerance, e_t reported),
    ended because the formation held for end.hold_s, no contact."""
    return (row.get("converged") is True and row.get("ended_by") == "converged"
            and row.get("e_t_s") is not None and row.get("collisions") == 0
            and (row.get("min_separation_m") or 0) > 0)


def table(shape: str, rows: list[dict]) -> str:
    lines = [f"### {shape}: {sum(map(passed, rows))}/{len(rows)} runs passed", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for row in rows:
        lines.append("| " + " | ".join("" if row.get(c) is None else str(row.get(c)) for c in COLUMNS) + " |")
    done = [r["e_t_s"] for r in rows if r.get("e_t_s") is not None]
    if done:
        done.sort()
        lines += ["", f"e_t_s: median {done[len(done) // 2]:g}, max {done[-1]:g}; "
                      f"worst final e_f {max(r.get('e_f_final_m') or 0 for r in rows):g} m; "
                      f"smallest hull separation {min(r.get('min_separation_m') or 0 for r in rows):g} m"]
    return "\n".join(lines) + "\n"


def sweep(shape: str, seeds, out_dir: Path, port_base: int) -> list[dict]:
    rows = []
    for seed in seeds:
        row = run_seed(shape, seed, out_dir / f"{shape}-seed{seed}", port_base)
        rows.append(row)
        print(json.dumps(row), flush=True)
    (out_dir / f"{shape}.json").write_text(json.dumps(rows, indent=2) + "\n")
    (out_dir / f"{shape}.md").write_text(table(shape, rows))
    return rows


@pytest.mark.slow
@pytest.mark.timeout(7200)
@pytest.mark.parametrize("shape,seeds,port_base", [
    ("raft-2x3", range(1, 21), 22550),
    ("x-5", range(1, 21), 22650),
    ("grid-3x3", range(1, 4), 22750),
    # 11 and 16: a few boats are cut off early in the gathering and must search
    ("grid-5x5", (1, 2, 3, 11, 16), 22850),
])
def test_every_seed_forms_and_holds_without_contact(tmp_path, shape, seeds, port_base):
    out_dir = Path(os.environ.get("SCARAB_SEED_TABLE_DIR", tmp_path))
    out_dir.mkdir(parents=True, exist_ok=True)
    rows = sweep(shape, seeds, out_dir, port_base)
    print(table(shape, rows))
    failed = [r for r in rows if not passed(r)]
    assert not failed, table(shape, rows)


def _seeds(text: str) -> list[int]:
    first, _, last = text.partition("-")
    return list(range(int(first), int(last or first) + 1))


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description="run a formation scenario over seeds")
    parser.add_argument("shape")
    parser.add_argument("seeds", type=_seeds, help="e.g. 1-20")
    parser.add_argument("--port-base", type=int, default=22550)
    parser.add_argument("--out", type=Path, default=Path("runs/seeds"))
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    rows = sweep(args.shape, args.seeds, args.out, args.port_base)
    print(table(args.shape, rows))
    return 0 if all(map(passed, rows)) else 1


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
