"""Port blocks for concurrent runs on one host.

A run uses its autopilots' UDP ports and its perception TCP ports from its
port base up (boat i at base + 10*(i-1), its stream at that + 1). Every run on a
host takes a block of BLOCK_PORTS ports by locking a file named after the
block's base (flock: the kernel drops the lock when the last descriptor of it
closes, so a crashed holder never leaves a block taken). The descriptor is
handed to the process that owns the run, so a block stays taken while any
part of the run may still hold its sockets, even if the worker that leased it
died.
"""
from __future__ import annotations

import fcntl
import os
import tempfile
from pathlib import Path

BLOCK_PORTS = 500        # 25 boats use 241; room for 49
HIGHEST_PORT = 65535


class NoFreePortBlock(RuntimeError):
    pass


def lock_dir() -> Path:
    return Path(os.environ.get("SCARAB_CAMPAIGN_LOCKS", Path(tempfile.gettempdir()) / "scarab-campaign-ports"))


def block_bases(port_base: int) -> range:
    return range(port_base, HIGHEST_PORT - BLOCK_PORTS + 2, BLOCK_PORTS)


def lease_port_block(port_base: int) -> tuple[int, int]:
    """(the block's first port, the open lock descriptor): the lowest free block
    at or above port_base. Close the descriptor (or let every holder exit) to
    give the block back."""
    folder = lock_dir()
    folder.mkdir(parents=True, exist_ok=True)
    for base in block_bases(port_base):
        fd = os.open(folder / f"{base}.lock", os.O_RDWR | os.O_CREAT, 0o666)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            continue
        return base, fd
    raise NoFreePortBlock(f"every port block from {port_base} up is taken by a run on this host")
