"""`scarab params diff|push|save` as a subprocess against the emulator over real UDP."""
import os
import subprocess
import sys

import pytest

from hil_sim.autopilot.params import ParamTable, default_params_path
from onboard.field.param_values import stored_value
from onboard.field.params_command import render_to_text
from onboard.field.parm_file import read_parm_file
from udp_harness import REPO, Harness, free_udp_port


def scarab_params(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(REPO))
    return subprocess.run([sys.executable, "-m", "onboard.cli", "params", *args], cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture
def emulator():
    h = Harness()   # the packaged sitl-bay.parm, boat 1
    yield h
    h.close()


def emulator_table(boat_id: int = 1) -> ParamTable:
    """What the emulator holds at boot: the packaged file, the system ids set from the boat id."""
    p = ParamTable()
    p.load_file(default_params_path())
    p.set("SYSID_THISMAV", boat_id)
    p.set("SYSID_MYGCS", boat_id)
    return p


def test_diff_lists_exactly_the_differences_push_applies_them(emulator, tmp_path):
    field = tmp_path / "boat1.parm"
    field.write_text(render_to_text(1, "gps-free"))
    table = emulator_table()
    expected = [line.name for line in read_parm_file(field)
                if stored_value(table.type_of(line.name), line.value) != table.get(line.name)]
    assert "GPS_TYPE" in expected and "COMPASS_USE" not in expected and "CRUISE_SPEED" not in expected
    url = f"udpout:127.0.0.1:{emulator.port}"

    before = scarab_params("diff", str(field), "--connect", url, "--save", str(tmp_path / "before.parm"))
    assert before.returncode == 1, before.stderr
    lines = before.stdout.splitlines()
    assert [ln.split()[0] for ln in lines[:-1]] == expected
    assert lines[-1] == f"{len(expected)} differences"
    assert "reading parameters" in before.stderr
    saved = {p.name: p.value for p in read_parm_file(tmp_path / "before.parm")}
    assert len(saved) == len(table) and saved["GPS_TYPE"] == 1

    push = scarab_params("push", str(field), "--connect", url)
    assert push.returncode == 0, push.stdout + push.stderr
    assert f"{len(expected)} set and read back, 0 not applied" in push.stdout
    assert "GPS_TYPE: 1 -> 0" in push.stdout

    after = scarab_params("diff", str(field), "--connect", url)
    assert (after.returncode, after.stdout) == (0, "no differences\n")


def test_push_reports_a_name_the_autopilot_does_not_know(emulator, tmp_path):
    f = tmp_path / "mixed.parm"
    f.write_text("CRUISE_SPEED 1.25\nGUID_TIMEOUT 3\n")
    url = f"udpout:127.0.0.1:{emulator.port}"
    push = scarab_params("push", str(f), "--connect", url, "--backup", str(tmp_path / "backup.parm"))
    assert push.returncode == 1
    assert "GUID_TIMEOUT: the autopilot has no such parameter (not sent)" in push.stdout
    assert "CRUISE_SPEED: 1.5 -> 1.25" in push.stdout
    assert {p.name: p.value for p in read_parm_file(tmp_path / "backup.parm")}["CRUISE_SPEED"] == 1.5
    diff = scarab_params("diff", str(f), "--connect", url)
    assert diff.returncode == 1
    assert diff.stdout.splitlines()[0].split()[0] == "GUID_TIMEOUT"
    assert diff.stdout.splitlines()[-1] == "1 difference (1 not on the autopilot)"
    save = scarab_params("save", str(tmp_path / "now.parm"), "--connect", url, "--source-system", "250")
    assert save.returncode == 0, save.stderr
    assert {p.name: p.value for p in read_parm_file(tmp_path / "now.parm")}["CRUISE_SPEED"] == 1.25


def test_push_refuses_another_boats_file(emulator, tmp_path):
    f = tmp_path / "boat2.parm"
    f.write_text(render_to_text(2))
    push = scarab_params("push", str(f), "--connect", f"udpout:127.0.0.1:{emulator.port}")
    assert push.returncode == 2
    assert "sets SYSID_THISMAV 2 but this autopilot is system 1" in push.stderr
    assert "SYSID_THISMAV:" not in push.stdout


def test_bad_link_and_file_give_one_line_errors(tmp_path):
    f = tmp_path / "a.parm"
    f.write_text("CRUISE_SPEED 1.5\n")
    bad = scarab_params("diff", str(f), "--connect", "udp:14550")
    assert bad.returncode == 2 and len(bad.stderr.splitlines()) == 1
    assert "--connect 'udp:14550': expected udp:HOST:PORT" in bad.stderr      # names the form it expected
    silent = scarab_params("diff", str(f), "--connect", f"udpout:127.0.0.1:{free_udp_port()}", "--timeout", "1")
    assert silent.returncode == 2 and "no autopilot heartbeat" in silent.stderr
    missing = scarab_params("push", str(tmp_path / "none.parm"), "--connect", "udpout:127.0.0.1:9")
    assert missing.returncode == 2 and "none.parm: cannot read parameter file" in missing.stderr


class LossyProxy:
    """UDP between the tool and the emulator that drops every third datagram from the
    emulator while the first parameter list streams, as a slow radio link does."""

    def __init__(self, emulator_port: int, drop_first: int = 12) -> None:
        import socket
        import threading
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.2)
        self.port = self.sock.getsockname()[1]
        self.emulator = ("127.0.0.1", emulator_port)
        self.client = None
        self.dropped = 0
        self.drop_first = drop_first
        self._seen_from_emulator = 0
        self._stop = False
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def _run(self) -> None:
        while not self._stop:
            try:
                data, addr = self.sock.recvfrom(65535)
            except OSError:
                continue
            if addr == self.emulator:
                self._seen_from_emulator += 1
                if b"\x16\x00\x00" in data and self.dropped < self.drop_first \
                        and self._seen_from_emulator % 3 == 0:
                    self.dropped += 1       # a datagram holding a PARAM_VALUE (msgid 22)
                    continue
                if self.client is not None:
                    self.sock.sendto(data, self.client)
            else:
                self.client = addr
                self.sock.sendto(data, self.emulator)

    def close(self) -> None:
        self._stop = True
        self.thread.join(timeout=2)
        self.sock.close()


def test_parameters_lost_on_the_link_are_asked_for_again(emulator, tmp_path):
    proxy = LossyProxy(emulator.port)
    try:
        save = scarab_params("save", str(tmp_path / "all.parm"), "--connect", f"udpout:127.0.0.1:{proxy.port}")
    finally:
        proxy.close()
    assert save.returncode == 0, save.stderr
    assert proxy.dropped > 0
    assert len(read_parm_file(tmp_path / "all.parm")) == len(emulator_table())
