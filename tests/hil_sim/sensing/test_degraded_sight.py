"""The sensor model's camera degradations (hil_sim/sensing/degraded_sight.py)
against the camera path they were calibrated on: a neighbour rendered with each
degradation and run through the boat's own detector."""
import math

import pytest

from hil_sim.sensing.degraded_sight import (GLARE_VEIL_LOST, glare_blinds, glare_veil, light_sight, noise_sight,
                                            smudge_hides)
from tools.sensing_calibration import degraded_effects, measure_cell


def _found(kind, value, range_m, trials=3, seed=1, **extra):
    return measure_cell(range_m, 0.0, trials, seed=seed, effects=degraded_effects(kind, value, **extra))[
        "detection_rate"]


def test_noise_shortens_the_reach_and_heavy_noise_takes_every_range():
    reach_m, found = noise_sight(40.0)
    assert 12.0 < reach_m < 22.0 and found == 1.0
    assert _found("noise", 40.0, 12.0) == 1.0 and _found("noise", 40.0, 22.0, seed=2) < 0.5
    assert noise_sight(100.0) == (0.0, 0.0) and _found("noise", 100.0, 4.0, seed=3) < 0.5
    assert noise_sight(5.0) == (math.inf, 1.0)                  # no worse than daylight's own
    reaches = [noise_sight(s)[0] for s in (10, 20, 30, 40, 50, 60, 80)]
    assert reaches == sorted(reaches, reverse=True)


def test_low_light_goes_dark_past_the_gain_and_the_model_follows():
    reach_m, _ = light_sight(0.04)
    assert 10.0 < reach_m < 21.0
    assert _found("light", 0.04, 10.0) >= 0.5 and _found("light", 0.04, 21.0, seed=2) < 0.5
    assert light_sight(0.02)[0] == 0.0 and _found("light", 0.02, 4.0, seed=3) < 0.5
    assert light_sight(0.5) == (math.inf, 1.0)


# measured blind angles from the sun (tools/sensing_calibration.py --edges glare, a
# bay 6 m ahead, the sun 10 deg up): one level of the veil fits them all
@pytest.mark.parametrize("intensity,blind_deg", [(2, 11.17), (3, 14.11), (5, 20.8), (7, 25.27), (10, 29.9)])
def test_one_veil_level_fits_every_measured_glare(intensity, blind_deg):
    def veil_at(theta_deg):
        az = math.acos(math.cos(math.radians(theta_deg)) / math.cos(math.radians(10.0)))
        return glare_veil(intensity, az, math.radians(10.0))
    assert veil_at(blind_deg) == pytest.approx(GLARE_VEIL_LOST, rel=0.12)


def test_glare_blinds_near_the_sun_on_the_camera_path_as_in_the_model():
    # intensity 5, sun 10 deg up: the model loses the bay within ~18 deg of azimuth
    assert glare_blinds(5.0, math.radians(10.0), math.radians(10.0))
    assert not glare_blinds(5.0, math.radians(30.0), math.radians(10.0))
    assert _found("glare", 5.0, 6.0, sun_azimuth_deg=10.0) == 0.0
    assert _found("glare", 5.0, 6.0, sun_azimuth_deg=30.0) == 1.0
    assert not glare_blinds(10.0, math.radians(120.0), math.radians(10.0))   # behind the lens


def test_a_smudged_lens_hides_a_share_of_bearings_as_measured():
    hidden = [smudge_hides(0.5, 3, math.radians(a)) for a in range(0, 360, 5)]
    assert sum(hidden) / len(hidden) == pytest.approx(1.0 - 0.43, abs=0.15)
    assert all(smudge_hides(1.0, 3, math.radians(a)) for a in range(0, 360, 5))
    assert _found("dirt", 1.0, 6.0) == 0.0 and _found("dirt", 0.0001, 6.0) == 1.0
