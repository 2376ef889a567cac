"""Angles: the one wrap of the project.

Convention (docs/architecture.md, "Contracts", Frames): headings and angle differences are
in (-pi, pi]; the closed side is +pi, so 'south' has one representation.
"""
from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi


def wrap_pi(angle_rad: float) -> float:
    """Wrap a scalar angle to (-pi, pi]."""
    wrapped = math.fmod(angle_rad + math.pi, TWO_PI)
    if wrapped <= 0.0:
        wrapped += TWO_PI
    return wrapped - math.pi


def wrap_pi_array(angle_rad: np.ndarray) -> np.ndarray:
    """Wrap every angle of an array to (-pi, pi] (a modulo, not a complex
    exponential: the sensor model wraps n^3 of them at every sensing instant)."""
    return math.pi - np.mod(math.pi - np.asarray(angle_rad, dtype=float), TWO_PI)
