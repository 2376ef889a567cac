"""The emulated autopilot's serial port: a pseudo-terminal whose slave side the
boat process opens as it would open /dev/ttyACM0 on a boat, through a stable
symlink (the pty's own /dev/pts/N changes every time it is made).

Why the emulator serves the pty itself rather than a bridge relaying it to the
emulator's UDP port: a flight controller has a serial MAVLink port beside its
USB or network one, and so does the emulator now; the simulator's lockstep sees
the boat's command the moment it is written to the pty (the port is one more
descriptor the emulator reads), with no relay process or thread between them
that could reorder an instant's telemetry and the boat's answer, or add a
scheduling delay the boat's tick rule would have to absorb.

The emulator keeps a descriptor of the slave side open itself, so the master
never reads as hung up while no boat has the device open (a real UART does not
stop when nobody listens either); bytes written meanwhile wait in the tty's
buffer, which the boat flushes when it opens the device, and once that buffer
is full further output is dropped, as a UART would lose it.

`vanish()` is the cable pulled: the symlink is removed and the pty closed, so a
boat holding it open reads an error and one trying to open the path finds
nothing; `appear()` makes a new pty behind the same symlink.
"""
from __future__ import annotations

import os
import termios
import tty
from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mav

_READ_BYTES = 65536


class PtyPort:
    def __init__(self, link_path: str | Path, boat_id: int):
        self.link_path = Path(link_path)
        self.boat_id = boat_id
        self.master: int | None = None
        self._slave: int | None = None
        self.device_name: str | None = None
        self.parser: mav.MAVLink | None = None
        self.dropped_bytes = 0
        self.appearances = 0
        if self.link_path.exists() and not self.link_path.is_symlink():
            raise OSError(f"boat {boat_id} autopilot: {self.link_path} exists and is not a symlink; "
                          "choose another --serial folder")
        self.appear()

    @property
    def present(self) -> bool:
        return self.master is not None

    def appear(self) -> None:
        if self.master is not None:
            return
        master, slave = os.openpty()
        tty.setraw(slave, termios.TCSANOW)
        os.set_blocking(master, False)
        self.master, self._slave = master, slave
        self.device_name = os.ttyname(slave)
        tmp = self.link_path.with_name(f".{self.link_path.name}.new")
        try:
            tmp.unlink()
        except FileNotFoundError:
            pass
        os.symlink(self.device_name, tmp)
        os.replace(tmp, self.link_path)
        # A fresh stream: bytes of a packet torn by the last vanish are gone with it.
        self.parser = mav.MAVLink(None, srcSystem=self.boat_id, srcComponent=1)
        self.parser.robust_parsing = True
        self.appearances += 1

    def vanish(self) -> None:
        if self.master is None:
            return
        try:
            self.link_path.unlink()
        except FileNotFoundError:
            pass
        for fd in (self.master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass
        self.master = self._slave = None
        self.device_name = None

    def close(self) -> None:
        self.vanish()

    def read(self) -> bytes | None:
        """What the boat wrote (None when nothing waits or the port is gone)."""
        if self.master is None:
            return None
        try:
            data = os.read(self.master, _READ_BYTES)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError:
            return None
        return data or None

    def write(self, data: bytes) -> None:
        if self.master is None:
            return
        try:
            sent = os.write(self.master, data)
        except (BlockingIOError, InterruptedError):
            sent = 0
        except OSError:
            sent = 0
        self.dropped_bytes += len(data) - sent
