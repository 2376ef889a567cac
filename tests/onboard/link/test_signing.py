"""The boat's MAVLink 2 signing: a key file of its own, refused when others can
read it; a signature timestamp that never goes back across restarts, even with
the clock behind; and end to end against the emulator: a signed boat drives the
`line` scenario exactly as an unsigned one does, and a boat without the key
never gets control of a signed autopilot."""
from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

import tools.behaviour_check as bc
from boat_harness import PYTHON, REPO, Proc, read_log, start_boat, write_config
from onboard.config import ConfigError, load_config
from onboard.link.signing import (EPOCH_2015_S, UNITS_PER_S, LinkSigning, SigningKeyError, read_key_file,
                                  saved_timestamp, write_key_file)
from pymavlink.dialects.v20 import ardupilotmega as mav
from rf_harness import free_port_block

pytestmark = pytest.mark.timeout(180)


@pytest.fixture
def key_file(tmp_path):
    path = tmp_path / "boat1.key"
    write_key_file(path, os.urandom(32))
    return path


def test_a_key_others_can_read_is_refused_in_one_line(tmp_path, key_file):
    assert len(read_key_file(key_file)) == 32 and oct(key_file.stat().st_mode & 0o777) == "0o600"
    for mode in (0o640, 0o604, 0o620):
        key_file.chmod(mode)
        with pytest.raises(SigningKeyError, match=rf"mode 0{mode:o}\); chmod 600"):
            read_key_file(key_file)
    config = write_config(tmp_path, 14550, **{"autopilot.signing_key": str(key_file)})
    with pytest.raises(ConfigError) as info:
        load_config(config)
    assert "autopilot.signing_key:" in str(info.value) and "\n" not in str(info.value)
    key_file.chmod(0o600)
    assert load_config(config).autopilot.signing_key == str(key_file)
    short = tmp_path / "short.key"
    short.write_bytes(b"abc")
    short.chmod(0o600)
    with pytest.raises(SigningKeyError, match="expected a 32-byte key"):
        read_key_file(short)
    raw = tmp_path / "raw.key"
    raw.write_bytes(bytes(range(32)))
    raw.chmod(0o600)
    assert read_key_file(raw) == bytes(range(32))


def test_the_timestamp_survives_a_restart_with_the_clock_behind(key_file):
    now = time.time()
    first = LinkSigning(key_file, mav.MAVLink(None, 1, 191), wall_clock=lambda: now)
    first.mav.signing.timestamp += 5 * UNITS_PER_S           # five seconds of signed messages
    assert first.save() is None and saved_timestamp(key_file) == first.mav.signing.timestamp
    assert oct(os.stat(str(key_file) + ".timestamp").st_mode & 0o777) == "0o600"
    # the boat computer boots in 2015 (no clock battery): the timestamp still goes forward
    again = LinkSigning(key_file, mav.MAVLink(None, 1, 191), wall_clock=lambda: EPOCH_2015_S + 60.0)
    assert again.mav.signing.timestamp > first.mav.signing.timestamp
    assert again.mav.signing.sign_outgoing and again.mav.signing.secret_key == read_key_file(key_file)


def _swarm_line(out, key=None):
    extra = ["--signing-key", str(key)] if key else []
    result = subprocess.run([sys.executable, "-m", "onboard.cli", "swarm", "line", "--out", str(out),
                             "--speed", "max", "--duration", "40", "--no-plots",
                             "--port-base", str(free_port_block(1)), *extra],
                            capture_output=True, text=True, cwd=REPO, timeout=150)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-2000:]


def test_a_signed_boat_drives_the_line_as_an_unsigned_one(tmp_path, key_file, monkeypatch):
    _swarm_line(tmp_path / "plain")
    _swarm_line(tmp_path / "signed", key_file)
    boat = read_log(tmp_path / "signed" / "boat-1.jsonl")
    assert boat[0]["autopilot_signing"] is True
    assert boat[-1]["event"] == "shutdown" and boat[-1]["signing_rejected"] == 0
    # the same run to the last digit, but for the signing fields themselves
    monkeypatch.setattr(bc, "VOLATILE_KEYS", bc.VOLATILE_KEYS | {"autopilot_signing", "signing", "signing_rejected",
                                                                 "autopilot_url", "url", "message", "config"})
    assert bc.compare_logs(tmp_path / "plain", tmp_path / "signed") == []


def test_a_boat_without_the_key_never_gets_control_of_a_signed_autopilot(tmp_path, key_file):
    port = free_port_block(1)
    # not --wait-for-boats: a boat whose packets are all dropped never attaches
    sim = Proc([PYTHON, "-m", "onboard.cli", "sim", "line", "--quiet", "--port-base", str(port), "--speed", "1",
                "--duration", "6", "--signing-key", str(key_file), "--out", str(tmp_path / "sim")])
    boat = start_boat(write_config(tmp_path, port))
    try:
        sim.p.wait(timeout=60)
    finally:
        boat.stop()
        sim.stop()
    log = read_log(tmp_path / "boat.jsonl")
    events = [r.get("event") for r in log]
    assert "link_up" in events and "in_control" not in events            # it hears, it is not obeyed
    assert any(r.get("event") in ("set_mode", "arm") for r in log)      # asked, and asked again
    states = [r for r in read_log(tmp_path / "sim" / "sim.jsonl") if "armed" in r]
    assert states and not any(r["armed"] for r in states)
