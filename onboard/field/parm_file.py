"""ArduPilot `.parm` files: reading and writing, pure.

The format Mission Planner, QGroundControl and MAVProxy load and save: one
`NAME VALUE` or `NAME,VALUE` per line, `#` starts a comment. Names are ArduPilot's
(upper case, digits and `_`, at most 16 characters: AP_MAX_NAME_SIZE). A name given
twice is refused, because a GCS would silently keep one of the two.

Values on the wire are float32 (PARAM_VALUE.param_value), so a written value is the
shortest decimal that reads back as the same float32: 0.3, not 0.30000001192092896.
"""
from __future__ import annotations

import math
import re
import struct
from dataclasses import dataclass
from pathlib import Path

NAME_RE = re.compile(r"^[A-Z][A-Z0-9_]{0,15}$")
PLACEHOLDER_RE = re.compile(r"\{[a-z_]+\}")


class ParmFileError(ValueError):
    """A .parm file that cannot be read; the message names file, line and problem."""


@dataclass(frozen=True, slots=True)
class ParmLine:
    name: str
    value: float
    lineno: int


def parse_parm_text(text: str, source: str) -> list[ParmLine]:
    """The parameter lines of a .parm text, in file order. `source` names the file
    in error messages."""
    lines: list[ParmLine] = []
    first_line: dict[str, int] = {}
    for lineno, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        parts = [p for p in re.split(r"[,\s]+", line) if p]
        if len(parts) != 2:
            raise ParmFileError(f"{source}:{lineno}: expected 'NAME VALUE', got {raw.strip()!r}")
        name, value_text = parts
        if not NAME_RE.match(name):
            raise ParmFileError(f"{source}:{lineno}: {name!r} is not a parameter name "
                                "(upper case, digits and _, at most 16 characters)")
        if PLACEHOLDER_RE.fullmatch(value_text):
            raise ParmFileError(f"{source}:{lineno}: {name} is the template placeholder {value_text}: "
                                "write the boat's file with `scarab params render --boat-id N`")
        try:
            value = float(value_text)
        except ValueError:
            raise ParmFileError(f"{source}:{lineno}: value of {name} must be a number, "
                                f"got {value_text!r}") from None
        if not math.isfinite(value):
            raise ParmFileError(f"{source}:{lineno}: value of {name} must be finite")
        if name in first_line:
            raise ParmFileError(f"{source}:{lineno}: {name} is already set on line {first_line[name]}")
        first_line[name] = lineno
        lines.append(ParmLine(name, value, lineno))
    return lines


def read_parm_file(path: str | Path) -> list[ParmLine]:
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ParmFileError(f"{path}: cannot read parameter file ({exc.strerror})") from None
    except UnicodeDecodeError:
        raise ParmFileError(f"{path}: not a text file") from None
    return parse_parm_text(text, str(path))


def as_float32(value: float) -> float:
    """`value` as the float32 a PARAM_VALUE carries."""
    return struct.unpack("<f", struct.pack("<f", value))[0]


def format_value(value: float) -> str:
    """Shortest decimal text that reads back as the same float32 (integers bare)."""
    if value == int(value) and abs(value) < 2 ** 31:
        return str(int(value))
    target = as_float32(value)
    for digits in range(1, 10):
        text = f"{target:.{digits}g}"
        if as_float32(float(text)) == target:
            return text
    return repr(target)


def format_parm(values: dict[str, float], header: list[str] = ()) -> str:
    """A .parm text: `#` header lines, then `NAME,VALUE` sorted by name, as
    Mission Planner saves."""
    out = [f"# {h}" if h else "#" for h in header]
    out += [f"{name},{format_value(values[name])}" for name in sorted(values)]
    return "\n".join(out) + "\n"
