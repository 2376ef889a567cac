"""`scarab params signing` against the emulator over UDP: a new key, sent in
SETUP_SIGNING, proven by the autopilot's signed heartbeat; from then on an
unsigned companion is refused and one with the key obeyed; --clear turns it off."""
from __future__ import annotations

import subprocess
import sys
import time

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mav

from onboard.link.signing import clock_timestamp, enable, read_key_file
from udp_harness import REPO, Harness, wait_for

pytestmark = pytest.mark.timeout(120)


def _params(*args):
    return subprocess.run([sys.executable, "-m", "onboard.cli", "params", *args], capture_output=True, text=True,
                          cwd=REPO, timeout=60)


def _arm_acked(harness, key) -> bool:
    client = harness.client()
    if key is not None:
        enable(client.mav, key, clock_timestamp(time.time()))
    client.mav.heartbeat_send(mav.MAV_TYPE_ONBOARD_CONTROLLER, mav.MAV_AUTOPILOT_INVALID, 0, 0, 0)
    client.mav.command_long_send(1, 1, mav.MAV_CMD_COMPONENT_ARM_DISARM, 0, 0, 0, 0, 0, 0, 0, 0)
    acked = wait_for(client, "COMMAND_ACK", 1.5) is not None
    client.close()
    return acked


def test_params_signing_sets_the_key_and_clears_it(tmp_path):
    harness = Harness()
    key_file = tmp_path / "boat1.key"
    try:
        connect = f"udpout:127.0.0.1:{harness.port}"
        assert _arm_acked(harness, None)
        result = _params("signing", "--key", str(key_file), "--generate", "--connect", connect)
        assert result.returncode == 0, result.stderr
        assert "now signs with" in result.stderr
        key = read_key_file(key_file)
        assert not _arm_acked(harness, None) and _arm_acked(harness, key)
        again = _params("signing", "--key", str(key_file), "--generate", "--connect", connect)
        assert again.returncode == 2 and "exists already" in again.stderr
        result = _params("signing", "--key", str(key_file), "--clear", "--connect", connect)
        assert result.returncode == 0, result.stderr
        assert _arm_acked(harness, None)
    finally:
        harness.close()
