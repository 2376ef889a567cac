"""One campaign run, as a Dask worker executes it: a guarded `scarab swarm`.

The run gets a port block of its own on this host, its own folder, and a guard
process (hil_sim/campaign/guard.py) that owns its process group and its time
limit. The result is the run's row: the task, how it ended, and every scalar
of its metrics.json. The run's folder is removed afterwards when it passed and
the campaign keeps only failures' folders.
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from hil_sim.campaign.guard import TIMEOUT_EXIT
from hil_sim.campaign.ports import lease_port_block
from hil_sim.campaign.results import judge, scalar_metrics
from hil_sim.campaign.spec import RunTask
from hil_sim.scenario import ScenarioError, deep_merge, load_scenario, resolve_scenario_path
from onboard.config_reader import read_yaml_document

LAUNCHER_LOG = "launcher.out"
SCENARIO_FILE = "scenario.yaml"


def merged_scenario(task: RunTask) -> dict[str, Any]:
    """The scenario file's content with the group's overrides merged over it (read
    as load_scenario reads it, so a key given twice is refused here too: merged and
    written out again, the second would be all that was left)."""
    source = resolve_scenario_path(task.scenario)
    return deep_merge(read_yaml_document(source, "scenario YAML file", ScenarioError) or {}, task.overrides)


def check_scenario(task: RunTask, scratch_dir: Path) -> None:
    """Raise ScenarioError (or OSError, writing the scratch file) if the task's
    scenario, with its overrides, would be refused. Relative paths resolve from the
    current folder, as they will from the task's workdir."""
    if not task.overrides:
        load_scenario(task.scenario, seed=task.seed)
        return
    path = scratch_dir / f"{task.group}-{SCENARIO_FILE}"
    path.write_text(yaml.safe_dump(merged_scenario(task), sort_keys=False))
    try:
        load_scenario(str(path), seed=task.seed)
    except ScenarioError as exc:
        raise ScenarioError(str(exc).replace(str(path), f"{task.scenario} with the group's overrides")) from None
    finally:
        path.unlink()


def scenario_for(task: RunTask, run_dir: Path) -> str:
    """The scenario argument of the run: the group's, or with overrides, the
    merged scenario written into the run folder."""
    if not task.overrides:
        return task.scenario
    path = run_dir / SCENARIO_FILE
    path.write_text(yaml.safe_dump(merged_scenario(task), sort_keys=False))
    return str(path)


def swarm_command(task: RunTask, scenario: str, run_dir: Path, port_base: int) -> list[str]:
    command = [sys.executable, "-m", "onboard.cli", "swarm", scenario, "--out", str(run_dir),
               "--seed", str(task.seed), "--port-base", str(port_base), "--no-plots"]
    if task.fidelity:
        command += ["--fidelity", task.fidelity]
    return command


def _last_line(path: Path) -> str:
    try:
        lines = [line.strip() for line in path.read_text(errors="replace").splitlines() if line.strip()]
    except OSError:
        return "no output"
    errors = [line for line in lines if line.startswith("scarab") and ("error" in line or "fail" in line)]
    return (errors or lines or ["no output"])[-1][:200]


def _read_json(path: Path) -> dict[str, Any]:
    try:
        return json.loads(path.read_text())
    except (OSError, json.JSONDecodeError):
        return {}


def run_row(task: RunTask, status: str, reason: str, metrics: dict[str, Any], *, run_wall_s: float,
            port_base: int | None, attempt: int) -> dict[str, Any]:
    row: dict[str, Any] = {
        "group": task.group, "scenario": task.scenario, "seed": task.seed,
        "fidelity": task.fidelity or metrics.get("fidelity"),
        "overrides": task.overrides or None, "status": status, "reason": reason,
    }
    row.update({k: v for k, v in scalar_metrics(metrics).items() if k not in ("scenario", "seed", "fidelity")})
    timeouts, unconfirmed = row.get("lockstep_timeouts"), row.get("unconfirmed_sends")
    if timeouts is not None:
        row["lockstep_kept"] = not timeouts and not unconfirmed
    row.update(run_wall_s=round(run_wall_s, 1), host=socket.gethostname(), port_base=port_base,
               attempt=attempt, finished_at=round(time.time(), 1))
    passed, why = judge(row, task.e_t_limit_s)
    row["passed"] = passed
    if status == "ok":
        row["reason"] = why
    if row.get("lockstep_kept") is False:
        row["reason"] += (f"; lockstep broken ({timeouts} timeouts, {unconfirmed or 0} unconfirmed sends): "
                          "not a function of its seed")
    return row


def execute_run(task: RunTask, port_base: int, campaign_dir: str) -> dict[str, Any]:
    """Run one task to its row. Never raises for a run that went wrong (that is
    a row with status failed or timeout); raises only when this host cannot run
    it at all (no free port block), so Dask may retry it elsewhere."""
    run_dir = Path(task.run_dir)
    attempt = 1 + int((run_dir / ".attempts").read_text()) if (run_dir / ".attempts").exists() else 1
    if run_dir.exists():
        shutil.rmtree(run_dir)      # what an interrupted or lost attempt left
    run_dir.mkdir(parents=True)
    (run_dir / ".attempts").write_text(str(attempt))
    started = time.monotonic()
    try:
        scenario = scenario_for(task, run_dir)
    except (OSError, ScenarioError) as exc:
        return run_row(task, "failed", f"bad scenario: {exc}"[:300], {}, run_wall_s=0.0,
                       port_base=None, attempt=attempt)
    base, lock_fd = lease_port_block(port_base)
    try:
        guard = [sys.executable, "-m", "hil_sim.campaign.guard", "--time-limit", f"{task.time_limit_s:g}",
                 "--", *swarm_command(task, scenario, run_dir, base)]
        with (run_dir / LAUNCHER_LOG).open("w") as log:
            code = subprocess.run(guard, stdout=log, stderr=subprocess.STDOUT, stdin=subprocess.DEVNULL,
                                  pass_fds=(lock_fd,), env=dict(os.environ, PYTHONUNBUFFERED="1"),
                                  cwd=task.workdir if Path(task.workdir).is_dir() else None).returncode
    finally:
        os.close(lock_fd)
    wall_s = time.monotonic() - started
    metrics = _read_json(run_dir / "metrics.json")
    summary = _read_json(run_dir / "sim-summary.json")
    if "unconfirmed_sends" in summary:
        metrics.setdefault("unconfirmed_sends", summary["unconfirmed_sends"])
    if code == TIMEOUT_EXIT:
        status, reason = "timeout", f"killed at the time limit of {task.time_limit_s:g} s (wall)"
    elif code == 0 and metrics:
        status, reason = "ok", ""
    else:
        status, reason = "failed", f"exit {code}: {_last_line(run_dir / LAUNCHER_LOG)}"
    row = run_row(task, status, reason, metrics, run_wall_s=wall_s, port_base=base, attempt=attempt)
    if row["passed"] and not task.keep_run_folder:
        shutil.rmtree(run_dir, ignore_errors=True)
    else:
        row["run_dir"] = os.path.relpath(run_dir, campaign_dir)
    return row
