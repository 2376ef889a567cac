"""A progress line for long runs: redrawn in place on a terminal, one line every
few seconds when the output is a file or a CI log."""
from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressLine:
    def __init__(self, stream: TextIO = sys.stderr, file_interval_s: float = 5.0,
                 tty_interval_s: float = 0.25, enabled: bool = True):
        self.stream = stream
        self.enabled = enabled
        self.is_tty = stream.isatty()
        self.interval_s = tty_interval_s if self.is_tty else file_interval_s
        self._last = 0.0
        self._open_line = False

    def update(self, text: str, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if not force and now - self._last < self.interval_s:
            return
        self._last = now
        if self.is_tty:
            self.stream.write("\r\x1b[2K" + text)
            self._open_line = True
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def note(self, text: str) -> None:
        """A message that stays on screen (not overwritten by the next update)."""
        if not self.enabled:
            return
        self.finish()
        self.stream.write(text + "\n")
        self.stream.flush()

    def finish(self) -> None:
        if self._open_line:
            self.stream.write("\n")
            self.stream.flush()
            self._open_line = False
