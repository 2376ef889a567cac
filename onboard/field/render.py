"""One boat's autopilot parameter file from the fleet template, pure.

The template (firmware_params/bay-field.template.parm) holds what every boat shares
and `{boat_id}` where a boat differs; a navigation variant (an overlay .parm) puts its
lines in place of the template's; ArduPilot 4.7 names replace the 4.5/4.6 ones when
asked. The PX4 airframe template takes the boat id alone.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

from .parm_file import PLACEHOLDER_RE, ParmFileError, format_value, parse_parm_text

BOAT_ID_MIN, BOAT_ID_MAX = 1, 255     # a MAVLink system id

_PARAM_LINE_RE = re.compile(r"^(\s*)([A-Z][A-Z0-9_]*)(\s*,\s*|\s+)(\S+)(.*)$")
_STREAM_RATE_RE = re.compile(r"^SR(\d)_(.+)$")

# ArduPilot 4.7 (PR 29617 and the 4.7 renames) moved these; the names of
# firmware_params/rover-4.7-defaults.tsv. SRn_ stream rates became MAV(n+1)_.
RENAMED_IN_4_7 = {
    "SYSID_THISMAV": "MAV_SYSID",
    "SYSID_MYGCS": "MAV_GCS_SYSID",
    "GPS_TYPE": "GPS1_TYPE",
}


class RenderError(ValueError):
    """A template or variant that cannot be rendered; one-line message."""


@dataclass(frozen=True, slots=True)
class RenderRequest:
    boat_id: int
    template_name: str
    nav: str = "gps-free"
    firmware: str = "rover-4.5"


def name_in_4_7(name: str, value: float) -> tuple[str, float]:
    """The ArduPilot 4.7 spelling of a 4.5/4.6 parameter line."""
    if name in RENAMED_IN_4_7:
        return RENAMED_IN_4_7[name], value
    m = _STREAM_RATE_RE.match(name)
    if m:
        return f"MAV{int(m.group(1)) + 1}_{m.group(2)}", value
    if name == "ARMING_CHECK":
        return "ARMING_SKIPCHK", float(skipped_checks(int(value)))
    return name, value


# The checks ARMING_CHECK names by bit in Rover 4.5 (firmware_params/rover-4.5.3.tsv);
# 4.7's ARMING_SKIPCHK uses the same bit for the same check (AP_Arming.h `Check`).
ROVER_ARMING_CHECK_BITS = (1, 2, 3, 4, 5, 6, 7, 8, 10, 11, 12, 13, 14, 15, 16, 17, 18, 19)


def skipped_checks(arming_check: int) -> int:
    """ARMING_CHECK (the checks to run; 1 = all) as 4.7's ARMING_SKIPCHK (the checks to skip)."""
    if arming_check == 1:
        return 0
    if arming_check & 1:
        raise RenderError("ARMING_CHECK with bit 0 (all) and other bits has no 4.7 translation: "
                          "set ARMING_SKIPCHK by hand")
    return sum(1 << bit for bit in ROVER_ARMING_CHECK_BITS if not arming_check >> bit & 1)


def _substitute_boat_id(text: str, boat_id: int, source: str) -> str:
    if not BOAT_ID_MIN <= boat_id <= BOAT_ID_MAX:
        raise RenderError(f"--boat-id must be {BOAT_ID_MIN}..{BOAT_ID_MAX} (it is the MAVLink "
                          f"system id), got {boat_id}")
    text = text.replace("{boat_id}", str(boat_id))
    left = PLACEHOLDER_RE.search(text)
    if left:
        raise RenderError(f"{source}: unknown placeholder {left.group(0)} (only {{boat_id}} is filled in)")
    return text


def _body(text: str) -> list[str]:
    """The template's lines after its leading comment block (which tells how to
    render it, not what the rendered file is)."""
    lines = text.splitlines()
    start = 0
    while start < len(lines) and lines[start].startswith("#"):
        start += 1
    while start < len(lines) and not lines[start].strip():
        start += 1
    return lines[start:]


def render_parm(req: RenderRequest, template_text: str, overlay_text: str | None = None,
                overlay_name: str | None = None) -> str:
    """The rendered .parm text for one boat."""
    if req.firmware not in ("rover-4.5", "rover-4.7"):
        raise RenderError(f"firmware {req.firmware!r}: expected rover-4.5 or rover-4.7")
    text = _substitute_boat_id(template_text, req.boat_id, req.template_name)
    try:
        parse_parm_text(text, req.template_name)
        overlay = {p.name: p.value for p in parse_parm_text(overlay_text, overlay_name or "overlay")} \
            if overlay_text is not None else {}
    except ParmFileError as exc:
        raise RenderError(str(exc)) from None

    out = [f"# SCARAB boat {req.boat_id}: rendered by `scarab params render` from {req.template_name}",
           f"# navigation {req.nav}" + (f" ({overlay_name})" if overlay_name else "")
           + f", ArduPilot {'4.7' if req.firmware == 'rover-4.7' else '4.5/4.6'} names. "
           "Explained in firmware_params/README.md.", ""]
    used: set[str] = set()
    for line in _body(text):
        m = _PARAM_LINE_RE.match(line)
        if not m or line.lstrip().startswith("#"):
            out.append(line)
            continue
        indent, name, sep, value_text, rest = m.groups()
        value = float(value_text)
        if name in overlay:
            used.add(name)
            value = overlay[name]
            value_text = format_value(value)
        out.append(_line(req, indent, name, sep, value, value_text, rest))
    extra = [n for n in overlay if n not in used]
    if extra:
        out += ["", f"# --- from {overlay_name}"]
        out += [_line(req, "", n, " " * max(1, 20 - len(n)), overlay[n], format_value(overlay[n]), "")
                for n in extra]
    rendered = "\n".join(out).rstrip("\n") + "\n"
    try:
        parse_parm_text(rendered, "rendered file")
    except ParmFileError as exc:
        raise RenderError(str(exc)) from None
    return rendered


def _line(req: RenderRequest, indent: str, name: str, sep: str, value: float, value_text: str,
          rest: str) -> str:
    if req.firmware == "rover-4.7":
        new_name, new_value = name_in_4_7(name, value)
        if (new_name, new_value) != (name, value):
            pad = sep if "," in sep else " " * max(1, len(name) + len(sep) - len(new_name))
            return f"{indent}{new_name}{pad}{format_value(new_value)}{rest}"
    return f"{indent}{name}{sep}{value_text}{rest}"


def render_px4(boat_id: int, template_text: str, template_name: str) -> str:
    """The PX4 airframe file for one boat: the template with its boat id filled in."""
    return _substitute_boat_id(template_text, boat_id, template_name)
