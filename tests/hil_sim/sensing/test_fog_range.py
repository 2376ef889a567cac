"""The sensor model's reach in fog against the camera path's measured edges, and
the renderer's fog that those edges were measured on."""
import math

import numpy as np
import pytest

from hil_sim.camera.renderer import CameraEffects, fogged
from hil_sim.camera.scene import Appearance
from hil_sim.sensing.fog import fog_detection_range_m


@pytest.mark.parametrize("visibility_m,edge_m", [(10, 4.6), (20, 7.0), (40, 11.8), (80, 20.5)])
def test_the_reach_meets_the_measured_detection_edges(visibility_m, edge_m):
    assert fog_detection_range_m(visibility_m) == pytest.approx(edge_m, abs=0.6)


def test_the_reach_grows_with_the_visibility():
    reaches = [fog_detection_range_m(v) for v in (3, 5, 10, 20, 50, 100)]
    assert reaches == sorted(reaches) and reaches[0] > 0


def test_fog_takes_contrast_with_distance_and_clear_air_none():
    fog = CameraEffects(fog_visibility_m=10.0)
    assert CameraEffects().fog_transmission(100.0) == 1.0
    assert fog.fog_transmission(10.0) == pytest.approx(0.02, abs=1e-3)
    near, far = (fogged(Appearance(), fog.fog_transmission(d), fog.fog_gray) for d in (2.0, 8.0))
    assert near.tag_white - near.tag_black > far.tag_white - far.tag_black > 0
    with pytest.raises(ValueError, match="fog_visibility_m"):
        CameraEffects(fog_visibility_m=0.0)


def test_a_rendered_neighbour_loses_its_tags_past_the_reach():
    from tools.sensing_calibration import measure_cell
    fog = CameraEffects(fog_visibility_m=20.0)
    assert measure_cell(4.0, 0.0, 3, seed=1, effects=fog)["detection_rate"] == 1.0
    assert measure_cell(10.0, 0.0, 3, seed=2, effects=fog)["detection_rate"] == 0.0
    assert measure_cell(10.0, 0.0, 3, seed=2)["detection_rate"] == 1.0
