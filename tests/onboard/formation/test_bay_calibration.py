"""The bay's calibration (tools/calibrate_bay.py) and what the formation
scenarios carry: measured again here, so a change to the hull or the autopilot's
motor output that makes the scenarios' map stale fails this test. And the surge
model (onboard/control/speed.py) checked against the simulator's hull, driven
through that map: the speed the boat believes it has is the speed it has."""
from __future__ import annotations

import functools

import pytest

from hil_sim.autopilot.params import ParamTable, default_params_path
from hil_sim.physics.hull import load_boat_model
from hil_sim.physics.vessel import Vessel
from hil_sim.scenario import load_scenario
from onboard.control.speed import SurgeModel, interpolate_feedforward

from tools.calibrate_bay import DT_S, calibrate, thruster_commands

FORMATION_SCENARIOS = ("raft-2x3", "x-5", "grid-3x3", "grid-5x5")


@functools.lru_cache(maxsize=None)
def _calibration():
    return calibrate("bay")


def _carried(name):
    config = load_scenario(name).boats[0].boat_config
    control = config["mission"]["formation"]["control"]
    return (config["control"]["speed"], control["surge_drag_linear_per_s"],
            control["surge_drag_quadratic_per_m"], control["thrust_lag_s"])


@pytest.mark.parametrize("name", FORMATION_SCENARIOS)
def test_formation_scenarios_carry_the_measured_calibration(name):
    cal = _calibration()
    speed, c1, c2, lag = _carried(name)
    assert speed["throttle_min"] == -1.0               # the map's reverse half is usable
    carried = speed["feedforward"]
    assert [t for _, t in carried] == [t for _, t in cal["feedforward"]]
    for (v, t), (v_cal, _) in zip(carried, cal["feedforward"]):
        assert v == pytest.approx(v_cal, abs=0.005), f"throttle {t}: map says {v}, the bay makes {v_cal}"
    assert c1 == pytest.approx(cal["surge_drag_linear_per_s"], rel=0.02)
    assert c2 == pytest.approx(cal["surge_drag_quadratic_per_m"], rel=0.02)
    assert lag == pytest.approx(cal["thrust_lag_s"], abs=0.01)


def test_the_coast_down_finds_the_hulls_drag():
    hull = load_boat_model("bay").hull
    mass = hull.mass_kg - hull.X_udot
    cal = _calibration()
    assert cal["surge_drag_linear_per_s"] == pytest.approx(-hull.X_u / mass, rel=0.02)
    assert cal["surge_drag_quadratic_per_m"] == pytest.approx(-hull.X_uu / mass, rel=0.02)


def test_steady_runs_are_monotonic_and_reach_the_top_speed():
    points = _calibration()["feedforward"]
    speeds = [v for v, _ in points]
    assert speeds == sorted(speeds) and len(set(speeds)) == len(speeds)
    assert points[-1] == [pytest.approx(2.5, abs=0.01), 1.0]     # bay.yaml's assumed top speed
    assert points[0][0] < -2.0                                   # astern: weaker thrust, slower


def test_the_surge_model_tracks_the_hull_it_was_calibrated_on():
    """Targets of a formation's life (start, cruise, brake hard, back slowly, stop),
    the model's demand through the map to the hull: its estimate stays within a few
    cm/s of the hull's real speed, and it stops the hull far sooner than drag would."""
    model = load_boat_model("bay")
    params = ParamTable()
    params.load_file(default_params_path())
    speed_cfg, c1, c2, lag = _carried("raft-2x3")
    feedforward = tuple(tuple(p) for p in speed_cfg["feedforward"])
    surge = SurgeModel(c1, c2, 0.5, 1.5, lag)
    vessel = Vessel(model)
    profile = [(0.8, 15.0), (0.2, 10.0), (0.0, 5.0), (-0.25, 8.0), (0.0, 6.0)]
    errors, t = [], 0.0
    stopped_after = None
    for target, duration in profile:
        start = t
        for _ in range(int(round(duration / 0.1))):
            demand = surge.demand(target, 0.1)
            commands = thruster_commands(model, interpolate_feedforward(feedforward, demand), params)
            for _ in range(int(round(0.1 / DT_S))):
                vessel.step(DT_S, commands, None, t)
                t += DT_S
            surge.advance(demand, 0.1)
            errors.append(abs(surge.speed_mps - vessel.surge_mps))
            if target == 0.0 and stopped_after is None and start > 20 and abs(vessel.surge_mps) < 0.02:
                stopped_after = t - start
    assert max(errors) < 0.06 and sum(errors) / len(errors) < 0.02
    coast = Vessel(model, surge_mps=0.2)
    coasting = 0.0
    while coast.surge_mps >= 0.02:
        coast.step(DT_S, [0.0, 0.0], None, coasting)
        coasting += DT_S
    assert coasting > 9.0                                         # drag alone: ~10 s from 0.2 m/s
    assert stopped_after is not None and stopped_after < coasting / 2.5
