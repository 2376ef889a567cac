"""A camera frame's capture time on the autopilot clock.

A camera read returns at a time of this computer's monotonic clock; what the
estimator and controllers need is the autopilot's time_boot_ms at that instant.
Every time-stamped autopilot message gives one sample: it was stamped at
`autopilot_ms` and arrived at `arrival_ms` (monotonic), so

    arrival_ms - autopilot_ms = offset + delay,   delay >= 0

where `offset` is what we want (monotonic minus autopilot) and `delay` is the
time from stamping to our read (the autopilot's send queue, the serial link or
network, the kernel, our event loop). The least-delayed sample of a window is
the tightest bound on the offset, and is off by only that sample's delay: the
minimum over the last `window_s` is the estimate. A window, not all time: the
two crystals drift (tens of ppm, a few ms per minute), and an autopilot reboot
restarts its clock (reset()).

`spread_ms` (median minus minimum of the window) says how much the delays vary:
the estimate's error is below the smallest delay, and a large spread means a
busy link. Pure: the caller hands in both times.
"""
from __future__ import annotations

from collections import deque
from statistics import median


class CaptureClock:
    def __init__(self, window_s: float = 10.0):
        self.window_ms = window_s * 1000.0
        self._samples: deque[tuple[float, float]] = deque()   # arrival_ms, arrival - autopilot
        self._minima: deque[tuple[float, float]] = deque()    # monotone queue of the window's minimum
        self.samples = 0

    def reset(self) -> None:
        self._samples.clear()
        self._minima.clear()

    def observe(self, arrival_ms: float, autopilot_ms: float) -> None:
        d = arrival_ms - autopilot_ms
        self.samples += 1
        self._samples.append((arrival_ms, d))
        while self._minima and self._minima[-1][1] >= d:
            self._minima.pop()
        self._minima.append((arrival_ms, d))
        cutoff = arrival_ms - self.window_ms
        while self._samples and self._samples[0][0] < cutoff:
            self._samples.popleft()
        while self._minima and self._minima[0][0] < cutoff:
            self._minima.popleft()

    @property
    def offset_ms(self) -> float | None:
        """Monotonic minus autopilot time (ms); None before the first sample."""
        return self._minima[0][1] if self._minima else None

    @property
    def spread_ms(self) -> float | None:
        if not self._samples:
            return None
        return median(d for _, d in self._samples) - self._minima[0][1]

    def autopilot_ms(self, monotonic_ms: float) -> int | None:
        """The autopilot time at a monotonic instant (None: no estimate yet)."""
        offset = self.offset_ms
        return None if offset is None else int(round(monotonic_ms - offset))
