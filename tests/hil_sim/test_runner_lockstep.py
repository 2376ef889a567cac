"""The lockstep runner steps each boat as soon as it may (hil_sim/lockstep.py,
_lockstep_control_step). Stepping boats one after another through a control
step must give exactly what stepping them all together gives: nothing in the
water couples boats inside a step."""
from __future__ import annotations

import math

from hil_sim.runner import SimRunner
from hil_sim.scenario import load_scenario


class _BoatsTogether(SimRunner):
    """The reference: every boat's substep before any boat's next one."""

    @property
    def _boats_step_apart(self) -> bool:
        return False


def _drift(runner_class, port_base: int, duration_s: float = 6.0):
    # No boat processes: the boats are never attached, so lockstep does not wait
    # and the hulls drift in the scenario's gusty wind, waves and current.
    scenario = load_scenario("raft-2x3", seed=3)
    runner = runner_class(scenario, speed_factor=None, port_base=port_base)
    try:
        apart = runner._boats_step_apart
        runner.run(duration_s=duration_s)
        return apart, runner.sim_time_s, [b.truth for b in runner.boats]
    finally:
        runner.close()


def test_boats_stepped_one_after_another_end_exactly_where_stepping_together_puts_them():
    apart, t_apart, truths_apart = _drift(SimRunner, port_base=27650)
    together, t_together, truths_together = _drift(_BoatsTogether, port_base=27750)
    assert apart and not together
    assert t_apart == t_together
    start = load_scenario("raft-2x3", seed=3).boats
    for spec, a, b in zip(start, truths_apart, truths_together):
        assert a == b                      # every field, bit for bit
        # and the water did move them, so the comparison means something
        assert math.hypot(a.north_m - spec.start.north_m, a.east_m - spec.start.east_m) > 0.05


def test_boats_step_together_where_one_instant_must_see_them_all():
    scenario = load_scenario("raft-2x3", seed=3)
    runner = SimRunner(scenario, speed_factor=None, port_base=27850)
    try:
        assert runner._boats_step_apart
        runner.relative_sensor.config = type(runner.relative_sensor.config)(latency_s=0.0)
        assert not runner._boats_step_apart          # records with no latency
    finally:
        runner.close()
    paced = SimRunner(scenario, speed_factor=5.0, port_base=27950)
    try:
        assert not paced._boats_step_apart            # not lockstep: nothing to wait for
    finally:
        paced.close()


def test_swarm_runs_boat_processes_as_batch_so_their_wakeups_do_not_preempt_the_simulator():
    import os
    import subprocess
    import sys

    import pytest

    from hil_sim.swarm import _yield_to_simulator
    if not hasattr(os, "sched_getscheduler"):
        pytest.skip("no POSIX scheduling policies here")
    child = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(30)"])
    try:
        _yield_to_simulator(child.pid)
        assert os.sched_getscheduler(child.pid) == os.SCHED_BATCH
    finally:
        child.kill()
        child.wait()
    _yield_to_simulator(child.pid)         # a boat that already exited: no error
