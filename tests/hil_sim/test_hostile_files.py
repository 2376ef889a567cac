"""Broken and hostile files at every command that reads one: a binary or latin-1
config, gains file, shape or scenario, an unknown boat model, an absurd physics
rate, a folder named like a scenario. Each gives exit 2 and one line naming the
file (and the key), never a traceback, and nothing starts."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
LINE = (REPO / "hil_sim" / "scenarios" / "line.yaml").read_text()
BINARY = bytes(range(256)) * 4
LATIN1 = "name: caf\xe9\nduration_s: 10\n".encode("latin-1")


def scarab(cwd: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "onboard.cli", *args], capture_output=True, text=True,
                          timeout=60, cwd=cwd)


def one_line_exit_2(proc: subprocess.CompletedProcess, *expected: str) -> str:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1, proc.stderr
    for text in expected:
        assert text in lines[0], lines[0]
    return lines[0]


@pytest.mark.parametrize("content", [BINARY, LATIN1], ids=["binary", "latin-1"])
def test_boat_config_and_gains_file_not_utf8(tmp_path, content):
    cfg = tmp_path / "boat.yaml"
    cfg.write_bytes(content)
    one_line_exit_2(scarab(tmp_path, "boat", "--config", str(cfg)), str(cfg), "not UTF-8")
    gains = tmp_path / "shape.gains.json"
    gains.write_bytes(content)
    cfg.write_text(f"boat_id: 1\nmission:\n  type: formation\n  formation:\n    gains_file: {gains}\n")
    one_line_exit_2(scarab(tmp_path, "boat", "--config", str(cfg)),
                    "mission.formation.gains_file", str(gains), "not UTF-8")
    assert not list(tmp_path.glob("*.jsonl"))


@pytest.mark.parametrize("content", [BINARY, LATIN1], ids=["binary", "latin-1"])
def test_scenario_and_shape_not_utf8(tmp_path, content):
    scenario = tmp_path / "bad.yaml"
    scenario.write_bytes(content)
    one_line_exit_2(scarab(tmp_path, "sim", str(scenario), "--duration", "1"), str(scenario), "not UTF-8")
    one_line_exit_2(scarab(tmp_path, "swarm", str(scenario), "--out", str(tmp_path / "out")),
                    str(scenario), "not UTF-8")
    assert not (tmp_path / "out").exists()
    shape = tmp_path / "shape.yaml"
    shape.write_bytes(content)
    one_line_exit_2(scarab(tmp_path, "formation", "design", str(shape)), str(shape), "not UTF-8")


def test_an_unknown_boat_model_stops_the_run_before_it_starts(tmp_path):
    scenario = tmp_path / "s.yaml"
    text = LINE.replace("model: bay", "model: catamaran", 1)
    assert text != LINE
    scenario.write_text(text)
    line = one_line_exit_2(scarab(tmp_path, "swarm", str(scenario), "--out", str(tmp_path / "out")),
                           "boats[0].model", "catamaran", "built-in boats: ")
    assert "bay" in line
    assert not (tmp_path / "out" / "metrics.json").exists()


def test_an_absurd_physics_rate_is_refused(tmp_path):
    scenario = tmp_path / "s.yaml"
    scenario.write_text(LINE.replace("physics_rate_hz: 50", "physics_rate_hz: 1.0e+9"))
    one_line_exit_2(scarab(tmp_path, "sim", str(scenario), "--duration", "1"),
                    "physics_rate_hz", "expected a number <= 1000")


def test_a_folder_named_like_a_scenario_is_not_read_as_one(tmp_path):
    (tmp_path / "line").mkdir()
    from hil_sim.scenario import SCENARIO_DIR, ScenarioError, resolve_scenario_path
    import os
    here = os.getcwd()
    os.chdir(tmp_path)
    try:
        assert resolve_scenario_path("line") == SCENARIO_DIR / "line.yaml"
        (tmp_path / "mine").mkdir()
        with pytest.raises(ScenarioError, match="mine: is a folder, expected a scenario YAML file"):
            resolve_scenario_path("mine")
        (tmp_path / "x.yaml").mkdir()
        with pytest.raises(ScenarioError, match="is a folder"):
            resolve_scenario_path("x.yaml")
    finally:
        os.chdir(here)
    one_line_exit_2(scarab(tmp_path, "sim", "mine", "--duration", "1"), "mine: is a folder")
