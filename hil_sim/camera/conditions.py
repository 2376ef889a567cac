"""What the weather, the light and the lens's state make of a camera, as the
simulator's faults set them (hil_sim/faults.py) and a camera rig renders them
(hil_sim/camera/stream.py CameraRig.set_conditions): one value for all the
degradations at once, clear by default."""
from __future__ import annotations

import math
from dataclasses import dataclass

# The glare veil's core (hil_sim/camera/lens.py): where its 1 / theta^2 fall from
# the sun rounds off; the sensor model's glare (hil_sim/sensing/degraded_sight.py)
# uses the same law.
GLARE_CORE_DEG = 10.0


@dataclass(frozen=True)
class CameraConditions:
    fog_visibility_m: float = math.inf      # Koschmieder's visibility (inf: clear air)
    noise_sigma_dn: float = 0.0             # the sensor's read noise, grey levels (0: its own)
    light_level: float = 1.0                # fraction of daylight (the gain brings it back up)
    glare_intensity: float = 0.0            # the sun's veil at the sun, units of full scale (0: none)
    sun_azimuth_deg: float = 0.0            # where the sun stands, clockwise from north
    sun_elevation_deg: float = 10.0
    dirt_coverage: float = 0.0              # fraction of the lens under smudges

    @property
    def clear(self) -> bool:
        return self == CLEAR


CLEAR = CameraConditions()
