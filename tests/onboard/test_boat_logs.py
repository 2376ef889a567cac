"""Logs people can open: the structured log's clocks and identity, the raw MAVLink
.tlog beside it (read by pymavlink's mavlogdump.py), `scarab log summary|export`,
retention, a torn last line, and a full disk that stops logging but never control."""
from __future__ import annotations

import csv
import hashlib
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from boat_harness import PYTHON, REPO, Proc, free_udp_port, start_sim, write_config
from onboard.boat_log import GuardedFile, JsonLinesLog, read_records, split_runs
from onboard.log_records import RecordClock
from onboard.log_retention import LogFile, candidates, prune, to_delete
from onboard.log_tools import summarise, tick_table

pytestmark = pytest.mark.timeout(180)
MAVLOGDUMP = Path(sys.executable).with_name("mavlogdump.py")


def scarab(*args: str, timeout: float = 120.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([PYTHON, "-m", "onboard.cli", *args], cwd=REPO, env=env, capture_output=True,
                          text=True, timeout=timeout)


@pytest.fixture(scope="module")
def swarm_run(tmp_path_factory):
    """`scarab swarm line` for 20 s of simulated time: the boat's logs as a field run has them."""
    out = tmp_path_factory.mktemp("swarm")
    port = free_udp_port()
    done = scarab("swarm", "line", "--out", str(out), "--duration", "20", "--no-plots",
                  "--port-base", str(port), timeout=150)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    return out


def test_swarm_tlog_opens_with_mavlogdump(swarm_run):
    tlog = swarm_run / "boat-1.tlog"
    assert tlog.stat().st_size > 10_000
    dump = subprocess.run([PYTHON, str(MAVLOGDUMP), "--types", "HEARTBEAT,ATTITUDE,RC_CHANNELS_OVERRIDE",
                           str(tlog)], capture_output=True, text=True, timeout=120)
    assert dump.returncode == 0, dump.stderr
    lines = dump.stdout.splitlines()
    kinds = {line.split()[2] for line in lines if len(line.split()) > 2}
    # the autopilot's telemetry and the companion's own commands, in one file
    assert {"HEARTBEAT", "ATTITUDE", "RC_CHANNELS_OVERRIDE"} <= kinds, kinds
    assert sum("ATTITUDE" in line for line in lines) > 150        # 20 s at the tick's 20 Hz


def test_swarm_boat_log_records_carry_clocks_and_identity(swarm_run):
    records = list(read_records(swarm_run / "boat-1.jsonl"))
    start = records[0]
    assert start["type"] == "start" and start["log_schema"] == 4
    assert start["version"].startswith("scarab ")
    config = swarm_run / "boat-1.yaml"
    assert start["config_sha256"] == hashlib.sha256(config.read_bytes()).hexdigest()
    assert start["boot_id"] == Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    assert start["tlog"] == str(swarm_run / "boat-1.tlog")
    for record in records:
        assert {"mono_s", "utc_s", "ap_time_ms", "wall_s"} <= set(record), record
    ticks = [r for r in records if r["type"] == "tick"]
    # The line scenario has GPS: UTC comes from the autopilot's SYSTEM_TIME, on its clock
    timed = [r for r in ticks if r["utc_s"] is not None]
    assert len(timed) > 0.9 * len(ticks)
    offsets = {round(r["utc_s"] - r["ap_time_ms"] / 1000.0, 3) for r in timed}
    assert len(offsets) == 1, offsets
    monos = [r["mono_s"] for r in records]
    assert monos == sorted(monos)


def test_log_export_gives_one_row_per_tick_and_summary_reads(swarm_run, tmp_path):
    log = swarm_run / "boat-1.jsonl"
    out = tmp_path / "boat-1.csv"
    done = scarab("log", "export", str(log), "--out", str(out))
    assert done.returncode == 0, done.stderr
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    ticks = [r for r in read_records(log) if r["type"] == "tick"]
    assert len(rows) == len(ticks) > 150
    assert [float(r["t_s"]) for r in rows] == [t["t_s"] for t in ticks]
    assert {"mode", "armed", "heading_rad", "steering_pwm_us", "utc_s"} <= set(rows[0])
    summary = scarab("log", "summary", str(log))
    assert summary.returncode == 0, summary.stderr
    assert "boat 1 (boat1), mission waypoints" in summary.stdout
    assert "autopilot clock" in summary.stdout and "2025-01-01" in summary.stdout
    figures = json.loads(scarab("log", "summary", str(log), "--json").stdout)
    assert figures["ticks"] == len(ticks) and figures["in_control_s"] > 10
    plots = scarab("log", "plot", str(log), "--out", str(tmp_path / "plots"))
    assert plots.returncode == 0, plots.stderr
    assert sorted(p.name for p in (tmp_path / "plots").iterdir()) == ["boat-1-timeline.png", "boat-1-track.png"]


def test_readers_tolerate_a_torn_last_line(tmp_path):
    log = tmp_path / "boat.jsonl"
    whole = [{"type": "start", "boat_id": 2, "period_s": 0.1},
             {"type": "tick", "t_s": 0.1, "mode": "MANUAL", "in_control": True},
             {"type": "tick", "t_s": 0.2, "mode": "MANUAL", "in_control": True}]
    log.write_text("".join(json.dumps(r) + "\n" for r in whole) + '{"type": "tick", "t_s": 0.3, "mo')
    assert list(read_records(log)) == whole
    assert summarise(whole)["ticks"] == 2
    done = scarab("log", "export", str(log), "--out", str(tmp_path / "t.csv"))
    assert done.returncode == 0 and "2 ticks" in done.stdout, done.stderr
    summary = scarab("log", "summary", str(log))
    assert summary.returncode == 0 and "no shutdown record" in summary.stdout


def test_runs_and_table_columns():
    records = [{"type": "start", "n": 1}, {"type": "tick", "t_s": 0.1, "a": 1},
               {"type": "start", "n": 2}, {"type": "tick", "t_s": 0.1, "a": 2, "xy": [1, 2]},
               {"type": "tick", "t_s": 0.2, "b": None}]
    runs = split_runs(records)
    assert [len(r) for r in runs] == [2, 3]
    columns, rows = tick_table(runs[1])
    assert columns == ["t_s", "a", "xy", "b"]
    assert rows == [[0.1, 2, "[1,2]", None], [0.2, None, None, None]]
    assert scarab("log", "summary", "/nonexistent.jsonl").returncode == 2


def test_utc_is_carried_on_the_autopilot_clock():
    clock = RecordClock()
    assert clock.utc_s(1000) is None
    clock.observe_system_time(0, 500)                  # no GPS time yet
    assert clock.utc_s(1000) is None
    clock.observe_system_time(1_735_689_600_000_000 + 500_000, 500)
    assert clock.utc_s(2500) == pytest.approx(1_735_689_602.0)
    clock.reset()                                      # autopilot rebooted
    assert clock.utc_s(2500) is None


def test_retention_by_age_then_size():
    day = 86400.0
    files = [LogFile(Path(f"b-{i}.jsonl"), mtime_s=100 * day - i * day, size_bytes=10) for i in range(6)]
    # 6 files, ages 0..5 days, 10 bytes each
    assert [f.path.name for f in to_delete(files, 100 * day, keep_days=3.5, keep_total_bytes=0)] == \
        ["b-5.jsonl", "b-4.jsonl"]
    assert [f.path.name for f in to_delete(files, 100 * day, keep_days=0, keep_total_bytes=35)] == \
        ["b-5.jsonl", "b-4.jsonl", "b-3.jsonl"]
    assert to_delete(files, 100 * day, 0, 0) == []


def test_retention_deletes_only_this_patterns_earlier_runs(tmp_path):
    old = time.time() - 40 * 86400
    names = ["boat3-20240101-000000.jsonl", "boat3-20240101-000000.tlog", "boat4-20240101-000000.jsonl",
             "notes.txt", "boat3-20250101-000000.jsonl"]
    for name in names:
        (tmp_path / name).write_text("x")
        os.utime(tmp_path / name, (old, old))
    current = tmp_path / "boat3-20250101-000000.jsonl"
    pattern = str(tmp_path / "boat{boat_id}-{start}.jsonl")
    assert sorted(f.path.name for f in candidates(pattern, 3, [current])) == names[:2]
    deleted, problems = prune(pattern, 3, [current], time.time(), keep_days=30, keep_total_mb=0)
    assert sorted(p.name for p in deleted) == names[:2] and not problems
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(names[2:])
    assert candidates(str(tmp_path / "fixed.jsonl"), 3, []) == []     # no {start}: one appended file


def test_a_write_that_fails_stops_the_file_once(tmp_path):
    heard = []
    log = JsonLinesLog(Path("/dev/full"), on_failure=lambda path, why: heard.append((path, why)))
    for i in range(5000):                  # more than the buffer: the write itself fails
        log.write({"type": "tick", "i": i, "pad": "x" * 40})
    log.flush()
    log.write({"type": "tick"})
    log.close()
    assert heard == [(Path("/dev/full"), "No space left on device")]
    assert log.failed == "No space left on device" and log.dropped > 0
    unopened = GuardedFile.unopened(tmp_path / "x.jsonl", "No space left on device")
    unopened.flush()
    unopened.close()


def _require_private_tmpfs() -> None:
    probe = subprocess.run(["unshare", "-m", "sh", "-c", "mount -t tmpfs -o size=64k none /mnt"],
                           capture_output=True, text=True)
    if probe.returncode != 0:
        pytest.fail("this test mounts a small tmpfs in a private mount namespace: it needs root and "
                    f"unshare(1) from util-linux ({probe.stderr.strip()})")


def _boat_on_a_small_disk(config: Path, disk: Path, size_kb: int, fill_first: bool) -> Proc:
    """The boat process with its log folder on a tmpfs of size_kb, full at start if asked."""
    fill = f"dd if=/dev/zero of={disk}/fill bs=4k 2>/dev/null; " if fill_first else ""
    script = (f"mount -t tmpfs -o size={size_kb}k none {disk} && {fill}"
              f"exec {PYTHON} -m onboard.app --config {config}")
    return Proc(["unshare", "-m", "sh", "-c", script])


@pytest.mark.parametrize("fill_first", [False, True], ids=["fills-mid-run", "full-at-start"])
def test_a_full_disk_stops_logging_never_control(tmp_path, fill_first):
    _require_private_tmpfs()
    if shutil.which("unshare") is None:
        pytest.fail("needs unshare(1) from util-linux")
    disk = tmp_path / "disk"
    disk.mkdir()
    port = free_udp_port()
    config = write_config(tmp_path, port, **{"log.path": str(disk / "boat.jsonl"),
                                             "mission.waypoints_ned_m": [[0, 0], [200, 0]]})
    out = tmp_path / "sim"
    sim = start_sim(port, "--speed", "max", "--duration", "40", "--out", str(out))
    boat = _boat_on_a_small_disk(config, disk, 96, fill_first)
    try:
        sim.p.wait(timeout=150)
    finally:
        rc = boat.stop()
        sim.stop()
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    warnings = [line for line in boat.lines if "WARNING" in line]
    # one loud line per log file (the structured log and the tlog), no more
    assert len(warnings) == 2 and all("No space left on device" in w and "control continues" in w
                                      for w in warnings), boat.lines
    summary = json.loads((out / "sim-summary.json").read_text())
    assert summary.get("lockstep_timeouts", 0) == 0
    steps = [json.loads(line) for line in (out / "sim.jsonl").read_text().splitlines()
             if '"boat"' in line and '"event"' not in line]
    last = steps[-1]
    assert last["armed"] and last["north_m"] > 30, last       # it drove on, in control, to the end


def test_a_restart_after_a_torn_line_is_a_run_of_its_own(tmp_path):
    log = tmp_path / "boat.jsonl"
    first = [{"type": "start", "boat_id": 2, "period_s": 0.1}, {"type": "tick", "t_s": 0.1}]
    torn = '{"type": "tick", "t_s": 0.2, "mo'
    second = [{"type": "start", "boat_id": 2, "period_s": 0.1}, {"type": "tick", "t_s": 0.1}]
    # what an older writer left: the restart's first record glued to the torn bytes
    log.write_text("".join(json.dumps(r) + "\n" for r in first) + torn
                   + "".join(json.dumps(r) + "\n" for r in second))
    assert list(read_records(log)) == first + second
    assert [len(run) for run in split_runs(list(read_records(log)))] == [2, 2]
    # the writer ends a torn line before the restart's first record
    log.write_text("".join(json.dumps(r) + "\n" for r in first) + torn)
    restarted = JsonLinesLog(log)
    for r in second:
        restarted.write(r)
    restarted.close()
    assert log.read_text().count("\n") == 5
    assert [len(run) for run in split_runs(list(read_records(log)))] == [2, 2]
    runs = scarab("log", "summary", str(log), "--run", "1")
    assert runs.returncode == 0, runs.stderr


def test_simulator_log_readers_tolerate_a_torn_multibyte_tail(tmp_path):
    from hil_sim.metrics_dock import read_boat_log
    from hil_sim.run_log import read_run_log
    sim = tmp_path / "sim.jsonl"
    sim.write_bytes(b'{"t": 0.1, "boat": 1}\n{"event": "end", "t": 0.2}\n{"event": "note", "text": "\xc3')
    steps, events = read_run_log(sim)
    assert steps == [{"t": 0.1, "boat": 1}] and events == [{"event": "end", "t": 0.2}]
    boat = tmp_path / "boat-1.jsonl"
    boat.write_bytes(b'{"type": "start"}\n{"type": "tick", "t_s": 0.1}\n{"type": "tick", "t_s": 0.2, "x": "\xe2\x82')
    start, ticks = read_boat_log(boat)
    assert start == {"type": "start"} and ticks == [{"type": "tick", "t_s": 0.1}]


def test_a_nested_object_at_the_end_of_a_torn_record_is_no_record():
    from onboard.boat_log import parse_record_line
    assert parse_record_line('{"type": "tick", "cmd": {"steer": 1}') is None
    assert parse_record_line('{"type": "ti{"type": "start", "n": {"a": 1}}\n') == {"type": "start", "n": {"a": 1}}
