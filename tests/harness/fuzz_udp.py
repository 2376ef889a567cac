"""Sending fuzz frames over real UDP without losing them unseen: paced, with the
kernel's receive-buffer drops (this network namespace's /proc/net/snmp) counted,
so a test knows how many frames actually reached the process under test."""
from __future__ import annotations

import os
import socket
import time

DEFAULT_FRAMES = 100_000


def fuzz_frames(config) -> int:
    """How many frames a fuzz test sends: --fuzz-frames, else SCARAB_FUZZ_FRAMES, else 100,000."""
    value = config.getoption("--fuzz-frames")
    if value is None:
        value = int(os.environ.get("SCARAB_FUZZ_FRAMES", DEFAULT_FRAMES))
    return value


LONG_FRAMES = 10_000_000


def fuzz_runs(config, long_run: bool) -> int:
    """Frames for the default fuzz test (skipped when a long count was asked for: the
    slow test runs it) or for the slow one (at least 10 million)."""
    import pytest
    frames = fuzz_frames(config)
    if long_run:
        return max(frames, LONG_FRAMES)
    if frames > 1_000_000:
        pytest.skip("a long fuzz count: the test marked slow runs it")
    return frames


def fuzz_tests(fuzz):
    """The default fuzz test and its slow variant (at least 10 million frames) for
    `fuzz(tmp_path, frames)`, the one place both take their frame counts and time
    limits: `test_x, test_x_long = fuzz_tests(fuzz_the_x)`."""
    import pytest

    @pytest.mark.timeout(300)
    def default(tmp_path, pytestconfig):
        fuzz(tmp_path, fuzz_runs(pytestconfig, long_run=False))

    @pytest.mark.slow
    @pytest.mark.timeout(3 * 3600)
    def long(tmp_path, pytestconfig):
        fuzz(tmp_path, fuzz_runs(pytestconfig, long_run=True))

    return default, long


def udp_receive_drops() -> int:
    """UDP datagrams the kernel dropped for a full receive buffer, in this namespace."""
    lines = [line.split() for line in open("/proc/net/snmp") if line.startswith("Udp:")]
    header, values = lines[0], lines[1]
    return int(values[header.index("RcvbufErrors")])


def drain(sock: socket.socket) -> None:
    """Read and forget what waits on a non-blocking socket (telemetry sent back to a fuzzer)."""
    while True:
        try:
            sock.recv(65535)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return


class Pacer:
    """At most `rate_hz` sends a second, averaged over the run."""

    def __init__(self, rate_hz: float):
        self.period_s = 1.0 / rate_hz
        self.start = time.monotonic()
        self.sent = 0

    def wait(self) -> None:
        self.sent += 1
        ahead = self.start + self.sent * self.period_s - time.monotonic()
        if ahead > 0:
            time.sleep(ahead)
