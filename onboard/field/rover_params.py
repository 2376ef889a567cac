"""The pinned lists of ArduPilot Rover parameters (firmware_params/rover-*.tsv,
written by tools/pin_rover_params.py), and a check of a parameter line against
Rover's definitions, pure.

A definition's range and documented values are advisory in ArduPilot (the firmware
stores what it is sent), but a field file outside them is a mistake far more often
than a choice, so the check reports it."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

FIRMWARE_PARAMS_DIR = Path(__file__).resolve().parents[2] / "firmware_params"
ROVER_4_5 = FIRMWARE_PARAMS_DIR / "rover-4.5.3.tsv"
ROVER_4_7 = FIRMWARE_PARAMS_DIR / "rover-4.7-defaults.tsv"


@dataclass(frozen=True, slots=True)
class RoverParam:
    name: str
    low: float | None = None
    high: float | None = None
    values: frozenset[float] = frozenset()
    bits: frozenset[int] = frozenset()
    reboot: bool = False


def _numbers(text: str) -> list[float]:
    return [float(v) for v in text.split(",") if v.strip()]


def load_rover_params(path: Path = ROVER_4_5) -> dict[str, RoverParam]:
    """name -> definition, from a pinned list (4.5.3 definitions or 4.7 defaults)."""
    out: dict[str, RoverParam] = {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        if not raw or raw.startswith("#"):
            continue
        cols = raw.split("\t")
        name = cols[0]
        if len(cols) < 5:          # the 4.7 defaults: NAME, DEFAULT
            out[name] = RoverParam(name)
            continue
        rng = cols[1].split()
        out[name] = RoverParam(
            name,
            low=float(rng[0]) if len(rng) == 2 else None,
            high=float(rng[1]) if len(rng) == 2 else None,
            values=frozenset(_numbers(cols[2])),
            bits=frozenset(int(b) for b in _numbers(cols[3])),
            reboot=cols[4] == "1")
    return out


def problem_with(defs: dict[str, RoverParam], name: str, value: float) -> str | None:
    """Why `NAME VALUE` is not a valid Rover line, or None."""
    d = defs.get(name)
    if d is None:
        return f"{name} is not an ArduPilot Rover parameter"
    if d.bits:
        if value != int(value) or value < 0:
            return f"{name} is a bitmask; {value:g} is not a whole non-negative number"
        unknown = [b for b in range(32) if int(value) >> b & 1 and b not in d.bits]
        if unknown:
            return f"{name} {value:g} sets bit(s) {unknown} that Rover does not define"
        return None
    if d.values and value not in d.values:
        return f"{name} {value:g} is none of Rover's documented values {sorted(d.values)}"
    if d.low is not None and not d.low <= value <= d.high:
        return f"{name} {value:g} is outside Rover's range {d.low:g}..{d.high:g}"
    return None
