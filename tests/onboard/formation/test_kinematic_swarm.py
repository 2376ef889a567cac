"""The formation core closed around a kinematic swarm (tests/harness/kinematic_sim.py):
convergence from random starts, invariance to each boat's heading reference and to the
world frame, collision avoidance, missing neighbours."""
import numpy as np
import pytest

from onboard.formation.params import params_for_shape
from onboard.formation.metrics import convergence_time_s

from kinematic_sim import random_start, simulate

TOLERANCE_M = 0.1
HULL_RADIUS_M = 0.6          # hil_sim/boats/bay.yaml: 1.2 m long -> circumscribed circle


def run(design, seed, duration_s=240.0, box_m=40.0, **kwargs):
    rng = np.random.default_rng(seed)
    p0, h0 = random_start(design.shape.n, rng, box_m=box_m)
    kwargs.setdefault("stop_after_converged_s", 5.0)
    return simulate(design, params_for_shape(design.shape), p0, h0, duration_s,
                    hull_radius_m=HULL_RADIUS_M, **kwargs)


def assert_converged(result):
    e_t = convergence_time_s(result.times_s, result.e_f_m, TOLERANCE_M)
    assert e_t is not None, f"no convergence: final e_f {result.e_f_m[-1]:.3f} m {result.modes}"
    assert result.e_f_m[-1] < TOLERANCE_M
    assert result.collisions == 0 and result.min_separation_m > 0
    return e_t


@pytest.mark.parametrize("name", ["raft-2x3", "x-5"])
@pytest.mark.parametrize("seed", range(5))
def test_converges_from_random_starts_without_collision(design_for, name, seed):
    assert_converged(run(design_for(name), seed))


def test_heading_reference_offsets_change_nothing(design_for):
    """Each boat's compass reads off by a random angle: the controller never uses it
    (commands are relative to the current heading), so the run is the same."""
    design = design_for("raft-2x3")
    rng = np.random.default_rng(11)
    p0, h0 = random_start(6, rng)
    params = params_for_shape(design.shape)
    plain = simulate(design, params, p0, h0, 60.0)
    biased = simulate(design, params, p0, h0, 60.0,
                      heading_bias_rad=rng.uniform(-np.pi, np.pi, 6))
    assert np.allclose(plain.positions_ne, biased.positions_ne, atol=1e-9)


def test_each_boat_may_use_its_own_frame(design_for):
    """Holonomic boats, each measuring and commanding in a frame rotated by its own
    random angle: the world trajectories are those of boats sharing one frame."""
    design = design_for("x-5")
    rng = np.random.default_rng(5)
    p0, _ = random_start(5, rng)
    params = params_for_shape(design.shape)
    shared = simulate(design, params, p0, np.zeros(5), 60.0, holonomic=True)
    own = simulate(design, params, p0, rng.uniform(-np.pi, np.pi, 5), 60.0, holonomic=True)
    assert np.allclose(shared.positions_ne, own.positions_ne, atol=1e-6)
    assert own.e_f_m[-1] < TOLERANCE_M


def test_world_frame_shift_and_turn_maps_the_run(design_for):
    """Translate and rotate the world (and so every heading): the run is the same run
    seen from elsewhere."""
    design = design_for("raft-2x3")
    rng = np.random.default_rng(2)
    p0, h0 = random_start(6, rng)
    params = params_for_shape(design.shape)
    beta, shift = 0.9, (1000.0, -250.0)             # plane rotation (ccw), NE offset

    def move(ne):
        c = (ne[..., 1] + 1j * ne[..., 0]) * np.exp(1j * beta)
        return np.stack([c.imag + shift[0], c.real + shift[1]], axis=-1)

    base = simulate(design, params, p0, h0, 60.0)
    moved = simulate(design, params, move(p0), h0 - beta, 60.0)   # heading is clockwise
    assert np.allclose(move(base.positions_ne), moved.positions_ne, atol=1e-6)
    assert np.allclose(base.e_f_m, moved.e_f_m, atol=1e-6)


def test_dropouts_and_range_limit_do_not_crash_and_still_converge(design_for):
    """30 % of sightings lost at random and a 25 m camera range: converged, no contact."""
    design = design_for("raft-2x3")
    hidden = np.random.default_rng(99).random((4000, 6, 6)) < 0.3
    result = run(design, 1, duration_s=300.0, sensor_range_m=25.0,
                 drop=lambda k, i, j: bool(hidden[k % 4000, i, j]))
    assert_converged(result)


def test_a_straggler_that_sees_only_a_stranger_joins(design_for):
    """x-5 with a 20 m camera range: corner 1 starts out of range of its neighbours
    (2, 3, 4) but sees corner 5, heads for it, and the swarm forms."""
    design = design_for("x-5")
    p0 = np.array([(3.0, -21.0), (3.0, 3.0), (0.0, 0.0), (-3.0, 3.0), (3.0, -3.0)])
    result = simulate(design, params_for_shape(design.shape), p0, np.zeros(5), 200.0,
                      sensor_range_m=20.0, hull_radius_m=HULL_RADIUS_M,
                      stop_after_converged_s=5.0)
    assert result.modes.get("join", 0) > 0
    assert_converged(result)


def test_rebalancing_keeps_the_shape_an_equilibrium_under_dropouts(design_for):
    design = design_for("x-5")
    hidden = np.random.default_rng(7).random((4000, 5, 5)) < 0.3

    def settled_error(**overrides):
        rng = np.random.default_rng(1)
        p0, h0 = random_start(5, rng)
        params = params_for_shape(design.shape, **overrides)
        result = simulate(design, params, p0, h0, 120.0, hull_radius_m=HULL_RADIUS_M,
                          drop=lambda k, i, j: bool(hidden[k % 4000, i, j]))
        assert result.collisions == 0
        return float(np.median(result.e_f_m[-300:]))

    assert settled_error() < 0.03
    assert settled_error(rebalance_missing=False) > 0.08


def test_a_boat_that_sees_nobody_holds(design_for):
    design = design_for("x-5")
    result = run(design, 0, duration_s=5.0, drop=lambda k, i, j: i == 0,
                 stop_after_converged_s=None)
    assert np.allclose(result.positions_ne[:, 0], result.positions_ne[0, 0])
    assert result.modes.get("no_neighbours", 0) == len(result.times_s) - 1


@pytest.mark.slow
@pytest.mark.parametrize("name", ["raft-2x3", "x-5"])
def test_twenty_seeds_each(design_for, name):
    """The convergence bar the full simulator is held to: 20 seeds, every one converged."""
    times = [assert_converged(run(design_for(name), seed)) for seed in range(20)]
    assert max(times) < 120.0


@pytest.mark.slow
@pytest.mark.parametrize("name, seeds", [("grid-3x3", 10), ("grid-5x5", 10)])
def test_grids_converge(design_for, name, seeds):
    design = design_for(name)
    box = 40.0 * np.sqrt(design.shape.n / 6)                 # the same room per boat
    for seed in range(seeds):
        assert_converged(run(design, seed, duration_s=400.0, box_m=box))
