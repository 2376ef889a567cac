"""The process that owns one run: `python -m hil_sim.campaign.guard --time-limit S -- CMD...`.

It starts CMD (a `scarab swarm` launcher) as the leader of a new session with no
terminal, so the launcher keeps its simulator and boat processes in its own
process group, and the whole run is that one group. The guard ends the group:
- when the time limit passes (exit code TIMEOUT_EXIT),
- when its parent, the Dask worker, dies (a worker killed by its nanny, a
  machine's out-of-memory killer or Ctrl-C must not leave a run behind),
- on SIGTERM.
Ending is SIGINT to the launcher first (it stops the simulator and the boats in
order and scores what ran), then SIGKILL to the group after a grace period.
The guard ignores SIGINT: a Ctrl-C meant for the campaign reaches it through
its parent's death instead, after the run's folder is in order.
Otherwise it exits with CMD's exit code.
"""
from __future__ import annotations

import argparse
import os
import signal
import subprocess
import sys
import time

TIMEOUT_EXIT = 124          # as coreutils' timeout
ORPHANED_EXIT = 125
POLL_S = 0.2
DEFAULT_GRACE_S = 20.0


def kill_group(pgid: int, sig: int = signal.SIGKILL) -> None:
    try:
        os.killpg(pgid, sig)
    except (ProcessLookupError, PermissionError):
        pass


def end_run(process: subprocess.Popen, grace_s: float) -> None:
    """SIGINT to the launcher, SIGKILL to its group after grace_s."""
    if process.poll() is None:
        process.send_signal(signal.SIGINT)
        try:
            process.wait(timeout=grace_s)
        except subprocess.TimeoutExpired:
            pass
    kill_group(process.pid)
    process.wait()


def guard(command: list[str], time_limit_s: float, grace_s: float) -> int:
    parent = os.getppid()
    stop = {"requested": False}
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, lambda *_: stop.update(requested=True))
    process = subprocess.Popen(command, start_new_session=True)
    deadline = time.monotonic() + time_limit_s
    try:
        while process.poll() is None:
            if time.monotonic() >= deadline:
                print(f"campaign guard: time limit of {time_limit_s:g} s reached; ending the run",
                      file=sys.stderr, flush=True)
                end_run(process, grace_s)
                return TIMEOUT_EXIT
            if os.getppid() != parent or stop["requested"]:
                print("campaign guard: the worker is gone; ending the run", file=sys.stderr, flush=True)
                end_run(process, grace_s)
                return ORPHANED_EXIT
            time.sleep(POLL_S)
    finally:
        kill_group(process.pid)      # anything the launcher left behind
    return process.returncode


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m hil_sim.campaign.guard",
                                     description="run one campaign run as one process group")
    parser.add_argument("--time-limit", type=float, required=True, help="wall seconds")
    parser.add_argument("--grace", type=float, default=DEFAULT_GRACE_S,
                        help="wall seconds between SIGINT and SIGKILL")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="-- CMD ARGS...")
    args = parser.parse_args(argv)
    command = args.command[1:] if args.command[:1] == ["--"] else args.command
    if not command:
        parser.error("no command given")
    return guard(command, args.time_limit, args.grace)


if __name__ == "__main__":
    sys.exit(main())
