"""`scarab campaign` for real: guarded `scarab swarm` runs on a LocalCluster and
through a separately started `dask scheduler` and `dask worker` (real processes
on loopback), resume after Ctrl-C, and a run killed at its time limit.

The campaign is tests/data/campaigns/small.yaml: two groups of two seeds, five
seconds of sim time per run (about half a minute for the four runs). The separate
scheduler and the Ctrl-C run its first seed of each group (a failing formation
run that keeps its folder, a passing line run that drops it): the same kinds of
run in half the time.
"""
from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

pytest.importorskip("distributed", reason="needs the [campaign] extra")

from hil_sim.campaign.command import run_campaign                       # noqa: E402
from hil_sim.campaign.results import MACHINE_COLUMNS, read_rows, read_runs_csv  # noqa: E402
from hil_sim.campaign.spec import load_campaign                         # noqa: E402

REPO = Path(__file__).resolve().parents[3]
SMALL = REPO / "tests" / "data" / "campaigns" / "small.yaml"
RUN_IDS = ["triangle/seed-1", "triangle/seed-2", "line/seed-1", "line/seed-2"]


def processes_under(folder: Path) -> list[str]:
    """Command lines of live processes that name a path in folder (the run's
    launcher, simulator and boats all do)."""
    found = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            cmdline = (entry / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
        except OSError:
            continue
        if str(folder) in cmdline and "pytest" not in cmdline:
            found.append(cmdline)
    return found


def first_seeds(spec_path: Path, out: Path) -> Path:
    """The campaign of spec_path with only the first seed of each group, written to out."""
    data = yaml.safe_load(spec_path.read_text())
    for group in data["groups"]:
        seeds = group["seeds"]
        group["seeds"] = [seeds[0] if isinstance(seeds, list) else int(str(seeds).split("-")[0])]
        if group["scenario"].endswith(".yaml"):
            group["scenario"] = str((spec_path.parent / group["scenario"]).resolve())
    out.write_text(yaml.safe_dump(data))
    return out


FIRST_IDS = ["triangle/seed-1", "line/seed-1"]


def comparable(rows: list[dict]) -> list[dict]:
    return [{k: v for k, v in row.items() if k not in MACHINE_COLUMNS} for row in rows]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def local_campaign(tmp_path_factory):
    out = tmp_path_factory.mktemp("local")
    code = run_campaign(load_campaign(SMALL), out, workers=2, port_base=30000)
    return out, code


def test_a_small_campaign_on_a_local_cluster(local_campaign):
    out, code = local_campaign
    rows = read_runs_csv(out / "runs.csv")
    assert [f"{r['group']}/seed-{r['seed']}" for r in rows] == RUN_IDS       # campaign order
    assert {r["status"] for r in rows} == {"ok"}
    line = [r for r in rows if r["group"] == "line"]
    assert all(r["passed"] == "True" and r["reason"] == "completed" for r in line)
    assert all(r["run_dir"] == "" for r in line)                             # passed: folder dropped
    assert not (out / "runs" / "line" / "seed-1").exists()
    triangle = [r for r in rows if r["group"] == "triangle"]                 # 5 s: cannot form yet
    assert all(r["passed"] == "False" and r["reason"].startswith("did not form") for r in triangle)
    for r in triangle:                                                       # failures keep theirs
        assert (out / r["run_dir"] / "sim.jsonl").exists() and r["run_dir"] == f"runs/triangle/seed-{r['seed']}"
        assert float(r["min_separation_m"]) > 0 and r["sim_time_s"] == "5.0" and r["lockstep_kept"] == "True"
    assert code == 1                                                         # not every run passed
    summary = (out / "summary.md").read_text()
    assert "| triangle | formation-triangle | sensor | 2/2 | 0 (0 %) |" in summary
    assert "| line | line | none | 2/2 | 2 (100 %) |" in summary
    assert "runs per hour" in summary and (out / "hull_gap.png").exists()
    assert processes_under(out) == []


def test_the_same_runs_through_a_separate_scheduler_and_worker(local_campaign, tmp_path):
    port = free_port()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--no-dashboard"], env=env, cwd=tmp_path,
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                               "--nworkers", "1", "--nthreads", "1", "--no-dashboard", "--host", "127.0.0.1"],
                              env=env, cwd=tmp_path, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        from distributed import Client
        with Client(f"tcp://127.0.0.1:{port}", timeout="30s") as client:
            client.wait_for_workers(1, timeout=60)
        out = tmp_path / "external"
        out.mkdir()
        spec = load_campaign(first_seeds(SMALL, tmp_path / "first-seeds.yaml"))
        run_campaign(spec, out, scheduler=f"tcp://127.0.0.1:{port}", port_base=31000)
    finally:
        for process in (worker, scheduler):
            process.send_signal(signal.SIGINT)
        for process in (worker, scheduler):
            try:
                process.wait(timeout=20)
            except subprocess.TimeoutExpired:
                process.kill()
    local = [r for r in read_runs_csv(local_campaign[0] / "runs.csv") if f"{r['group']}/seed-{r['seed']}" in FIRST_IDS]
    external = read_runs_csv(out / "runs.csv")
    assert [f"{r['group']}/seed-{r['seed']}" for r in external] == FIRST_IDS
    assert comparable(external) == comparable(local)
    assert json.loads((out / "sessions.jsonl").read_text().splitlines()[0])["scheduler"].endswith(str(port))


def test_ctrl_c_then_the_same_command_finishes_only_what_was_missing(tmp_path):
    out = tmp_path / "resumed"
    spec_path = first_seeds(SMALL, tmp_path / "first-seeds.yaml")
    command = [sys.executable, "-m", "onboard.cli", "campaign", str(spec_path), "--out", str(out),
               "--workers", "1", "--port-base", "32000", "--dashboard", ""]
    env = dict(os.environ, PYTHONPATH=str(REPO))
    # its own session, so the Ctrl-C below reaches the whole campaign as a terminal's would
    campaign = subprocess.Popen(command, env=env, start_new_session=True, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 120
    while not read_rows(out) and time.monotonic() < deadline and campaign.poll() is None:
        time.sleep(0.2)
    assert len(read_rows(out)) == 1, "no run finished"
    os.killpg(campaign.pid, signal.SIGINT)
    output = campaign.communicate(timeout=60)[0]
    assert campaign.returncode == 130, output
    assert "the same command finishes the rest" in output
    done_first = set(read_rows(out))
    assert len(done_first) == 1
    deadline = time.monotonic() + 30
    while processes_under(out) and time.monotonic() < deadline:    # the guards end their runs
        time.sleep(0.2)
    assert processes_under(out) == []

    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert "1 of 2 runs to do (1 done before)" in again.stderr
    sessions = [json.loads(line) for line in (out / "sessions.jsonl").read_text().splitlines()]
    assert sessions[-1]["runs"] == 1
    assert sorted(read_rows(out)) == sorted(FIRST_IDS)
    assert len(read_runs_csv(out / "runs.csv")) == 2

    nothing = subprocess.run(command, env=env, capture_output=True, text=True, timeout=120)
    assert nothing.returncode == 0 and "2 of 2 runs done" in nothing.stderr


def test_a_run_past_its_time_limit_is_killed_whole_and_reported(tmp_path):
    spec_path = tmp_path / "slow.yaml"
    spec_path.write_text(f"groups:\n  - name: slow\n    scenario: {REPO / 'tests/data/formation-triangle.yaml'}\n"
                         "    seeds: [3]\n    time_limit_s: 6\n"
                         # a run that cannot end on its own within the limit on any machine:
                         # a day of sim time, ended only by its duration
                         "    overrides: {duration_s: 86400, end: {when: duration}}\n")
    out = tmp_path / "out"
    out.mkdir()
    started = time.monotonic()
    code = run_campaign(load_campaign(spec_path), out, workers=1, port_base=33000)
    assert time.monotonic() - started < 90
    row, = read_runs_csv(out / "runs.csv")
    assert code == 1
    assert row["status"] == "timeout" and row["passed"] == "False"
    assert row["reason"] == "killed at the time limit of 6 s (wall)"
    assert "time limit of 6 s reached" in (out / row["run_dir"] / "launcher.out").read_text()
    assert processes_under(out) == []
    assert "- seed 3: timeout, killed at the time limit" in (out / "summary.md").read_text()


def test_a_group_whose_overrides_the_scenario_refuses_stops_the_campaign_before_any_run(tmp_path, capsys):
    spec_path = tmp_path / "bad.yaml"
    spec_path.write_text("groups:\n  - {name: windy, scenario: line, seeds: 1-3, "
                         "overrides: {environment: {wind_speed_mps: fast}}}\n")
    out = tmp_path / "out"
    out.mkdir()
    assert run_campaign(load_campaign(spec_path), out, workers=1) == 2
    message = capsys.readouterr().err.strip()
    assert message.startswith("scarab campaign: group windy: ") and "wind_speed_mps" in message
    assert "\n" not in message and not (out / "runs").exists()
