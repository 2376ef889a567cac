"""What differs between a .parm file and an autopilot's parameters, pure.

A file names only what it sets; the autopilot's other parameters are not differences.
A value is compared as the autopilot would store it (AP_Param's integer truncation,
float32), so `CRUISE_SPEED 1.5` and `FS_ACTION 2.0` match what the autopilot reports.
"""
from __future__ import annotations

from dataclasses import dataclass

from .param_values import stored_value
from .parm_file import ParmLine, format_value

SYSID_NAMES = ("SYSID_THISMAV", "MAV_SYSID")


@dataclass(frozen=True, slots=True)
class Difference:
    name: str
    file_value: float
    autopilot_value: float | None      # None: the autopilot has no such parameter
    param_type: int | None

    @property
    def unknown(self) -> bool:
        return self.autopilot_value is None


def differences(wanted: list[ParmLine], remote: dict[str, tuple[float, int]]) -> list[Difference]:
    """The file's lines whose value the autopilot does not hold, in file order;
    `remote` maps name -> (value, MAV_PARAM_TYPE)."""
    out: list[Difference] = []
    for line in wanted:
        have = remote.get(line.name)
        if have is None:
            out.append(Difference(line.name, line.value, None, None))
            continue
        value, ptype = have
        if stored_value(ptype, line.value) != value:
            out.append(Difference(line.name, line.value, value, ptype))
    return out


def describe(diffs: list[Difference]) -> list[str]:
    """One aligned line per difference, then a summary line."""
    if not diffs:
        return ["no differences"]
    width = max(len(d.name) for d in diffs)
    lines = []
    for d in diffs:
        if d.unknown:
            lines.append(f"{d.name:<{width}}  file {format_value(d.file_value):<10} autopilot: no such parameter")
        else:
            lines.append(f"{d.name:<{width}}  file {format_value(d.file_value):<10} "
                         f"autopilot {format_value(d.autopilot_value)}")
    unknown = sum(d.unknown for d in diffs)
    lines.append(f"{len(diffs)} difference{'s' if len(diffs) != 1 else ''}"
                 + (f" ({unknown} not on the autopilot)" if unknown else ""))
    return lines


def sysid_mismatch(wanted: list[ParmLine], autopilot_sysid: int) -> str | None:
    """A file made for another boat: its system id is not the autopilot's."""
    for line in wanted:
        if line.name in SYSID_NAMES and int(line.value) != autopilot_sysid:
            return (f"the file sets {line.name} {format_value(line.value)} but this autopilot is "
                    f"system {autopilot_sysid}: a file for another boat? (--allow-sysid-change to push it)")
    return None
