"""Turning circle and 10/10 zig-zag for both boats: finite, sane, recorded in
docs/physics.md."""
from __future__ import annotations

import math

import pytest

from hil_sim.physics import load_boat_model
from hil_sim.physics.manoeuvres import turning_circle, zigzag


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_turning_circle_is_finite_and_sane(name):
    model = load_boat_model(name)
    tc = turning_circle(model)
    assert all(math.isfinite(v) for v in tc.values()), tc
    assert 1.0 < tc["tactical_diameter_L"] < 20.0
    assert 0.5 < tc["advance_L"] < 20.0
    assert tc["transfer_m"] > 0.0                       # starboard turn
    assert tc["steady_turn_rate_degps"] > 0.0
    assert tc["time_to_90_s"] < tc["time_to_180_s"]
    # steady circle and tactical diameter describe the same turn
    assert tc["steady_diameter_m"] == pytest.approx(tc["tactical_diameter_m"], rel=0.25)
    mirror = turning_circle(model, steering=-0.4)
    assert mirror["transfer_m"] == pytest.approx(-tc["transfer_m"], rel=1e-9)
    assert mirror["steady_turn_rate_degps"] == pytest.approx(-tc["steady_turn_rate_degps"], rel=1e-9)


@pytest.mark.parametrize("name", ["bay", "otter"])
def test_zigzag_10_10_is_finite_and_sane(name):
    model = load_boat_model(name)
    zz = zigzag(model)
    assert zz["reversals"] == 5.0
    for key in ("first_overshoot_deg", "second_overshoot_deg", "initial_turning_time_s", "period_s"):
        assert math.isfinite(zz[key]), (key, zz)
    assert 0.0 < zz["first_overshoot_deg"] < 30.0
    assert 0.0 < zz["second_overshoot_deg"] < 30.0
    assert 0.5 < zz["period_s"] < 60.0
