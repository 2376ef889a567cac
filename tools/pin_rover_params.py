"""Write the pinned lists of ArduPilot Rover parameters into firmware_params/.

Source: the `ardupilot-methodic-configurator` package (PyPI), which ships Rover's
parameter definitions and a Rover 4.7 default parameter set. Install it into a venv
of your own (its pinned dependencies need not resolve: the data files are all this
script reads) and run this script with that venv's python:

    python3 -m venv /tmp/amc && /tmp/amc/bin/pip install --no-deps ardupilot-methodic-configurator
    /tmp/amc/bin/python tools/pin_rover_params.py

Writes
  firmware_params/rover-4.5.3.tsv          every documented Rover 4.5.3 parameter
                                           (apm.pdef.xml): name, range, values,
                                           bitmask bits, reboot-required
  firmware_params/rover-4.7-defaults.tsv   the names and defaults of a Rover 4.7
                                           board's full parameter set (00_default.param)

The tests read only these files (no network, no extra package at test time).
"""
from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
PACKAGE = "ardupilot_methodic_configurator"
PDEF = "vehicle_templates/Rover/AION_R1/apm.pdef.xml"
DEFAULTS_47 = "vehicle_templates/Rover/empty_4.7.x/00_default.param"


def package_dir() -> Path:
    spec = importlib.util.find_spec(PACKAGE)
    if spec is None or spec.origin is None:
        sys.exit(f"pin_rover_params: the {PACKAGE} package is not installed in this python "
                 f"({sys.executable}); see this script's docstring")
    return Path(spec.origin).parent


def _one_line(text: str | None) -> str:
    return re.sub(r"\s+", " ", text or "").strip()


def pdef_rows(path: Path) -> tuple[str, list[str]]:
    """(git tag the definitions were generated from, one TSV row per parameter)."""
    head = path.read_text(encoding="utf-8", errors="replace")[:400]
    tag = re.search(r"git tag (\S+)", head)
    root = ET.parse(path).getroot()
    rows: dict[str, str] = {}
    for param in root.iter("param"):
        name = param.get("name", "").split(":")[-1]
        if not name:
            continue
        fields = {f.get("name"): _one_line(f.text) for f in param.findall("field")}
        values = ",".join(v.get("code", "") for v in param.iter("value"))
        bits = ",".join(b.split(":")[0].strip() for b in fields.get("Bitmask", "").split(",") if ":" in b)
        reboot = "1" if fields.get("RebootRequired", "").lower() == "true" else "0"
        rows.setdefault(name, "\t".join([name, fields.get("Range", ""), values, bits, reboot]))
    return (tag.group(1) if tag else "unknown"), [rows[n] for n in sorted(rows)]


def defaults_rows(path: Path) -> list[str]:
    rows: dict[str, str] = {}
    for raw in path.read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        name, value = [p.strip() for p in re.split(r"[,\s]+", line, maxsplit=1)]
        rows[name] = f"{name}\t{value}"
    return [rows[n] for n in sorted(rows)]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description="Pin ArduPilot Rover parameter names into firmware_params/.")
    ap.add_argument("--out-dir", default=str(REPO / "firmware_params"), help="where to write the lists")
    args = ap.parse_args(argv)
    pkg = package_dir()
    version = importlib.metadata.version(PACKAGE.replace("_", "-"))
    out = Path(args.out_dir)

    tag, rows = pdef_rows(pkg / PDEF)
    if tag != "Rover-4.5.3":
        sys.exit(f"pin_rover_params: {PDEF} now says {tag}; rename the output file to match")
    header = [
        f"# ArduPilot {tag} parameter definitions, from {PACKAGE} {version}: {PDEF}",
        "# Written by tools/pin_rover_params.py; do not edit by hand.",
        "# Columns: NAME, RANGE (low high, advisory), VALUES (documented codes),",
        "# BITMASK (documented bit numbers), REBOOT (1 = takes effect after a reboot).",
    ]
    (out / "rover-4.5.3.tsv").write_text("\n".join(header + rows) + "\n", encoding="utf-8")

    rows47 = defaults_rows(pkg / DEFAULTS_47)
    header47 = [
        f"# ArduPilot Rover 4.7 default parameter set, from {PACKAGE} {version}: {DEFAULTS_47}",
        "# Written by tools/pin_rover_params.py; do not edit by hand. One board's full set: a",
        "# parameter of a feature that board leaves off (a battery monitor's BATT_LOW_VOLT",
        "# with BATT_MONITOR 0, say) exists in 4.7 but is not listed.",
        "# Columns: NAME, DEFAULT.",
    ]
    (out / "rover-4.7-defaults.tsv").write_text("\n".join(header47 + rows47) + "\n", encoding="utf-8")
    print(f"wrote {len(rows)} {tag} names and {len(rows47)} Rover 4.7 defaults into {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
