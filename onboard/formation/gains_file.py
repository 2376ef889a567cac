"""The gains file: a GainDesign as JSON (`scarab formation design` writes it, the
boats read it), checked on load as the design checks its result: finite, zero
off the sensing graph, the shape in the kernel, and for a shape with spares a
gain set for every set of filled slots its plan needs. No solver needed.
"""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np

from onboard.config_reader import FileTextError, read_text_file
from onboard.formation.gain_design import (MAX_KERNEL_RESIDUAL, GainDesign, GainDesignError,
                                           kernel_residual, margin_of)
from onboard.formation.shapes import Shape, ShapeError, shape_from_dict
from onboard.formation.spares import plan_slot_sets, sub_shape

GAINS_FORMAT = "scarab-formation-gains"
GAINS_VERSION = 1
SIGN_CONVENTION = ("u = A q in the shape plane (complex, counter-clockwise seen from above); "
                   "A = -L, L Hermitian PSD; eigenvalues of A: two zeros (kernel span{z, 1}) "
                   "and n-2 in [-1, -margin]")


def _plan_to_list(design: GainDesign) -> list[dict[str, Any]]:
    return [{"filled": [b for b in design.shape.ids if b in slots],
             "gains": {"real": a.real.tolist(), "imag": a.imag.tolist()}} for slots, a in design.plan]


def _plan_from_list(data: Any, shape: Shape, where: str) -> tuple[tuple[frozenset[int], np.ndarray], ...]:
    """The gains file's `spare_plan`, each set checked like the main gains."""
    needed = plan_slot_sets(shape)
    if not isinstance(data, list):
        raise GainDesignError(f"{where}: key 'spare_plan': expected a list (the shape has spares)")
    plan = []
    for k, entry in enumerate(data):
        key = f"spare_plan[{k}]"
        filled = entry.get("filled") if isinstance(entry, dict) else None
        if not isinstance(filled, list) or not set(filled) <= set(shape.ids) or len(set(filled)) != len(filled):
            raise GainDesignError(f"{where}: key '{key}.filled': expected a list of the shape's ids")
        part = sub_shape(shape, {b: b for b in shape.ids}, filled)
        gains = _complex_matrix(entry.get("gains"), part.n, where, f"{key}.gains")
        _check_gains(gains, part, where, f"{key}.gains")
        plan.append((frozenset(filled), gains))
    missing = [sorted(set(shape.ids) - s) for s in needed if s not in {p for p, _ in plan}]
    if missing:
        raise GainDesignError(f"{where}: key 'spare_plan': no gains for slots {missing[0]} empty; "
                              "design the gains again")
    return tuple(plan)


def _complex_matrix(data: Any, n: int, where: str, key: str) -> np.ndarray:
    try:
        re = np.array(data["real"], dtype=float)
        im = np.array(data["imag"], dtype=float)
    except (KeyError, TypeError, ValueError):
        raise GainDesignError(f"{where}: key '{key}': expected {{real: [[...]], imag: [[...]]}}") \
            from None
    if re.shape != (n, n) or im.shape != (n, n):
        raise GainDesignError(f"{where}: key '{key}': expected {n}x{n} matrices, got "
                              f"{re.shape} and {im.shape}")
    return re + 1j * im


def gains_to_dict(design: GainDesign) -> dict[str, Any]:
    a = design.gains
    return {
        "format": GAINS_FORMAT,
        "version": GAINS_VERSION,
        "sign_convention": SIGN_CONVENTION,
        "shape": design.shape.to_dict(),
        "gains": {"real": a.real.tolist(), "imag": a.imag.tolist()},
        "eigenvalues": {"real": design.eigenvalues.real.tolist(),
                        "imag": design.eigenvalues.imag.tolist()},
        "margin": design.margin,
        "kernel_residual": design.kernel_residual,
        "solver": dict(design.solver),
        **({"spare_plan": _plan_to_list(design)} if design.shape.spares else {}),
    }


def gains_from_dict(data: Any, where: str = "<gains>") -> GainDesign:
    if not isinstance(data, dict) or data.get("format") != GAINS_FORMAT:
        raise GainDesignError(f"{where}: not a {GAINS_FORMAT} file (key 'format')")
    if data.get("version") != GAINS_VERSION:
        raise GainDesignError(f"{where}: key 'version': this build reads version "
                              f"{GAINS_VERSION}, the file is {data.get('version')!r}")
    try:
        shape = shape_from_dict(data.get("shape"), source=f"{where} [shape]")
    except ShapeError as exc:
        raise GainDesignError(str(exc)) from None
    gains = _complex_matrix(data.get("gains"), shape.n, where, "gains")
    residual = _check_gains(gains, shape, where, "gains")
    eig = np.linalg.eigvals(gains)
    eig = eig[np.argsort(-eig.real, kind="stable")]
    plan = _plan_from_list(data.get("spare_plan"), shape, where) if shape.spares else ()
    return GainDesign(shape=shape, gains=gains, eigenvalues=eig,
                      margin=margin_of(gains, shape.coords), kernel_residual=residual,
                      solver=dict(data.get("solver") or {}), plan=plan)


def _check_gains(gains: np.ndarray, shape: Shape, where: str, key: str) -> float:
    """Finite, zero off the graph, the shape in the kernel; the kernel residual."""
    if not np.all(np.isfinite(gains)):
        raise GainDesignError(f"{where}: key '{key}': non-finite entries")
    off_graph = ~(shape.adjacency | np.eye(shape.n, dtype=bool)) & (np.abs(gains) > 0)
    if off_graph.any():
        i, j = map(int, np.argwhere(off_graph)[0])
        raise GainDesignError(f"{where}: key '{key}': A[{shape.ids[i]}, {shape.ids[j]}] is "
                              "non-zero but that boat does not sense the other")
    residual = kernel_residual(gains, shape.coords)
    if residual > MAX_KERNEL_RESIDUAL:
        raise GainDesignError(f"{where}: the gains do not hold the shape "
                              f"(kernel residual {residual:.1e} > {MAX_KERNEL_RESIDUAL:.0e})")
    return residual


def save_gains(path: str | Path, design: GainDesign) -> Path:
    """Write the gains file (JSON: real and imaginary parts, shape, graph, solver)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(gains_to_dict(design), indent=1) + "\n", encoding="utf-8")
    return path


def load_gains(path: str | Path) -> GainDesign:
    """Read and re-check a gains file (kernel residual, sparsity); no solver needed."""
    path = Path(path)
    try:
        data = json.loads(read_text_file(path, "gains JSON file"))
    except FileTextError as exc:
        raise GainDesignError(str(exc)) from None
    except json.JSONDecodeError as exc:
        raise GainDesignError(f"{path}: not valid JSON: {exc}") from None
    return gains_from_dict(data, where=str(path))
