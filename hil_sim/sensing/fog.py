"""How far the swarm's cameras find a neighbour's tags in fog: the `sensor`
fidelity's counterpart of the renderer's fog (hil_sim/camera/renderer.py,
Koschmieder: a tag at d keeps t = exp(-3.912 d / V) of its contrast).

Calibrated against the camera path (tools/sensing_calibration.py --fog-visibility
V, a neighbouring bay straight ahead of the forward camera, 10 frames a range):
the detector finds the tags while t stays above a threshold that grows with the
range (a far tag has fewer pixels, so it needs more contrast):

    V m   edge m   t at the edge
    10    4.6      0.17
    20    7.0      0.25
    40    11.8     0.31
    80    20.5     0.37

t_needed(d) = FOG_T_AT_1M + FOG_T_PER_LN_M * ln(d) fits those edges within half
a metre; the detection range is where exp(-3.912 d / V) meets it.
"""
from __future__ import annotations

import math

FOG_T_AT_1M = -0.044
FOG_T_PER_LN_M = 0.137
_KOSCHMIEDER = 3.912


def fog_detection_range_m(visibility_m: float) -> float:
    """The farthest range at which the tags are still found in fog of this visibility."""
    def margin(d_m: float) -> float:
        return math.exp(-_KOSCHMIEDER * d_m / visibility_m) - (FOG_T_AT_1M + FOG_T_PER_LN_M * math.log(d_m))
    low, high = 0.5, 200.0
    if margin(high) >= 0.0:
        return high
    for _ in range(60):          # margin falls with d: bisect its zero
        mid = 0.5 * (low + high)
        if margin(mid) >= 0.0:
            low = mid
        else:
            high = mid
    return low
