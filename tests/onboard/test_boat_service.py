"""The boat process as a systemd service: install.sh into a temporary prefix, the
unit through `systemd-analyze verify`, the installed service started as systemd
would (its ExecStart, a real notify socket) against the emulator, and the watchdog
ping stopping while the event loop stalls."""
from __future__ import annotations

import asyncio
import configparser
import os
import shutil
import signal
import site
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from boat_harness import REPO, free_udp_port, start_emulator, truth_rows
from notify_socket import NotifySocket
from onboard.app import BoatProcess
from onboard.boat_log import JsonLinesLog
from onboard.config import config_from_mapping
from onboard.service_notify import Notifier, ServiceReporter

pytestmark = pytest.mark.timeout(180)
INSTALL = REPO / "deploy" / "install.sh"


def systemd_analyze() -> str:
    path = shutil.which("systemd-analyze")
    if path is None:
        pytest.fail("systemd-analyze not found: install Debian's `systemd` package (.ci/run does)")
    return path


def read_unit(path: Path) -> configparser.ConfigParser:
    unit = configparser.ConfigParser(strict=False, interpolation=None)
    unit.optionxform = str
    unit.read(path)
    return unit


def link_dependencies(dest: Path) -> None:
    """A folder of links to this interpreter's packages (scarab's own left out), for an
    offline install: the prefix's venv finds its dependencies and build tools there."""
    try:
        import setuptools
        import wheel
    except ImportError as exc:
        pytest.fail(f"the install test builds scarab offline and needs {exc.name}: pip install 'scarab[test]'")
    if int(setuptools.__version__.split(".")[0]) < 68:
        pytest.fail(f"the install test needs setuptools>=68 (pyproject's build-system), found "
                    f"{setuptools.__version__}: pip install 'scarab[test]'")
    dest.mkdir()
    folders = [Path(setuptools.__file__).parents[1], Path(wheel.__file__).parents[1],
               *map(Path, site.getsitepackages())]
    for folder in folders:
        for entry in sorted(os.listdir(folder)):
            if (entry.startswith(("scarab", "__editable__")) or entry.endswith(".pth")
                    or entry == "__pycache__" or (dest / entry).exists()):
                continue
            (dest / entry).symlink_to(folder / entry)


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> Path:
    """`install.sh --boat-id 2 --prefix ROOT --offline --no-start`, as on a fresh boat computer."""
    root = tmp_path_factory.mktemp("root")
    link_dependencies(root / "deps")
    venv = root / "opt" / "scarab" / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True)
    purelib = subprocess.run([str(venv / "bin" / "python"), "-c", "import sysconfig; print(sysconfig.get_path('purelib'))"],
                             capture_output=True, text=True, check=True).stdout.strip()
    Path(purelib, "scarab-deps.pth").write_text(str(root / "deps") + "\n")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    done = subprocess.run(["bash", str(INSTALL), "--boat-id", "2", "--prefix", str(root), "--offline", "--no-start"],
                          capture_output=True, text=True, timeout=300, env=env)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "install.sh: config ok: boat 2, mission idle" in done.stdout
    assert "(--prefix: not run) systemctl enable scarab-boat.service" in done.stdout
    return root


def test_install_into_a_prefix_and_the_unit_verifies(installed):
    root = installed
    unit_path = root / "etc" / "systemd" / "system" / "scarab-boat.service"
    verify = subprocess.run([systemd_analyze(), "verify", str(unit_path)], capture_output=True, text=True, timeout=60)
    assert verify.returncode == 0 and verify.stderr.strip() == "", verify.stderr
    unit = read_unit(unit_path)
    service, head = unit["Service"], unit["Unit"]
    assert service["Type"] == "notify" and int(service["WatchdogSec"]) > 0
    assert (service["Restart"], service["RestartPreventExitStatus"]) == ("on-failure", "2")
    assert int(head["StartLimitBurst"]) > 0 and int(head["StartLimitIntervalSec"]) > 0
    assert service["User"] == "scarab" and set(service["SupplementaryGroups"].split()) == {"dialout", "video"}
    assert (service["ProtectSystem"], service["ProtectHome"], service["PrivateTmp"]) == ("strict", "true", "true")
    assert (service["IPAddressAllow"], service["IPAddressDeny"]) == ("localhost", "any")
    assert "network" not in head.get("After", "") + head.get("Wants", "")
    assert {"mavlink-router.service", "dev-autopilot.device"} <= set(head["After"].split())
    assert service["ExecStart"].split() == [str(root / "opt/scarab/venv/bin/scarab"), "boat", "--config",
                                            str(root / "etc/scarab/boat.yaml")]
    assert service["ReadWritePaths"] == str(root / "var/lib/scarab")
    assert (root / "usr/local/bin/scarab").resolve() == root / "opt/scarab/venv/bin/scarab"
    rules = (root / "etc/udev/rules.d/99-scarab-autopilot.rules").read_text()
    assert 'SYMLINK+="autopilot"' in rules and 'TAG+="systemd"' in rules
    config = yaml.safe_load((root / "etc/scarab/boat.yaml").read_text())
    assert config["boat_id"] == 2 and config["mission"]["type"] == "idle"
    assert config["preflight"]["params_file"] == str(root / "etc/scarab/autopilot.parm")
    from onboard.field.parm_file import read_parm_file
    assert {p.name: p.value for p in read_parm_file(root / "etc/scarab/autopilot.parm")}["SYSID_THISMAV"] == 2
    # Re-running upgrades the code and keeps the crew's files; --rf-allowed lifts the address filter.
    (root / "etc/scarab/boat.yaml").write_text((root / "etc/scarab/boat.yaml").read_text() + "# crew edit\n")
    again = subprocess.run(["bash", str(INSTALL), "--boat-id", "2", "--prefix", str(root), "--offline", "--no-start",
                            "--rf-allowed"], capture_output=True, text=True, timeout=300,
                           env={k: v for k, v in os.environ.items() if k != "PYTHONPATH"})
    assert again.returncode == 0, again.stderr
    assert "keeping existing" in again.stdout and (root / "etc/scarab/boat.yaml").read_text().endswith("# crew edit\n")
    dropin = read_unit(root / "etc/systemd/system/scarab-boat.service.d/rf-allowed.conf")["Service"]
    assert (dropin["IPAddressAllow"], dropin["IPAddressDeny"]) == ("", "")


def test_installed_service_starts_arms_nothing_and_reports(installed, tmp_path):
    """The installed unit's command as systemd runs it (its working directory and
    environment, NOTIFY_SOCKET and WATCHDOG_USEC) against the emulator."""
    root = installed
    service = read_unit(root / "etc/systemd/system/scarab-boat.service")["Service"]
    config_path = root / "etc/scarab/boat.yaml"
    port = free_udp_port()
    text = config_path.read_text().replace("udpout:127.0.0.1:14560", f"udpout:127.0.0.1:{port}")
    config_path.write_text(text)                 # the crew's one edit: where the autopilot is
    truth = tmp_path / "truth.jsonl"
    emulator = start_emulator(port, truth, boat_id=2)
    notify = NotifySocket()
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    name, _, value = service["Environment"].partition("=")
    env.update({name: value, "NOTIFY_SOCKET": notify.address, "WATCHDOG_USEC": "1000000"})
    boat = subprocess.Popen(service["ExecStart"].split(), cwd=service["WorkingDirectory"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        notify.wait_for("READY", 20, "1")
        notify.wait_for("STATUS", 5, "link up")
        time.sleep(2.5)
        boat.send_signal(signal.SIGTERM)
        out, err = boat.communicate(timeout=15)
    finally:
        if boat.poll() is None:
            boat.kill()
        emulator.stop()
        notify.close()
    assert boat.returncode == 0 and "Traceback" not in err, err
    assert "control: none; will not change the mode, arm or drive (mission idle)" in out
    pings = [at for at, _ in notify.lines("WATCHDOG")]
    assert len(pings) >= 4 and max(b - a for a, b in zip(pings, pings[1:])) < 0.8
    assert any("idle" in status for _, status in notify.lines("STATUS"))
    assert notify.lines("STOPPING")
    rows = truth_rows(truth)
    assert rows and not any(r["armed"] for r in rows) and all(r["north_m"] == 0.0 for r in rows)
    logs = sorted((root / "var/lib/scarab/logs").iterdir())
    assert [p.suffix for p in logs] == [".jsonl", ".tlog"] and logs[0].name.startswith("boat2-")


def test_watchdog_pings_stop_while_the_event_loop_stalls(tmp_path):
    port = free_udp_port()
    emulator = start_emulator(port, tmp_path / "truth.jsonl")
    notify = NotifySocket(str(tmp_path / "notify.sock"))
    cfg = config_from_mapping({"boat_id": 1, "mission": {"type": "idle"},
                               "autopilot": {"url": f"udpout:127.0.0.1:{port}"}}, "boat.yaml")
    stall = {}

    async def run() -> None:
        loop = asyncio.get_running_loop()
        boat = BoatProcess(cfg, JsonLinesLog(tmp_path / "boat.jsonl"), loop,
                           notifier=Notifier(notify.address, watchdog_us=1_000_000))
        task = asyncio.create_task(boat.run())
        while not notify.lines("READY"):
            await asyncio.sleep(0.05)
        await asyncio.sleep(2.0)
        stall["start"] = time.monotonic()
        time.sleep(3.0)                   # a callback that blocks the event loop
        stall["end"] = time.monotonic()
        await asyncio.sleep(2.0)
        boat.stopping.set()
        await task

    try:
        asyncio.run(asyncio.wait_for(run(), 60))
    finally:
        emulator.stop()
        notify.close()
    pings = [at for at, _ in notify.lines("WATCHDOG")]
    before = [p for p in pings if p < stall["start"]]
    after = [p for p in pings if p > stall["end"]]
    assert len(before) >= 3 and len(after) >= 3
    assert not [p for p in pings if stall["start"] + 0.1 < p < stall["end"]], "pinged while the loop was stalled"
    gaps = [b - a for a, b in zip(pings, pings[1:])]
    assert max(gaps) >= 2.9 and sorted(gaps)[-2] < 0.8    # one long gap: the stall; otherwise every 0.5 s


def test_before_ready_the_start_timeout_is_extended_and_outside_systemd_nothing_is_sent(tmp_path):
    notify = NotifySocket()
    clock = [0.0]
    status = ["link waiting"]
    reporter = ServiceReporter(Notifier(notify.address, watchdog_us=4_000_000), lambda: status[0],
                               clock=lambda: clock[0])
    try:
        for _ in range(10):               # 2 s without an autopilot
            reporter.tick(link_up=False)
            clock[0] += 0.2
        status[0] = "link up"
        reporter.tick(link_up=True)
        clock[0] += 2.0
        reporter.tick(link_up=True)
        deadline = time.monotonic() + 2
        while len(notify.messages) < 3 and time.monotonic() < deadline:
            time.sleep(0.02)
    finally:
        notify.close()
    texts = [text for _, text in notify.messages]
    assert texts[0] == "STATUS=link waiting\nEXTEND_TIMEOUT_USEC=8000000"
    assert texts[1] == "READY=1\nSTATUS=link up\nWATCHDOG=1" and texts[2] == "WATCHDOG=1"
    silent = Notifier.from_environment({})
    assert not silent.enabled and silent.send("READY=1") is False
    assert Notifier.from_environment({"NOTIFY_SOCKET": "@x", "WATCHDOG_USEC": "5000000",
                                      "WATCHDOG_PID": str(os.getpid() + 1)}).watchdog_us is None
