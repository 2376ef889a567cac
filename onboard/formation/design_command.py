"""`scarab formation design SHAPE [--out FILE]`: design a shape's gains and write
the file the boats load (registered in onboard/cli.py; needs the [design] extra)."""
from __future__ import annotations

import sys
from pathlib import Path

from onboard.formation.gain_design import GainDesignError, design_gains, margin_of
from onboard.formation.gains_file import save_gains
from onboard.formation.shapes import ShapeError, load_shape
from onboard.formation.spares import sub_shape


def design_command(shape_path: str, out_path: str | None = None) -> int:
    """`scarab formation design SHAPE [--out FILE]`: 0 on success, 2 with a one-line
    reason otherwise. SHAPE is a YAML path or a shipped shape's name."""
    try:
        shape = load_shape(shape_path)
        design = design_gains(shape)
        out = Path(out_path) if out_path else Path(f"{shape.name}.gains.json")
        written = save_gains(out, design)
    except (ShapeError, GainDesignError) as exc:
        print(f"scarab formation design: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"scarab formation design: cannot write {out_path}: {exc.strerror}", file=sys.stderr)
        return 2
    degrees = shape.adjacency.sum(axis=1)
    print(f"shape {shape.name}: {shape.n} boats, {len(shape.sensed_pairs())} sensing pairs, "
          f"{degrees.min()}-{degrees.max()} neighbours each, spacing {shape.spacing_m:g} m")
    print(f"solver {design.solver.get('name')}: {design.solver.get('status')} in "
          f"{design.solver.get('solve_time_s', float('nan')):.2f} s")
    print(f"min eigenvalue (convergence margin) {design.margin:.4f}  "
          "(eigenvalues of -A off the kernel, the largest normalised to 1)")
    print(f"kernel residual ||A [z 1]|| {design.kernel_residual:.1e}")
    if shape.spares:
        margins = [margin_of(a, sub_shape(shape, {b: b for b in shape.ids}, slots).coords) for slots, a in design.plan]
        print(f"spares {', '.join(map(str, shape.spares))}: {len(design.plan)} more gain set(s) for up to "
              f"{shape.plan_disabled} bay(s) out"
              + (f", margins {min(margins):.4f}-{max(margins):.4f}" if margins else ""))
    print(f"wrote {written}")
    return 0
