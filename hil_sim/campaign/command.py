"""`scarab campaign SPEC --out DIR`: the runs of a campaign file on Dask distributed.

Runs go to a LocalCluster on this machine (default_workers() workers, one
thread each) or, with --scheduler, to an existing `dask scheduler` and its
workers. Finished runs are journalled as they end (hil_sim/campaign/results.py),
so Ctrl-C and a rerun of the same command finish only what was missing.
"""
from __future__ import annotations

import argparse
import json
import os
import shutil
import signal
import sys
import time
from pathlib import Path
from typing import Any

from hil_sim.campaign.results import append_row, read_rows, write_runs_csv
from hil_sim.campaign.spec import CampaignSpec, CampaignSpecError, RunTask, load_campaign
from hil_sim.campaign.summary import write_summary
from onboard.progress import ProgressLine
from onboard.cli import add_command

SESSIONS = "sessions.jsonl"
SPEC_COPY = "campaign.yaml"
DEFAULT_PORT_BASE = 20000
SUMMARY_EVERY_S = 300.0        # a long campaign's summary.md is at most this old
PROG = "scarab campaign"


def default_workers(cpus: int | None = None) -> int:
    """One run per two cores. A lockstep run keeps about two cores busy: the
    simulator is one serial, busy process, and the boats, which work while it
    waits for them, add up to about another. More concurrent runs than that
    only slow each other down (and would change nothing in what they compute)."""
    return max(1, (cpus or os.cpu_count() or 1) // 2)


def add_campaign_command(subparsers) -> None:
    parser = add_command(
        subparsers, "campaign", _run, help="many seeded swarm runs on Dask; runs.csv and a summary",
        description="Runs every group of SPEC (a YAML campaign file; docs/campaigns.md) as guarded "
        "`scarab swarm` runs on Dask distributed: a LocalCluster on this machine, or an existing "
        "scheduler. Writes DIR/runs.csv, DIR/summary.md and plots. Rerunning the same command skips "
        "finished runs. Needs the [campaign] extra.",
        examples=[("scarab campaign hil_sim/campaigns/formation-sweeps.yaml --out runs/sweeps",
                   "seed sweeps of every formation scenario on this machine"),
                  ("scarab campaign SPEC --out DIR --scheduler tcp://10.0.0.5:8786",
                   "the same runs on an existing Dask cluster")])
    parser.add_argument("spec", help="campaign YAML: groups of runs (scenario, seeds, fidelity, overrides)")
    parser.add_argument("--out", required=True, help="campaign folder (reachable from every worker)")
    parser.add_argument("--scheduler", default=None, metavar="ADDRESS",
                        help="an existing Dask scheduler, e.g. tcp://host:8786 (default: a LocalCluster)")
    parser.add_argument("--workers", type=int, default=None,
                        help=f"LocalCluster workers, one run each (default: cores / 2, here {default_workers()})")
    parser.add_argument("--port-base", type=int, default=DEFAULT_PORT_BASE,
                        help=f"lowest port of the runs' port blocks on each host (default {DEFAULT_PORT_BASE})")
    parser.add_argument("--retry-failed", action="store_true",
                        help="run again the runs that failed or timed out (finished ones are kept)")
    parser.add_argument("--summary-only", action="store_true",
                        help="rewrite runs.csv, summary.md and the plots from the runs done; run nothing")
    parser.add_argument("--dashboard", default="127.0.0.1:8787", metavar="HOST:PORT",
                        help="LocalCluster dashboard address ('' for none; default 127.0.0.1:8787)")


def _interrupt(signum, _frame):
    raise KeyboardInterrupt


def _run(args: argparse.Namespace) -> int:
    # explicit, so a campaign started in the background (where SIGINT may be
    # ignored) or stopped with SIGTERM still ends its runs and keeps its rows
    signal.signal(signal.SIGINT, _interrupt)
    signal.signal(signal.SIGTERM, _interrupt)
    try:
        spec = load_campaign(args.spec)
    except CampaignSpecError as exc:
        print(f"{PROG}: {exc}", file=sys.stderr)
        return 2
    if args.workers is not None and args.workers < 1:
        print(f"{PROG}: --workers must be at least 1, got {args.workers}", file=sys.stderr)
        return 2
    out_dir = Path(args.out).resolve()
    out_dir.mkdir(parents=True, exist_ok=True)
    return run_campaign(spec, out_dir, scheduler=args.scheduler, workers=args.workers,
                        port_base=args.port_base, retry_failed=args.retry_failed,
                        summary_only=args.summary_only, dashboard=args.dashboard)


def ordered_rows(spec: CampaignSpec, tasks: list[RunTask], done: dict[str, dict]) -> dict[str, list[dict]]:
    by_group: dict[str, list[dict]] = {g.name: [] for g in spec.groups}
    for task in tasks:
        if task.run_id in done:
            by_group[task.group].append(done[task.run_id])
    return by_group


def _read_sessions(out_dir: Path) -> list[dict[str, Any]]:
    path = out_dir / SESSIONS
    if not path.exists():
        return []
    sessions = []
    for line in path.read_text().splitlines():
        try:
            sessions.append(json.loads(line))
        except json.JSONDecodeError:
            continue
    return sessions


def write_results(spec: CampaignSpec, tasks: list[RunTask], out_dir: Path,
                  running_session: dict[str, Any] | None = None) -> Path:
    """runs.csv and summary.md; `running_session` is the invocation still under
    way (not yet in sessions.jsonl), so a summary written mid-campaign has a rate."""
    rows_by_group = ordered_rows(spec, tasks, read_rows(out_dir))
    write_runs_csv(out_dir, [r for rows in rows_by_group.values() for r in rows])
    sessions = _read_sessions(out_dir) + ([running_session] if running_session else [])
    return write_summary(out_dir, spec, rows_by_group, sessions)


def _client(scheduler: str | None, workers: int, dashboard: str):
    import dask
    from distributed import Client, LocalCluster

    if scheduler:
        return Client(scheduler, timeout="30s"), None
    # a worker that dies takes its run with it; that run is tried once more
    dask.config.set({"distributed.scheduler.allowed-failures": 1})
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                           dashboard_address=dashboard or None, host="127.0.0.1",
                           silence_logs=40)
    return Client(cluster), cluster


def first_bad_group(spec: CampaignSpec, tasks: list[RunTask], out_dir: Path) -> str | None:
    """One line for the first group whose scenario (with its overrides) the
    scenario loader refuses, before any run starts; None when all load."""
    from hil_sim.campaign.run_task import check_scenario
    from hil_sim.scenario import ScenarioError

    for group in spec.groups:
        task = next(t for t in tasks if t.group == group.name)
        try:
            check_scenario(task, out_dir)
        except (ScenarioError, OSError) as exc:
            return f"group {group.name}: {exc}".splitlines()[0]
    return None


def interleaved(tasks: list[RunTask]) -> list[RunTask]:
    """The groups' runs taken in turn (each group's first seed, then each one's
    second, ...): a campaign stopped early has seen every group."""
    by_group: dict[str, list[RunTask]] = {}
    for task in tasks:
        by_group.setdefault(task.group, []).append(task)
    queues = list(by_group.values())
    return [queue[i] for i in range(max(map(len, queues), default=0)) for queue in queues if i < len(queue)]


def _eta(started: float, finished: int, remaining: int) -> str:
    if not finished:
        return "-"
    seconds = int((time.monotonic() - started) / finished * remaining)
    return f"{seconds // 3600}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


def run_campaign(spec: CampaignSpec, out_dir: Path, *, scheduler: str | None = None,
                 workers: int | None = None, port_base: int = DEFAULT_PORT_BASE, retry_failed: bool = False,
                 summary_only: bool = False, dashboard: str = "", stream=None) -> int:
    stream = stream or sys.stderr
    tasks = spec.tasks(out_dir)
    if Path(spec.path).resolve() != out_dir / SPEC_COPY:
        shutil.copyfile(spec.path, out_dir / SPEC_COPY)     # what the rows were run from
    done = read_rows(out_dir)
    if retry_failed:
        done = {k: r for k, r in done.items() if r.get("status") == "ok"}
    todo = [t for t in tasks if t.run_id not in done]
    if summary_only or not todo:
        summary = write_results(spec, tasks, out_dir)
        print(f"{PROG}: {len(tasks) - len(todo)} of {len(tasks)} runs done; {out_dir / 'runs.csv'}, {summary}",
              file=stream)
        return 0

    problem = first_bad_group(spec, tasks, out_dir)
    if problem:
        print(f"{PROG}: {problem}", file=stream)
        return 2
    from distributed import as_completed

    workers = workers or default_workers()
    print(f"{PROG}: {len(todo)} of {len(tasks)} runs to do ({len(tasks) - len(todo)} done before) on "
          f"{'scheduler ' + scheduler if scheduler else f'a LocalCluster of {workers} worker(s)'}",
          file=stream, flush=True)
    client, cluster = _client(scheduler, workers, dashboard)
    if (dashboard or scheduler) and "dashboard" in client.scheduler_info().get("services", {}):
        print(f"{PROG}: Dask dashboard {client.dashboard_link}", file=stream, flush=True)
    progress = ProgressLine(stream=stream)
    started = summarised = time.monotonic()
    finished = failures = 0
    interrupted = False
    from hil_sim.campaign.run_task import execute_run
    # the scheduler hands out runs by priority (higher first), not by submission
    futures = {client.submit(execute_run, task, port_base, str(out_dir), key=f"run-{task.group}-seed-{task.seed}-"
                             f"{os.getpid()}-{started:.0f}", pure=False, retries=1, priority=-index): task
               for index, task in enumerate(interleaved(todo))}
    try:
        for future in as_completed(futures):
            task = futures[future]
            try:
                row = future.result()
            except Exception as exc:     # the worker died twice, or the host could not run it
                row = {"group": task.group, "scenario": task.scenario, "seed": task.seed,
                       "fidelity": task.fidelity, "overrides": task.overrides or None, "status": "failed",
                       "passed": False, "reason": f"lost: {type(exc).__name__}: {exc}"[:300]}
            append_row(out_dir, row)
            finished += 1
            failures += not row.get("passed")
            if time.monotonic() - summarised >= SUMMARY_EVERY_S:
                write_results(spec, tasks, out_dir, {"wall_s": time.monotonic() - started, "runs": finished,
                                                     "workers": None if scheduler else workers})
                summarised = time.monotonic()
            else:
                write_runs_csv(out_dir, [r for rows in ordered_rows(spec, tasks, read_rows(out_dir)).values()
                                         for r in rows])
            progress.update(f"{PROG}: {finished}/{len(todo)} runs done, {failures} not passed, "
                            f"ETA {_eta(started, finished, len(todo) - finished)}; last {task.run_id}: "
                            f"{row.get('status')}, {row.get('reason')}", force=True)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        progress.finish()
        wall_s = time.monotonic() - started
        with (out_dir / SESSIONS).open("a") as sessions:
            sessions.write(json.dumps({"started_at": round(time.time() - wall_s, 1), "wall_s": round(wall_s, 1),
                                       "runs": finished, "workers": None if scheduler else workers,
                                       "scheduler": scheduler}) + "\n")
        if interrupted:
            for future in futures:
                future.cancel()
        client.close()
        if cluster is not None:
            cluster.close()
    summary = write_results(spec, tasks, out_dir)
    if interrupted:
        print(f"{PROG}: interrupted after {finished} of {len(todo)} runs; the same command finishes the rest",
              file=stream)
        return 130
    print(f"{PROG}: {finished} runs in {wall_s / 60:.1f} min, {failures} not passed; "
          f"{out_dir / 'runs.csv'}, {summary}", file=stream)
    return 0 if failures == 0 else 1
