"""What the swarm's cameras still find of a neighbour's tags through sensor noise,
in low light, in sun glare and through a dirty lens: the `sensor` fidelity's
counterpart of the renderer's degradations (hil_sim/camera/renderer.py,
hil_sim/camera/lens.py), calibrated against the camera path with
tools/sensing_calibration.py --edges noise|light|glare|dirt (docs/faults.md has
the tables).

Noise and low light take the same thing, the tag's contrast against the noise:
they shorten the range at which the detector finds the tags, and when heavy they
make it miss tags at every range (the quads' edges break up), so their model is a
reach and the share of frames a tag within it is found in. Glare blinds the part
of the view near the sun, where the veil the renderer lays over a tag passes the
level that the detector loses it under (one number fits every intensity measured).
Smudges hide what lies behind them, which for a camera fixed on the hull is a
fixed set of bearings. Which frames a tag is missed in is drawn from the
sighting itself (`draw`), so the filter needs no random stream of its own and a
lockstep run repeats.
"""
from __future__ import annotations

import math
import zlib

from hil_sim.camera.conditions import GLARE_CORE_DEG

# the glare intensities calibrated; a stronger veil is not measured
GLARE_INTENSITY_MAX = 10.0

# Measured with a bay straight ahead of the forward camera: (the degradation's
# value, how far the tags are found: where detection falls below one half, m, the
# share of frames they are found in nearer than that). Milder than the first
# entry nothing is lost that daylight keeps (its own edge is ~25 m).
# sensor_noise: read noise sd, grey levels
NOISE_SIGHT = ((10.0, 25.0, 1.0), (20.0, 23.0, 1.0), (30.0, 21.0, 1.0), (40.0, 17.0, 1.0), (45.0, 16.5, 0.85),
               (50.0, 15.0, 0.79), (55.0, 7.0, 0.62), (60.0, 6.0, 0.43), (70.0, 0.0, 0.0))
# low_light: fraction of daylight (in decreasing light, the way it degrades)
LIGHT_SIGHT = ((0.1, 23.66, 1.0), (0.06, 22.34, 1.0), (0.04, 14.25, 0.9), (0.03, 0.0, 0.0))
# glare: the veil (units of full scale) over a tag that the detector loses it under
GLARE_VEIL_LOST = 0.88
# dirty_lens: (lens coverage, detection rate over smudge layouts and places in view)
DIRT_DETECTION = ((0.0, 1.0), (0.1, 0.9), (0.25, 0.8), (0.5, 0.43), (0.75, 0.3), (0.9, 0.07), (1.0, 0.0))
# a smudge 5-14 % of a 90 deg camera's width hides 4.5-12.6 deg of bearings
SMUDGE_BIN_DEG = 5.0


def _interpolate(points: tuple[tuple[float, float], ...], x: float) -> float:
    """Piecewise linear through (x, y) points in increasing x, flat beyond the ends."""
    if x <= points[0][0]:
        return points[0][1]
    for (x0, y0), (x1, y1) in zip(points, points[1:]):
        if x <= x1:
            return y0 + (x - x0) / (x1 - x0) * (y1 - y0)
    return points[-1][1]


def _sight(table: tuple[tuple[float, float, float], ...], value: float, worse: float) -> tuple[float, float]:
    """(reach m, share found within it) at `value` of a table whose entries get worse
    in the direction of `worse` (+1: larger values, -1: smaller)."""
    rows = tuple(sorted(table, key=lambda row: worse * row[0]))
    if worse * value < worse * rows[0][0]:
        return math.inf, 1.0
    x = worse * value
    reach = _interpolate(tuple((worse * r[0], r[1]) for r in rows), x)
    found = _interpolate(tuple((worse * r[0], r[2]) for r in rows), x)
    return reach, found


def noise_sight(sigma_dn: float) -> tuple[float, float]:
    """(reach m, share found within it) with read noise of this sd (inf: no cut)."""
    return _sight(NOISE_SIGHT, sigma_dn, +1.0)


def light_sight(light_level: float) -> tuple[float, float]:
    """(reach m, share found within it) in this fraction of daylight (inf: no cut)."""
    return _sight(LIGHT_SIGHT, light_level, -1.0)


def draw(*keys: object) -> float:
    """A uniform number in [0, 1) fixed by its keys: the same sighting gets the same
    draw in every run, whatever else the run drew."""
    return zlib.crc32(":".join(map(str, keys)).encode()) / 2.0 ** 32


def glare_veil(intensity: float, off_sun_azimuth_rad: float, sun_elevation_rad: float) -> float:
    """The veil (units of full scale) over a tag on the horizon whose azimuth is
    off_sun_azimuth_rad from the sun's, as the renderer lays it, the camera that sees
    it facing it (the sun's incidence on its lens taken as the tag's angle from the sun)."""
    cos_theta = math.cos(sun_elevation_rad) * math.cos(off_sun_azimuth_rad)
    if cos_theta <= 0.0:
        return 0.0
    theta_deg = math.degrees(math.acos(min(1.0, cos_theta)))
    return intensity * cos_theta * GLARE_CORE_DEG ** 2 / (theta_deg ** 2 + GLARE_CORE_DEG ** 2)


def glare_blinds(intensity: float, off_sun_azimuth_rad: float, sun_elevation_rad: float) -> bool:
    """Whether the glare hides a tag that far off the sun."""
    return glare_veil(intensity, off_sun_azimuth_rad, sun_elevation_rad) >= GLARE_VEIL_LOST


def smudge_hides(coverage: float, boat_id: int, bearing_rad: float) -> bool:
    """Whether a smudge on this boat's lenses lies over this body-frame bearing: each
    SMUDGE_BIN_DEG of bearings is hidden or not, fixed for the boat (the dirt does not
    move on the lens), with the calibrated chance of missing a tag at this coverage."""
    p_hidden = 1.0 - _interpolate(DIRT_DETECTION, coverage)
    bin_index = int(math.floor(math.degrees(bearing_rad) % 360.0 / SMUDGE_BIN_DEG))
    return draw("smudge", boat_id, bin_index) < p_hidden
