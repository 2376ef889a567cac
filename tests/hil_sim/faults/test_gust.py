"""A gust fault: one hull feels the scenario's wind plus the gust, and it is
pushed further downwind than in the wind alone; the line bay is pushed off its
line while the gust blows and takes the line up again after it."""
import json
import math

import pytest
from swarm_runs import run_swarm

from hil_sim.faults import FaultSchedule, fault_from_text
from hil_sim.physics import Environment, EnvironmentConfig, Vessel, load_boat_model

DT = 0.02


def _drift_west_m(gust_from_deg=None, gust_mps=0.0, seconds=30.0):
    """How far a bay with its pods stopped drifts west in a 5 m/s easterly, with a
    gust on it from 10 s to 20 s."""
    env = Environment(EnvironmentConfig(wind_speed_mps=5.0, wind_from_deg=90.0))
    schedule = FaultSchedule([fault_from_text(f"gust:1:10:20:speed_mps={gust_mps}"
                                              + ("" if gust_from_deg is None else f",direction_deg={gust_from_deg}"))]
                             if gust_mps else [])
    vessel = Vessel(load_boat_model("bay"))
    for k in range(int(seconds / DT)):
        gust = env.gust_ned(schedule.at(1, k * DT).gusts)
        vessel.step(DT, [0.0, 0.0], env, k * DT, gust_ned_mps=gust)
    return -vessel.east_m, vessel


def test_the_gust_adds_to_the_scenario_wind_on_that_hull_alone():
    env = Environment(EnvironmentConfig(wind_speed_mps=5.0, wind_from_deg=90.0))
    assert env.gust_ned(()) is None
    along = env.gust_ned(((3.0, None),))              # from the wind's own direction: east
    assert along[0] == pytest.approx(0.0, abs=1e-12) and along[1] == pytest.approx(-3.0)
    north, east = env.wind_ned(1.0, along)
    assert north == pytest.approx(0.0, abs=1e-12) and east == pytest.approx(-8.0)
    north, east = env.wind_ned(1.0, env.gust_ned(((5.0, 0.0),)))   # from the north: across
    assert (north, east) == pytest.approx((-5.0, -5.0))
    assert env.wind_ned(1.0) == pytest.approx((0.0, -5.0), abs=1e-12)


def test_the_hull_drifts_further_downwind_while_the_gust_blows():
    calm_m, _ = _drift_west_m()
    gusty_m, vessel = _drift_west_m(gust_mps=8.0)
    assert gusty_m > calm_m + 1.0
    # the gust's load is the wind's at 13 m/s: with the same drag, the drift speed
    # during the gust is well over that in the 5 m/s wind alone
    _, before = _drift_west_m(gust_mps=8.0, seconds=10.0)
    _, during = _drift_west_m(gust_mps=8.0, seconds=20.0)
    _, calm_during = _drift_west_m(seconds=20.0)
    assert (before.east_m - during.east_m) > 1.5 * (before.east_m - calm_during.east_m)
    # a gust from the north pushes it south as well
    _, across = _drift_west_m(gust_from_deg=0.0, gust_mps=8.0)
    assert across.north_m < -1.0 and abs(vessel.north_m) < 0.5


def test_the_gust_scenario_pushes_the_bay_off_and_it_takes_the_line_up_again(tmp_path):
    """`scarab swarm gust`, cut 30 s after the gust (the line is not finished by then):
    its figures say how far it was set off and when it was back."""
    metrics = run_swarm("gust", tmp_path, 21350, "--no-plots", "--duration", "90")
    assert metrics["lockstep_timeouts"] == 0
    lines = (tmp_path / "sim.jsonl").read_text().splitlines()
    steps = [json.loads(line) for line in lines if line.startswith('{"t":')]
    assert {"fault_start", "fault_end"} <= {json.loads(line).get("event") for line in lines}
    wind = {round(s["t"], 1): s["wind_ned_mps"][1] for s in steps}
    # the gusty 5 m/s easterly plus 10 m/s from the east, then without
    assert 1.0 < -wind[50.0] - 10.0 < 9.0 and 1.0 < -wind[65.0] < 9.0
    off_m = {round(s["t"], 1): abs(s["east_m"]) for s in steps}
    before = max(off_m[t] for t in off_m if 30.0 <= t < 40.0)
    (gust,) = metrics["faults"]
    assert gust["kind"] == "gust" and gust["back_within_m"] == 1.0
    # the push is the run's largest cross-track, well past what the wind alone gives
    assert metrics["push_off_max_m"] == gust["push_off_max_m"] == pytest.approx(metrics["cross_track_max_m"], abs=1e-3)
    assert metrics["push_off_max_m"] > before + 3.0
    assert 0.0 < gust["push_off_at_s"] <= 25.0
    # back within 1 m after the gust; within it for good by the cut
    assert metrics["back_within_s"] is not None and 0.0 <= metrics["back_within_s"] < 15.0
    assert metrics["time_to_recover_s"] is not None
    assert metrics["back_within_s"] <= metrics["time_to_recover_s"] < 30.0
    assert max(off_m[t] for t in off_m if 60.0 + metrics["time_to_recover_s"] <= t) <= 1.0 + 1e-6


def _raft_steps(times_s, squeeze):
    """Truth steps of the 2x3 raft in its places (3 m apart), boats 1 and 2 moved
    `squeeze(t)` metres closer together, half each."""
    from onboard.formation.shapes import load_shape
    shape = load_shape("raft-2x3")
    steps = []
    for t in times_s:
        for k, boat in enumerate(shape.ids):
            place = shape.positions_m[k]          # the shape plane: east + i north
            north, east = place.imag, place.real
            if boat in (1, 2):                     # 3 m apart east-west
                east += squeeze(t) / 2 if boat == 1 else -squeeze(t) / 2
            steps.append({"t": t, "boat": boat, "north_m": north, "east_m": east})
    return steps


def test_the_raft_gust_figures_are_the_gap_while_it_blows_and_the_shape_after():
    from hil_sim.metrics_gust import gust_formation_figures
    from hil_sim.scenario import load_scenario
    scenario = load_scenario("gust-raft")              # every boat under a gust from 20 s to 40 s
    times = [round(10.0 + 0.5 * k, 1) for k in range(81)]   # 10 s to 50 s

    def squeeze(t):
        # 1.2 m closer (a 0.6 m gap between 0.6 m hulls) at 30 s, apart again by 45 s;
        # 2.5 m closer (touching) at 12 s, before the gust
        return 2.5 if t == 12.0 else max(0.0, 1.2 - abs(t - 30.0) * 0.08)
    figures = gust_formation_figures(scenario, _raft_steps(times, squeeze))
    assert figures["gust_start_s"] == 20.0 and figures["gust_end_s"] == 40.0
    assert figures["gust_min_separation_m"] == pytest.approx(3.0 - 1.2 - 2 * 0.6, abs=1e-3)
    assert figures["gust_collisions"] == 0             # the contact at 12 s was before it
    assert figures["e_f_at_gust_end_m"] > 0.1          # still 0.4 m closer at 40 s
    back = figures["e_f_back_after_gust_s"]
    assert back is not None and 0.0 < back <= 5.0


@pytest.mark.slow
def test_the_raft_forms_through_a_gust_on_every_boat_without_contact(tmp_path):
    metrics = run_swarm("gust-raft", tmp_path, 21450, "--no-plots")
    assert metrics["converged"] and metrics["collisions"] == 0 and metrics["lockstep_timeouts"] == 0
    assert metrics["gust_collisions"] == 0 and metrics["gust_min_separation_m"] > 0.0
    assert metrics["e_f_back_after_gust_s"] is not None
