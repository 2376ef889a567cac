"""Shared bits of the boat-side formation tests: a small shape's gains file."""
from __future__ import annotations

import functools
from pathlib import Path

HERE = Path(__file__).resolve().parent
TRIANGLE_SHAPE = HERE.parent / "data" / "triangle.yaml"
TRIANGLE_SCENARIO = HERE.parent / "data" / "formation-triangle.yaml"


@functools.lru_cache(maxsize=None)
def _triangle_design():
    from onboard.formation.gain_design import design_gains
    from onboard.formation.shapes import load_shape
    return design_gains(load_shape(TRIANGLE_SHAPE))


def triangle_gains(directory: Path) -> Path:
    """The triangle's gains file (boats 1, 2, 3, everyone senses everyone) in directory;
    the SDP is solved once per test session."""
    from onboard.formation.gains_file import save_gains
    return save_gains(Path(directory) / "triangle.gains.json", _triangle_design())


def formation_config(gains_file: Path, boat_id: int = 2, **extra) -> dict:
    cfg = {"boat_id": boat_id, "mission": {"type": "formation", "formation": {"gains_file": str(gains_file)}}}
    cfg.update(extra)
    return cfg
