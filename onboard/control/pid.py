"""What both loops share: an integrator that is clamped, and frozen while the
output is saturated in the direction the error pushes ("conditional
integration"), so a long saturation (a hard turn, a strong head current) does
not wind it up; and the clamped output it judges saturation by."""
from __future__ import annotations


def clamp(value: float, low: float, high: float) -> float:
    return low if value < low else high if value > high else value


class ClampedIntegrator:
    """Holds ki * integral(error dt), in output units, within +-limit."""

    def __init__(self, gain: float, limit: float):
        self.gain = gain
        self.limit = limit
        self.value = 0.0

    def reset(self) -> None:
        self.value = 0.0

    def update(self, error: float, dt_s: float, saturated_high: bool, saturated_low: bool) -> float:
        increment = self.gain * error * dt_s
        # Only integrate in the direction that brings the output back from its limit.
        if (increment > 0 and saturated_high) or (increment < 0 and saturated_low):
            return self.value
        self.value = clamp(self.value + increment, -self.limit, self.limit)
        return self.value


class SaturatingLoop:
    """A loop's integrator and its last output, clamped to [low, high]: the
    integrator is frozen while that output sits at the limit the error pushes to."""

    def __init__(self, ki: float, integral_limit: float):
        self.integrator = ClampedIntegrator(ki, integral_limit)
        self._last_output = 0.0

    def reset(self) -> None:
        self.integrator.reset()
        self._last_output = 0.0

    def _integrate(self, error: float, dt_s: float, low: float, high: float) -> float:
        return self.integrator.update(error, dt_s, saturated_high=self._last_output >= high,
                                      saturated_low=self._last_output <= low)

    def _output(self, raw: float, low: float, high: float) -> float:
        self._last_output = clamp(raw, low, high)
        return self._last_output
