"""The autopilot on a serial device (a flight controller's USB port, /dev/ttyACM0,
or a UART on TELEM2, /dev/ttyAMA0), read without blocking the event loop.

The device is opened non-blocking (O_NONBLOCK, O_NOCTTY), set to raw 8N1 at the
endpoint's baud rate with termios (no flow control, modem lines ignored),
claimed for this process alone (TIOCEXCL: a second boat process, or a modem
manager, gets "device busy"), flushed of whatever was queued before we came,
and read with `loop.add_reader`. No pyserial: termios is all a raw MAVLink port
needs, and it adds no dependency to the boat's install.

Unplugged and plugged back (the device node disappears and returns at the same
path, or a udev link points at a new node): a read that fails or ends, or the
path no longer naming the device we hold (checked on every supervision call),
closes it with one status line and an event; the path is then tried again,
every 0.2 s doubling to 1 s, until it opens, with one status line and an event
when it is back. A device that is missing when the process starts is waited
for the same way (systemd may start us before USB has enumerated); one that
cannot be opened for another reason (no permission, not a tty) is an error at
start.
"""
from __future__ import annotations

import asyncio
import errno
import fcntl
import os
import termios
import time
from typing import Callable

from onboard.link.endpoint import SerialEndpoint
from onboard.link.transport import LinkOpenError, StreamLink, os_error_text

_READ_BYTES = 65536
_RETRY_INITIAL_S = 0.2
_RETRY_MAX_S = 1.0
_CHECK_PATH_EVERY_S = 1.0


class SerialTransport(StreamLink):
    def __init__(self, endpoint: SerialEndpoint, emit: Callable[..., None],
                 wall_clock: Callable[[], float] = time.monotonic):
        super().__init__(emit, wall_clock, retry_initial_s=_RETRY_INITIAL_S, retry_max_s=_RETRY_MAX_S)
        self.endpoint = endpoint
        self.path = endpoint.device
        self._device: tuple[int, int] | None = None      # (st_dev, st_rdev) of the node we hold
        self._gone_since: float | None = None
        self._last_failure: str | None = None
        self._next_path_check = 0.0
        self.opens = 0

    @property
    def description(self) -> str:
        return self.endpoint.describe()

    @property
    def fd(self) -> int | None:
        return self._fd

    def silence_hint(self) -> str:
        if self._fd is not None:
            return ""
        return f"{self.path} is not there" if self._last_failure is None else f"{self.path}: {self._last_failure}"

    # ------------------------------------------------------------------ lifecycle
    def open(self, loop: asyncio.AbstractEventLoop, on_readable: Callable[[], None]) -> None:
        self._loop, self._on_readable = loop, on_readable
        try:
            self._open_device()
        except FileNotFoundError:
            self._gone_since = self.wall()
            self.emit("serial_waiting", f"serial device {self.path} is not there yet; waiting for it",
                      device=self.path)
            self._retry_later(self._try_reopen)
        except OSError as exc:
            raise LinkOpenError(self._open_failure(exc)) from None

    def _open_device(self) -> None:
        fd = os.open(self.path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK | os.O_CLOEXEC)
        try:
            fcntl.ioctl(fd, termios.TIOCEXCL)
            termios.tcsetattr(fd, termios.TCSANOW, raw_attributes(termios.tcgetattr(fd), self.endpoint.baud))
            termios.tcflush(fd, termios.TCIOFLUSH)
            st = os.fstat(fd)
        except (OSError, termios.error) as exc:
            os.close(fd)
            if isinstance(exc, termios.error):
                raise OSError(exc.args[0], exc.args[1]) from None
            raise
        self._device = (st.st_dev, st.st_rdev)
        self.opens += 1
        self._next_path_check = self.wall() + _CHECK_PATH_EVERY_S
        self._attach(fd, lambda data: os.write(fd, data))

    def _open_failure(self, exc: OSError) -> str:
        if exc.errno in (errno.EACCES, errno.EPERM):
            return (f"cannot open serial device {self.path} (permission denied): add the boat's user to "
                    "the dialout group")
        if exc.errno == errno.EBUSY:
            return f"cannot open serial device {self.path} (busy): another process has it open"
        if exc.errno == errno.ENOTTY:
            return f"{self.path} is not a serial device (it takes no termios settings)"
        return f"cannot open serial device {self.path} ({os_error_text(exc)})"

    def _release(self) -> None:
        fd = self._detach()
        if fd is not None:
            try:
                os.close(fd)
            except OSError:
                pass

    # ------------------------------------------------------------------ gone and back
    def _lost(self, reason: str) -> None:
        if self._fd is None:
            return
        self._release()
        self._gone_since = self.wall()
        self._last_failure = None
        self.emit("serial_lost", f"serial device {self.path} gone ({reason}); reopening it when it returns",
                  device=self.path, reason=reason)
        self._reset_backoff()
        self._retry_later(self._try_reopen)

    def _try_reopen(self) -> None:
        self._retry = None
        try:
            self._open_device()
        except OSError as exc:
            if exc.errno == errno.ENOENT:
                self._last_failure = None
            else:
                failure = self._open_failure(exc)
                if failure != self._last_failure:
                    self.emit("serial_reopen_failed", None, device=self.path, error=failure)
                self._last_failure = failure
            self._retry_later(self._try_reopen)
            return
        away_s = self.wall() - self._gone_since if self._gone_since is not None else 0.0
        self._gone_since = None
        self._last_failure = None
        what = "back" if self.opens > 1 else "there"
        self.emit("serial_back", f"serial device {self.path} {what} after {away_s:.1f} s; opened at "
                  f"{self.endpoint.baud} baud", device=self.path, away_s=round(away_s, 3),
                  baud=self.endpoint.baud, reopened=self.opens > 1)

    def supervise(self) -> None:
        """The path must still name the device we hold: a node that was removed, or
        a link that now points at a new one, means the old one is gone even if its
        descriptor has not failed yet."""
        if self._fd is None or self.wall() < self._next_path_check:
            return
        self._next_path_check = self.wall() + _CHECK_PATH_EVERY_S
        try:
            st = os.stat(self.path)
        except OSError:
            self._lost("the device node was removed")
            return
        if (st.st_dev, st.st_rdev) != self._device:
            self._lost("the path now names another device")

    # ------------------------------------------------------------------ bytes
    def read(self) -> tuple[bytes, str] | None:
        fd = self._fd
        if fd is None:
            return None
        return self._read_chunk(lambda: os.read(fd, _READ_BYTES), self.path)


def raw_attributes(attrs: list, baud: int) -> list:
    """termios attributes (tcgetattr's list) set to raw 8N1 at `baud`, no flow
    control, modem control lines ignored: what cfmakeraw gives, plus the speed."""
    iflag, oflag, cflag, lflag, _, _, cc = attrs
    iflag &= ~(termios.IGNBRK | termios.BRKINT | termios.PARMRK | termios.ISTRIP | termios.INLCR
               | termios.IGNCR | termios.ICRNL | termios.IXON | termios.IXOFF | termios.IXANY)
    oflag &= ~termios.OPOST
    lflag &= ~(termios.ECHO | termios.ECHONL | termios.ICANON | termios.ISIG | termios.IEXTEN)
    cflag &= ~(termios.CSIZE | termios.PARENB | termios.CSTOPB | termios.CRTSCTS)
    cflag |= termios.CS8 | termios.CREAD | termios.CLOCAL
    cc = list(cc)
    cc[termios.VMIN] = 1
    cc[termios.VTIME] = 0
    speed = getattr(termios, f"B{baud}")
    return [iflag, oflag, cflag, lflag, speed, speed, cc]
