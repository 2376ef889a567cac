"""Mirror unfolding: the verdict from one boat's view, the slide, and a squeezed
mirrored raft that the slide untangles."""
import cmath
import math

import numpy as np
import pytest

from kinematic_sim import simulate
from onboard.formation.mirror import mirror_fit, mirror_shear
from onboard.formation.params import ControlParams, agent_gains, params_for_shape

from .views import body_view, seen

PARAMS = ControlParams()


def _views(design, world, headings):
    return {b: body_view(design.shape, b, world, headings[k]) for k, b in enumerate(design.shape.ids)}


def _world_velocity(v_body, heading):
    """Body (x fwd, y stbd) -> world east + i north for a bow at heading (from north, clockwise)."""
    north = v_body[0] * math.cos(heading) - v_body[1] * math.sin(heading)
    east = v_body[0] * math.sin(heading) + v_body[1] * math.cos(heading)
    return complex(east, north)


def test_a_mirrored_raft_slides_its_rows_apart_along_the_mirrored_x_axis(design_for):
    design = design_for("raft-2x3")
    shape = design.shape
    rotation, scale = cmath.exp(0.7j), 0.5                      # squeezed, turned, mirrored
    world = scale * rotation * np.conj(shape.positions_m) + (10 + 4j)
    headings = [0.3, -1.2, 2.0, 2.9, -0.4, 1.1]
    views = _views(design, world, headings)
    slides = {}
    for k, b in enumerate(shape.ids):
        gains = agent_gains(design, b)
        row_view = seen({j: xy for j, xy in views[b].items() if j in gains.gains})
        direct_m, mirrored_m, _ = mirror_fit(gains, row_view)
        assert mirrored_m < 1e-9 < direct_m
        slides[b] = _world_velocity(mirror_shear(gains, row_view, PARAMS), headings[k])
        assert abs(slides[b]) == pytest.approx(PARAMS.mirror_shear_mps)
        # along the image of the shape's x axis
        assert abs((slides[b] / rotation).imag) == pytest.approx(0.0, abs=1e-9)
    top, bottom = [slides[b] for b in (1, 2, 3)], [slides[b] for b in (4, 5, 6)]
    assert all(v == pytest.approx(top[0]) for v in top)
    assert all(v == pytest.approx(-top[0]) for v in bottom)


def test_no_slide_for_the_shape_itself_few_neighbours_or_a_shape_without_the_switch(design_for):
    design = design_for("raft-2x3")
    world = 0.5 * cmath.exp(0.7j) * design.shape.positions_m
    views = _views(design, world, [0.0] * 6)
    gains = agent_gains(design, 1)
    assert mirror_shear(gains, seen(views[1]), PARAMS) == (0.0, 0.0)          # not mirrored
    mirrored = _views(design, np.conj(design.shape.positions_m), [0.0] * 6)
    two = {j: mirrored[1][j] for j in list(gains.gains)[:2]}
    assert mirror_fit(gains, seen(two)) is None                                 # both fit exactly
    assert mirror_shear(gains, seen(two), PARAMS) == (0.0, 0.0)
    assert mirror_shear(gains, seen(mirrored[1]), ControlParams(mirror_shear_mps=0.0)) == (0.0, 0.0)
    assert mirror_shear(gains, seen(mirrored[1]), PARAMS) != (0.0, 0.0)
    grid = design_for("grid-3x3")
    assert all(agent_gains(grid, b).mirror_side == 0.0 for b in grid.shape.ids)


# raft-2x3 seed 137 on the full simulator at 300 s (north, east m about the centroid;
# headings): formed mirrored, rows 1.8 m apart, every boat deflected or blocked.
SQUEEZED_MIRROR_NE = [[0.16, -3.1], [-0.64, -0.33], [-1.87, 2.12], [1.8, -2.31], [0.77, 0.47], [-0.21, 3.15]]
SQUEEZED_HEADINGS = [2.875, 1.64, -1.762, -1.942, -1.123, 0.716]


def test_the_slide_untangles_a_squeezed_mirrored_raft_that_the_law_alone_holds(design_for):
    design = design_for("raft-2x3")
    params = params_for_shape(design.shape)
    start = (np.array(SQUEEZED_MIRROR_NE), np.array(SQUEEZED_HEADINGS))
    unfolded = simulate(design, params, *start, 60.0, hull_radius_m=0.6)
    assert unfolded.e_f_m[-1] < 0.1 and unfolded.collisions == 0 and unfolded.min_separation_m > 0.1
    held = simulate(design, params_for_shape(design.shape, mirror_shear_mps=0.0), *start, 60.0,
                    hull_radius_m=0.6)
    assert held.e_f_m[-1] > 2.5
