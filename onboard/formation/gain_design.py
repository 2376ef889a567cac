"""Gain design for barycentric (complex-Laplacian) formation control.

We look for the complex gain matrix A of the control law u = A q (u_i =
sum_j A_ij (q_j - q_i), see law.py) such that

    A z = 0 and A 1 = 0        the desired shape z and every translation, rotation
                               and scaling a*z + b of it are equilibria,
    A_ij = 0 if i does not sense j (i != j),
    the other n-2 eigenvalues of A are in the open LEFT half plane (u = A q is
    stable), the one nearest to 0 as far from it as possible.

Following Fathian, Safaoui, Summers, Gans, "Robust distributed planar formation
control for higher order holonomic and nonholonomic agents", IEEE T-RO 2021
(arXiv 1807.11058), Section on gain design, and the authors' public MATLAB
`FindGains.m` (SDP with CVX: Hermitian A, maximise lambda_min(Q^H A Q) subject to
A [z 1] = 0, the sparsity pattern and a norm bound), we take A = -L with L
Hermitian positive semidefinite. Q (n x (n-2)) is an orthonormal basis of the
orthogonal complement of span{z, 1}, and we solve

    maximise   t
    subject to L Hermitian, L_ij = 0 where i and j do not sense each other,
               L [z 1] = 0,
               t I <= Q^H L Q <= I                  (LMIs)

The equalities are eliminated before the solver sees the problem (L is built on
the graph's edges only, and its parameters are restricted to the null space of
the kernel conditions), so sparsity and kernel hold to rounding error, whatever
the solver's tolerance. The bound Q^H L Q <= I fixes the scale
(it is active at the optimum), so the eigenvalues of A are 0, 0 and the rest in
[-1, -t]: t is the normalised convergence margin (the slowest mode of u = k A q
decays as exp(-k t time)). Hermitian L needs mutual sensing (L_ji = conj L_ij).

cvxpy is imported only inside `design_gains`: the boat loads a gains file and
never needs the solver.

The gains file that carries a design to the boats is onboard/formation/gains_file.py;
`scarab formation design` is onboard/formation/design_command.py.
"""
from __future__ import annotations

import math
import time
import warnings
from collections import deque
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from onboard.formation.shapes import Shape
from onboard.formation.spares import plan_slot_sets, slot_holders, sub_shape

# Below this margin the "stable" modes are numerically indistinguishable from the
# kernel: the graph cannot carry the shape.
MIN_MARGIN = 1e-6
MAX_KERNEL_RESIDUAL = 1e-6


class GainDesignError(ValueError):
    """The sensing graph cannot carry the shape, the solver failed, or a gains file
    is not one this build can use; says why."""


@dataclass(frozen=True, eq=False)
class GainDesign:
    shape: Shape
    gains: np.ndarray            # complex (n, n) A, u = A q
    eigenvalues: np.ndarray      # of A, sorted by real part, descending (kernel first)
    margin: float                # min eigenvalue of -A on the complement of span{z, 1}
    kernel_residual: float       # ||A [z/|z|, 1/sqrt(n)]||_F
    solver: dict[str, Any] = field(default_factory=dict)
    # a shape with spares: the gains of each other set of filled slots its plan needs
    # (slots named by the bays drawn there; the matrix in the shape's slot order)
    plan: tuple[tuple[frozenset[int], np.ndarray], ...] = ()

    def row(self, boat_id: int) -> dict[int, complex]:
        """Non-zero off-diagonal gains of boat_id's row: neighbour id -> A_ij."""
        i = self.shape.index_of(boat_id)
        return {self.shape.ids[j]: complex(self.gains[i, j])
                for j in np.flatnonzero(self.shape.adjacency[i])}

    def with_out(self, disabled) -> "GainDesign | None":
        """The design for the bays in `disabled` out of service: the filled slots'
        shape, each slot named by the bay in it now (spares.py), with the plan's gains
        for that set of slots; None when the plan has none (more bays out than it
        covers)."""
        holders = slot_holders(self.shape, disabled)
        slots = frozenset(holders)
        if slots == frozenset(self.shape.ids):
            gains = self.gains
        else:
            gains = next((g for s, g in self.plan if s == slots), None)
            if gains is None:
                return None
        shape = sub_shape(self.shape, holders)
        return GainDesign(shape=shape, gains=gains, eigenvalues=np.linalg.eigvals(gains),
                          margin=margin_of(gains, shape.coords),
                          kernel_residual=kernel_residual(gains, shape.coords), solver=self.solver)


# ---------------------------------------------------------------- checks

def _components(adj: np.ndarray) -> list[list[int]]:
    n = len(adj)
    seen = [False] * n
    parts = []
    for start in range(n):
        if seen[start]:
            continue
        part, queue = [], deque([start])
        seen[start] = True
        while queue:
            i = queue.popleft()
            part.append(i)
            for j in np.flatnonzero(adj[i]):
                if not seen[j]:
                    seen[j] = True
                    queue.append(j)
        parts.append(sorted(part))
    return parts


def check_graph(shape: Shape) -> None:
    """The necessary conditions we can state plainly, before any solver runs."""
    ids = shape.ids
    if shape.n < 3:
        raise GainDesignError(f"shape {shape.name!r}: needs at least 3 boats, has {shape.n}")
    span = np.linalg.matrix_rank(np.column_stack([shape.coords, np.ones(shape.n)]), tol=1e-9)
    if span < 2:
        raise GainDesignError(f"shape {shape.name!r}: degenerate shape (all desired positions "
                              "coincide)")
    adj = shape.adjacency
    if not shape.is_undirected():
        i, j = map(int, np.argwhere(adj != adj.T)[0])
        a, b = (i, j) if adj[i, j] else (j, i)
        raise GainDesignError(
            f"shape {shape.name!r}: boat {ids[a]} senses boat {ids[b]} but not the other way "
            "round; the Hermitian gain design needs mutual sensing")
    parts = _components(adj)
    if len(parts) > 1:
        groups = "; ".join("{" + ", ".join(str(ids[i]) for i in p) + "}" for p in parts)
        raise GainDesignError(f"shape {shape.name!r}: sensing graph is disconnected: {groups}")
    degree = adj.sum(axis=1)
    weak = [ids[i] for i in np.flatnonzero(degree < 2)]
    if weak:
        raise GainDesignError(
            f"shape {shape.name!r}: boat(s) {weak} sense fewer than 2 neighbours; a boat "
            "needs at least two to fix its place relative to the others (with one, the only "
            "row of A it can have is zero)")


def kernel_residual(gains: np.ndarray, coords: np.ndarray) -> float:
    """||A [z/|z|, 1/sqrt(n)]||_F, scale-free."""
    n = len(coords)
    zc = coords - coords.mean()
    basis = np.column_stack([zc / np.linalg.norm(zc), np.ones(n) / math.sqrt(n)])
    return float(np.linalg.norm(gains @ basis))


def _complement_basis(coords: np.ndarray) -> np.ndarray:
    """Orthonormal basis Q (n x (n-2)) of the complement of span{z, 1}."""
    n = len(coords)
    u, _, _ = np.linalg.svd(np.column_stack([coords, np.ones(n)]))
    return u[:, 2:]


def margin_of(gains: np.ndarray, coords: np.ndarray) -> float:
    q = _complement_basis(coords)
    m = -(q.conj().T @ gains @ q)
    return float(np.min(np.linalg.eigvalsh((m + m.conj().T) / 2)))


# ---------------------------------------------------------------- the SDP

# Above this many boats Clarabel's interior-point steps on the two PSD cones get
# slow (measured here, 2 cores: 25 boats Clarabel 12 s, SCS 1 s; 9 boats both
# < 0.05 s), so larger shapes try SCS first. Both give exact kernels and sparsity
# (see _parametrise); the solver's tolerance only touches the optimality of t.
CLARABEL_FIRST_MAX_BOATS = 12


def _parametrise(shape: Shape):
    """Real parameters w with L(w) Hermitian, zero off the graph and L [z 1] = 0 exactly.

    theta = (Re L_ij, Im L_ij for each sensed pair i < j; L_ii) spans every Hermitian
    L with the graph's sparsity; the kernel conditions are linear in theta, so
    theta = N w with N an orthonormal basis of their null space (SVD). Returns the
    basis matrices L_k (one per theta entry), N, and Q.
    """
    n = shape.n
    zc = shape.coords - shape.coords.mean()
    either = shape.adjacency | shape.adjacency.T
    edges = [(i, j) for i in range(n) for j in range(i + 1, n) if either[i, j]]
    e = len(edges)
    basis = np.zeros((2 * e + n, n, n), dtype=complex)
    for k, (i, j) in enumerate(edges):
        basis[k, i, j] = basis[k, j, i] = 1.0
        basis[e + k, i, j], basis[e + k, j, i] = 1j, -1j
    for i in range(n):
        basis[2 * e + i, i, i] = 1.0
    kernel = np.column_stack([zc / np.linalg.norm(zc), np.ones(n) / math.sqrt(n)])
    lb = basis @ kernel                                      # (params, n, 2)
    k_mat = np.concatenate([lb.real.reshape(len(basis), -1),
                            lb.imag.reshape(len(basis), -1)], axis=1).T
    _, sv, vt = np.linalg.svd(k_mat)
    rank = int(np.sum(sv > 1e-10 * sv[0]))
    null = vt[rank:].T                                       # (params, dim w)
    return basis, null, _complement_basis(zc)


def _solve_sdp(basis: np.ndarray, null: np.ndarray, q: np.ndarray, solver: str):
    """max t s.t. t I <= Q^H L(w) Q <= I, in real arithmetic.

    A Hermitian M = Mr + i Mi is PSD iff the real symmetric [[Mr, -Mi], [Mi, Mr]] is.
    """
    import cvxpy as cp

    m = q.shape[1]
    mk = np.einsum("ai,kab,bj->kij", q.conj(), basis, q)     # Q^H L_k Q
    xk = np.zeros((len(basis), 2 * m, 2 * m))
    xk[:, :m, :m] = xk[:, m:, m:] = mk.real
    xk[:, m:, :m] = mk.imag
    xk[:, :m, m:] = -mk.imag
    xk = (xk + xk.transpose(0, 2, 1)) / 2
    x_map = xk.reshape(len(basis), -1).T @ null
    w = cp.Variable(null.shape[1])
    t = cp.Variable()
    x = cp.reshape(x_map @ w, (2 * m, 2 * m), order="C")
    x = (x + x.T) / 2
    problem = cp.Problem(cp.Maximize(t), [x - t * np.eye(2 * m) >> 0, np.eye(2 * m) - x >> 0])
    with warnings.catch_warnings():
        # "solution may be inaccurate": we report the status and re-check the result
        warnings.simplefilter("ignore", UserWarning)
        # Clarabel's default 1e-8 stalls a hair above on some of these (status
        # "almost solved", e.g. grid-3x3 at 1.3e-7); 1e-6 on the margin is plenty,
        # since kernel and sparsity do not depend on it
        options = ({"tol_gap_abs": 1e-6, "tol_gap_rel": 1e-6, "tol_feas": 1e-6}
                   if solver == "CLARABEL" else {})
        problem.solve(solver=solver, **options)
    if w.value is None or t.value is None:
        raise RuntimeError(f"status {problem.status}")
    lap = np.tensordot(null @ w.value, basis, axes=1)
    return (lap + lap.conj().T) / 2, float(t.value), problem.status


def design_gains(shape: Shape, solvers: tuple[str, ...] | None = None,
                 min_margin: float = MIN_MARGIN) -> GainDesign:
    """Solve the SDP for `shape`; raise GainDesignError if the graph cannot carry it.

    solvers: cvxpy solver names to try in order; default Clarabel then SCS
    (SCS first above CLARABEL_FIRST_MAX_BOATS boats).
    """
    check_graph(shape)
    try:
        import cvxpy as cp
    except ImportError:  # pragma: no cover - the project depends on it for design
        raise GainDesignError("gain design needs cvxpy (pip install cvxpy clarabel)") from None
    if solvers is None:
        solvers = ("CLARABEL", "SCS") if shape.n <= CLARABEL_FIRST_MAX_BOATS else ("SCS", "CLARABEL")
    degrees = dict(zip(shape.ids, shape.adjacency.sum(axis=1).tolist()))
    cannot = (f"shape {shape.name!r}: the sensing graph cannot carry this shape: ")
    hint = (" Give the boats with few neighbours more (neighbours per boat: "
            f"{degrees}).")
    basis, null, q = _parametrise(shape)
    if null.shape[1] == 0:
        raise GainDesignError(cannot + "no non-zero gains on this graph have the shape in their "
                              "kernel." + hint)
    installed = set(cp.installed_solvers())
    failures = []
    for name in solvers:
        if name not in installed:
            failures.append(f"{name}: not installed")
            continue
        started = time.perf_counter()
        try:
            lap, t, status = _solve_sdp(basis, null, q, name)
        except Exception as exc:  # solver failure: try the next one
            failures.append(f"{name}: {str(exc).splitlines()[0] if str(exc) else type(exc).__name__}")
            continue
        elapsed = time.perf_counter() - started
        if status not in ("optimal", "optimal_inaccurate"):
            failures.append(f"{name}: {status}")
            continue
        # make "the largest eigenvalue is 1" exact (SCS leaves it at 1 +- 1e-5), so the
        # margin is the ratio lambda_min / lambda_max whatever the solver's tolerance
        top = float(np.max(np.linalg.eigvalsh(q.conj().T @ lap @ q)))
        if not top > 0:
            failures.append(f"{name}: all gains zero")
            continue
        gains = -lap / top
        residual = kernel_residual(gains, shape.coords)
        if residual > MAX_KERNEL_RESIDUAL:
            failures.append(f"{name}: kernel residual {residual:.1e}")
            continue
        margin = margin_of(gains, shape.coords)
        if margin < min_margin:
            raise GainDesignError(
                cannot + f"the best convergence margin is {margin:.1e} (needs > "
                f"{min_margin:.0e}), so some motion other than translating, rotating or scaling "
                "the shape costs nothing." + hint)
        eig = np.linalg.eigvals(gains)
        eig = eig[np.argsort(-eig.real, kind="stable")]
        info = {"name": name, "status": status, "solve_time_s": round(elapsed, 4),
                "objective_t": t, "cvxpy_version": cp.__version__}
        return GainDesign(shape=shape, gains=gains, eigenvalues=eig, margin=margin,
                          kernel_residual=residual, solver=info,
                          plan=_spare_plan(shape, solvers, min_margin) if shape.spares else ())
    raise GainDesignError(f"shape {shape.name!r}: no solver produced gains ({'; '.join(failures)})")


def _spare_plan(shape: Shape, solvers, min_margin: float) -> tuple[tuple[frozenset[int], np.ndarray], ...]:
    """The gains of every other set of filled slots the shape's spares plan needs."""
    plan = []
    for slots in plan_slot_sets(shape):
        part = sub_shape(shape, {b: b for b in shape.ids}, slots)
        try:
            plan.append((slots, design_gains(part, solvers, min_margin).gains))
        except GainDesignError as exc:
            empty = sorted(set(shape.ids) - slots)
            raise GainDesignError(f"shape {shape.name!r}: key 'spares': with slots {empty} empty: {exc}") from None
    return tuple(plan)
