import pytest

from onboard.formation.params import ControlParams, agent_gains, params_for_shape
from onboard.formation.shapes import load_shape


def test_params_are_checked():
    with pytest.raises(ValueError, match="gain_per_s must be > 0"):
        ControlParams(gain_per_s=0)
    with pytest.raises(ValueError, match="detect_radius_m must exceed"):
        ControlParams(avoid_radius_m=2.0, detect_radius_m=1.0)
    with pytest.raises(ValueError, match="below half the nearest desired distance"):
        params_for_shape(load_shape("raft-2x3"), avoid_radius_m=1.5, detect_radius_m=2.0)
    loose = params_for_shape(load_shape("grid-5x5"))
    assert loose.loose_scale == 1.5 and params_for_shape(load_shape("x-5")).loose_scale == 1.0


def test_overrides_come_after_the_shapes_loose_start():
    params = params_for_shape(load_shape("grid-5x5"), loose_hold_s=5.0, max_speed_mps=1.0)
    assert params.loose_scale == 1.5 and params.loose_hold_s == 5.0 and params.max_speed_mps == 1.0
    with pytest.raises(TypeError):
        params_for_shape(load_shape("x-5"), no_such_field=1.0)


def test_agent_gains_is_the_boats_row_with_its_desired_distances_and_offsets(design_for):
    design = design_for("raft-2x3")
    shape = design.shape
    gains = agent_gains(design, 2)
    assert gains.boat_id == 2 and gains.gains == design.row(2)
    z2 = shape.positions_m[shape.index_of(2)]
    for j in gains.gains:
        zj = shape.positions_m[shape.index_of(j)]
        assert gains.desired_offset[j] == pytest.approx(complex(zj - z2))
        assert gains.desired_distance_m[j] == pytest.approx(abs(zj - z2))
