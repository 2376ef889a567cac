"""Draw the figures of docs/formation.md (not a test):

    .venv/bin/python tools/make_formation_figures.py [OUT_DIR]   (default docs/img)

shapes.png              every shipped shape, its sensing graph and gain margin
kinematic-<shape>.png   a kinematic run like the paper's Figures 1/9 (start, middle,
                        end) and 8/10 (per-boat e_f,i, their mean e_f, the threshold)
"""
from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

REPO = Path(__file__).resolve().parents[1]
sys.path[:0] = [str(REPO), str(REPO / "tests" / "harness")]

from kinematic_sim import random_start, simulate  # noqa: E402
from onboard.formation.gain_design import design_gains  # noqa: E402
from onboard.formation.metrics import convergence_time_s  # noqa: E402
from onboard.formation.params import params_for_shape  # noqa: E402
from onboard.formation.shapes import load_shape  # noqa: E402

SHAPES = ["raft-2x3", "x-5", "line", "wedge", "grid-3x3", "grid-5x5"]
THRESHOLD_M = 0.1
HULL_RADIUS_M = 0.6


def draw_shapes(out: Path) -> None:
    fig, axes = plt.subplots(2, 3, figsize=(13, 8.5))
    for ax, name in zip(axes.ravel(), SHAPES):
        shape = load_shape(name)
        design = design_gains(shape)
        z = shape.positions_m
        for i, j in shape.sensed_pairs():
            ax.plot([z[i].real, z[j].real], [z[i].imag, z[j].imag], color="0.75", lw=0.8,
                    zorder=1)
        for b, c in zip(shape.ids, z):
            ax.add_patch(plt.Circle((c.real, c.imag), 0.6, color="tab:blue", zorder=2))
            ax.text(c.real, c.imag, str(b), color="white", ha="center", va="center",
                    fontsize=7 if shape.n > 9 else 9, zorder=3)
        degrees = shape.adjacency.sum(axis=1)
        ax.set_title(f"{name}: {shape.n} boats, {len(shape.sensed_pairs())} pairs\n"
                     f"{degrees.min()}-{degrees.max()} neighbours, margin {design.margin:.3f}",
                     fontsize=10)
        ax.set_aspect("equal")
        ax.margins(0.15)
        ax.set_xlabel("x (m), seen from above")
    fig.suptitle("Shipped shapes (spacing 3 m) and their sensing graphs", fontsize=12)
    fig.tight_layout()
    fig.savefig(out / "shapes.png", dpi=90)
    plt.close(fig)


def draw_run(out: Path, name: str, seed: int) -> str:
    shape = load_shape(name)
    design = design_gains(shape)
    p0, h0 = random_start(shape.n, np.random.default_rng(seed))
    result = simulate(design, params_for_shape(shape), p0, h0, 120.0,
                      hull_radius_m=HULL_RADIUS_M)
    e_t = convergence_time_s(result.times_s, result.e_f_m, THRESHOLD_M)
    end = len(result.times_s) - 1
    mid_k = int(np.searchsorted(result.times_s, (e_t or 60.0) / 2))
    fig = plt.figure(figsize=(13, 8))
    grid = fig.add_gridspec(2, 3, height_ratios=[1.1, 1])
    for col, (k, label) in enumerate([(0, "start"), (mid_k, "middle"), (end, "end")]):
        ax = fig.add_subplot(grid[0, col])
        track = result.positions_ne[: k + 1]
        for i, b in enumerate(shape.ids):
            ax.plot(track[:, i, 1], track[:, i, 0], lw=0.7, color=f"C{i % 10}")
            n, e = result.positions_ne[k, i]
            psi = result.headings_rad[k, i]
            ax.add_patch(plt.Circle((e, n), HULL_RADIUS_M, color=f"C{i % 10}"))
            ax.annotate("", (e + 1.5 * np.sin(psi), n + 1.5 * np.cos(psi)), (e, n),
                        arrowprops=dict(arrowstyle="->", lw=0.8))
            ax.text(e + 0.8, n + 0.8, str(b), fontsize=8)
        ax.set_aspect("equal")
        ax.set_title(f"{label}: t = {result.times_s[k]:.1f} s, e_f = {result.e_f_m[k]:.2f} m")
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
    ax = fig.add_subplot(grid[1, :])
    for i, b in enumerate(shape.ids):
        ax.semilogy(result.times_s, result.per_agent_m[:, i], lw=0.8, label=f"boat {b}")
    ax.semilogy(result.times_s, result.e_f_m, color="red", lw=2, label="mean e_f")
    ax.axhline(THRESHOLD_M, color="k", ls="--", lw=1, label=f"threshold {THRESHOLD_M} m")
    if e_t is not None:
        ax.axvline(e_t, color="0.5", ls=":", lw=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("formation error (m)")
    ax.legend(ncol=4, fontsize=8)
    ax.set_title(f"{name}, seed {seed}: e_t = {e_t:.1f} s, min hull separation "
                 f"{result.min_separation_m:.2f} m, {result.collisions} collisions"
                 if e_t is not None else f"{name}, seed {seed}: did not converge")
    fig.tight_layout()
    fig.savefig(out / f"kinematic-{name}.png", dpi=80)
    plt.close(fig)
    return f"{name} seed {seed}: e_t {e_t} s, final e_f {result.e_f_m[-1]:.3f} m"


def main(argv: list[str]) -> int:
    out = Path(argv[1]) if len(argv) > 1 else REPO / "docs" / "img"
    out.mkdir(parents=True, exist_ok=True)
    draw_shapes(out)
    for name in ("raft-2x3", "x-5"):
        print(draw_run(out, name, seed=1))
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv))
