"""The boat's own install: with matplotlib, cvxpy and clarabel unimportable (what
`pip install .` leaves out), the boat process ticks against the emulator,
`scarab --help` works, and a command that needs an extra says so in one line."""
from __future__ import annotations

import os
import subprocess
import sys

import pytest

from boat_harness import REPO, Proc, free_udp_port, read_log, write_config

pytestmark = pytest.mark.timeout(120)

BLOCKED = ("matplotlib", "cvxpy", "clarabel")
BLOCKER = f'''
import sys

class _Blocked:
    """Refuses the modules only the extras install, as if they were absent."""
    def find_spec(self, name, path=None, target=None):
        if name.partition(".")[0] in {BLOCKED!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
        return None

sys.meta_path.insert(0, _Blocked())
'''


@pytest.fixture
def without_extras(tmp_path) -> dict[str, str]:
    """An environment in which Python cannot import the extras' modules."""
    shim = tmp_path / "shim"
    shim.mkdir()
    (shim / "sitecustomize.py").write_text(BLOCKER)
    path = [str(shim), str(REPO), os.environ.get("PYTHONPATH", "")]
    return dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, path)), PYTHONUNBUFFERED="1")


def _scarab(env: dict[str, str], *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "onboard.cli", *args], capture_output=True, text=True,
                          cwd=REPO, env=env, timeout=60)


def test_the_extras_are_really_unimportable(without_extras):
    for module in BLOCKED:
        done = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True,
                              text=True, env=without_extras, timeout=30)
        assert done.returncode != 0 and "ModuleNotFoundError" in done.stderr, module


def test_help_works_without_the_extras(without_extras):
    top = _scarab(without_extras, "--help")
    assert top.returncode == 0 and not top.stderr, top.stderr
    for name in ("boat", "formation", "sim", "swarm", "bench"):
        assert f"    {name}" in top.stdout
    design = _scarab(without_extras, "formation", "design", "--help")
    assert design.returncode == 0 and "shape" in design.stdout, design.stderr


def test_formation_design_says_it_needs_the_design_extra(without_extras, tmp_path):
    done = _scarab(without_extras, "formation", "design", "raft-2x3", "--out", str(tmp_path / "g.json"))
    assert done.returncode == 2
    assert done.stderr.strip() == "scarab formation design: needs the [design] extra: pip install 'scarab[design]'"
    assert not (tmp_path / "g.json").exists()


def test_swarm_says_it_needs_the_sim_extra_before_it_starts(without_extras, tmp_path):
    out = tmp_path / "run"
    done = _scarab(without_extras, "swarm", "line", "--out", str(out), "--port-base", str(free_udp_port()))
    assert done.returncode == 2
    assert done.stderr.strip() == "scarab swarm: needs the [sim] extra: pip install 'scarab[sim]'"
    assert not (out / "sim.jsonl").exists()


def test_a_formation_swarm_says_it_needs_the_design_extra(without_extras, tmp_path):
    done = _scarab(without_extras, "swarm", "raft-2x3", "--out", str(tmp_path / "run"), "--no-plots",
                   "--port-base", str(free_udp_port()))
    assert done.returncode == 2
    assert done.stderr.strip() == "scarab swarm: needs the [design] extra: pip install 'scarab[design]'"


def test_the_boat_ticks_against_the_emulator_without_the_extras(without_extras, tmp_path, monkeypatch):
    port = free_udp_port()
    sim = Proc([sys.executable, "-m", "onboard.cli", "sim", "line", "--wait-for-boats", "--quiet",
                "--speed", "max", "--duration", "20", "--port-base", str(port)])
    monkeypatch.setenv("PYTHONPATH", without_extras["PYTHONPATH"])
    boat = Proc([sys.executable, "-m", "onboard.cli", "boat", "--config", str(write_config(tmp_path, port))])
    try:
        sim.p.wait(timeout=90)
    finally:
        rc = boat.stop()
        sim.stop()
    assert sim.p.returncode == 0, sim.stderr
    assert rc == 0 and "Traceback" not in boat.stderr, boat.stderr
    ticks = [r for r in read_log(tmp_path / "boat.jsonl") if r["type"] == "tick"]
    assert any(r["in_control"] and r["armed"] for r in ticks)
    assert len(ticks) >= 150 and ticks[-1]["t_s"] >= 19.0
