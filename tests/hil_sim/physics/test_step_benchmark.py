"""Step-time measurement (slow; reports, does not assert a timing)."""
from __future__ import annotations

import pytest

from tools.bench_vessel_step import microseconds_per_step


@pytest.mark.slow
@pytest.mark.parametrize("name", ["bay", "otter"])
def test_report_step_time(name, capsys):
    us = microseconds_per_step(name, steps=20000)
    with capsys.disabled():
        print(f"\n{name}: {us:.1f} us per Vessel.step with wind, gusts, 20 wave components, current")
    assert us > 0.0
